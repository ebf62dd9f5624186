"""Batches of simulations: run specifications, a process pool, and result tables.

A :class:`RunSpec` names one simulation by value (robot, trajectory, controller,
conventions, step, plant, ...), so it can be sent to a worker process, cached,
and written into a table row. :func:`run_many` runs a list of them on a local
process pool (all cores by default) in a deterministic order.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .processes import worker_pool
from .result import SimulationResult
from .simulate import simulate
from .trajectory import SingularPathWarning

CONTROLLER_ORDER = ("pd", "pd-smc", "apd-smc")


@dataclass(frozen=True)
class RunSpec:
    """One simulation, by value (hashable, picklable, JSON-ready through ``as_dict``).

    plant : "pinocchio" or a published closed-form model ("rprr-code", ...)
    friction : None (the conventions' default) or a friction model name
    friction_scale : multiplies the friction parameters b, fc, fs
    mass_scale, inertia_scale : ((part, factor), ...) on the parts' masses and Izz
    gain_scale : ((gain, factor), ...) on the thesis gains (kp, kd, ks, lam, phi, sigma)
    noise_q, noise_dq : measurement noise SD [rad or m, per second for dq]
    torque_limit : per-joint |u| limit [N m, N] or None
    control_rate : sampled-data control rate [Hz] or None (continuous)
    """

    robot: str
    trajectory: str
    controller: str
    conventions: str = "published"
    dt: float | None = None
    plant: str = "pinocchio"
    friction: str | None = None
    friction_scale: float = 1.0
    smooth_eps: float | None = None
    payload: float = 0.0
    t_end: float | None = None
    mass_scale: tuple = ()
    inertia_scale: tuple = ()
    gain_scale: tuple = ()
    noise_q: float = 0.0
    noise_dq: float = 0.0
    torque_limit: float | None = None
    control_rate: float | None = None
    seed: int = 0

    def label(self) -> str:
        return "/".join((self.robot, self.trajectory, self.controller, self.conventions))

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        for k in ("mass_scale", "inertia_scale", "gain_scale"):
            d[k] = dict(d[k])
        return d

    def gains(self):
        from .controllers import THESIS_GAINS

        scale = dict(self.gain_scale)
        if not scale:
            return THESIS_GAINS
        g = THESIS_GAINS
        return g.replace(name="scaled", **{k: getattr(g, k) * f for k, f in scale.items()})


def simulate_arguments(spec: RunSpec) -> tuple[tuple, dict]:
    """The positional and keyword arguments of :func:`simulate` for ``spec``."""
    from .friction import Friction, FrictionParams
    from .model import load_robot
    from .params import get_preset
    from .plant import ClosedFormPlant
    from .simulate import CONVENTIONS

    conv = CONVENTIONS[spec.conventions]
    params = get_preset("thesis").scaled(mass=dict(spec.mass_scale),
                                         inertia=dict(spec.inertia_scale))
    robot = load_robot(spec.robot, params=params, gravity=conv["gravity"], payload=spec.payload)
    plant = None
    if spec.plant != "pinocchio":
        plant = ClosedFormPlant(spec.plant, robot.params)
    friction = None
    if spec.friction is not None or spec.friction_scale != 1.0 or spec.smooth_eps is not None:
        friction = Friction(spec.friction or conv["friction"],
                            FrictionParams().scaled(spec.friction_scale), spec.smooth_eps)
    kwargs = dict(conventions=spec.conventions, dt=spec.dt, plant=plant, friction=friction,
                  t_end=spec.t_end, gains=spec.gains(), torque_limit=spec.torque_limit,
                  control_rate=spec.control_rate, noise_q=spec.noise_q,
                  noise_dq=spec.noise_dq, seed=spec.seed, warn=False)
    return (robot, spec.trajectory, spec.controller), kwargs


def run_spec(spec: RunSpec) -> SimulationResult:
    """Run one :class:`RunSpec` (module-level, so worker processes can call it)."""
    args, kwargs = simulate_arguments(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        return simulate(*args, **kwargs)


def _run_chunk(specs: list[RunSpec]) -> list:
    from .batch import run_batched

    return run_batched(specs)


def run_many(specs: Sequence[RunSpec], *, workers: int | None = None, lockstep: bool = True,
             progress: Callable[[float], None] | None = None) -> list[SimulationResult]:
    """Run ``specs`` on a process pool (``workers`` processes, default: all cores; 1 runs
    in this process), compatible runs in lockstep batches unless ``lockstep`` is False.
    Results come back in the order of ``specs``; a diverged run raises its error."""
    from .batch import plan_chunks

    specs = list(specs)
    workers = (os.cpu_count() or 1) if workers is None else workers
    plan = plan_chunks(specs, workers) if lockstep else [[i] for i in range(len(specs))]
    out: list = [None] * len(specs)

    def store(idx, results):
        for i, r in zip(idx, results, strict=True):
            if isinstance(r, Exception):
                raise r
            out[i] = r
        if progress:
            progress(sum(x is not None for x in out) / len(specs))

    if workers <= 1 or len(plan) <= 1:
        for idx in plan:
            store(idx, _run_chunk([specs[i] for i in idx]))
        return out
    with worker_pool(workers) as pool:
        futures = [(idx, pool.submit(_run_chunk, [specs[i] for i in idx])) for idx in plan]
        for idx, f in futures:
            store(idx, f.result())
    return out


# ------------------------------------------------------------------ tables of results
AXES = ("x", "y", "z")


def _controller_rows(results, metric, stats: tuple[str, str], headers: list[str]):
    """One row per run: its controller, then ``metric(run)[stat]`` for both ``stats``."""
    rows = [[r.settings["controller"], *(x for k in stats for x in metric(r)[k])]
            for r in results]
    return ["controller", *headers], rows


def joint_error_rows(results: Sequence[SimulationResult]) -> tuple[list[str], list[list]]:
    """The study's layout: per run, mean and SD of e for joints 1-4 [rad, m]."""
    from .metrics import joint_error

    headers = [f"mean e{j}" for j in range(1, 5)] + [f"SD e{j}" for j in range(1, 5)]
    return _controller_rows(results, joint_error, ("mean", "sd"), headers)


def torque_rows(results: Sequence[SimulationResult]) -> tuple[list[str], list[list]]:
    """Per run: signed max of u (as published) and peak |u| per joint [N m, N]."""
    from .metrics import torque

    headers = [f"max u{j}" for j in range(1, 5)] + [f"peak |u{j}|" for j in range(1, 5)]
    return _controller_rows(results, torque, ("max", "peak_abs"), headers)


def task_error_rows(results: Sequence[SimulationResult]) -> tuple[list[str], list[list]]:
    """Per run: mean and SD of FK(qd) - FK(q) per axis, in the run's task frame [m]."""
    from .metrics import task_error

    headers = [f"mean e{a}" for a in AXES] + [f"SD e{a}" for a in AXES]
    return _controller_rows(results, task_error, ("mean", "sd"), headers)


def extra_rows(results: Sequence[SimulationResult]) -> tuple[list[str], list[list]]:
    """Per run: contour error, RMS joint error, mean |u| and chattering (beyond the study)."""
    from .metrics import chattering, contour_error, joint_error, torque

    cols = ["robot", "trajectory", "controller", "contour mean [m]", "contour max [m]",
            "RMS e2", "mean |u| (sum) [N m]", "chattering (sum) [N m/s]"]
    rows = []
    for r in results:
        c = contour_error(r)
        rows.append([r.settings["robot"], r.settings["trajectory"], r.settings["controller"],
                     c["mean"], c["max"], joint_error(r)["rms"][1],
                     float(torque(r)["mean_abs"].sum()), float(chattering(r).sum())])
    return cols, rows
