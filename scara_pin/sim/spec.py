"""One description of a run (:class:`RunSpec`) and what a run did (:class:`RunInfo`).

A :class:`RunSpec` is frozen and holds the run by value: robot, preset and part
scales, payload, trajectory, controller and gains, friction, conventions,
integrator, step, horizon, control rate, noise and seed. ``simulate`` takes one
(or keywords that build one); sweeps, tuning and the report build lists of them;
the sweep's scenario schema (:data:`SWEEP_PARAMETERS`) is derived from its fields.
Every field is checked when the spec is made, so a bad value fails at once with a
message that names it.

A :class:`RunInfo` records what a run resolved and did: the friction model and
reference the conventions chose, gravity, the step, substeps and steps taken, the
wall time and RK4's stability figures. It travels with the result and its files.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any

import numpy as np

from ..control import PARAMETER_NAMES
from ..control import get as get_law
from ..control.controller import CONTROLLERS, THESIS_GAINS, Gains
from ..core.errors import ScaraPinError, ScaraPinTypeError
from ..core.validation import MAX_DELAY_SAMPLES, MAX_RATE_HZ, is_number, suggestion
from ..design.gain_rule import default_gains
from ..design.stability import check_delay
from ..dynamics.closed_form import MODELS as PUBLISHED_MODELS
from ..dynamics.friction import MODELS as FRICTION_MODELS
from ..dynamics.friction import Friction, FrictionParams
from ..dynamics.plant import ClosedFormPlant, PinocchioPlant
from ..model.actuators import ACTUATOR_SETS, ActuatorSet
from ..model.params import MAX_PAYLOAD_KG, PRESETS, PUBLISHED_GRAVITY, ROBOT_NAMES
from ..model.robot import EXAMPLE_ROBOTS, Robot, force_unit
from ..motion.trajectory import (
    REFERENCE_MODES,
    STUDY_TRAJECTORIES,
    JointTrajectory,
    Trajectory,
)

#: The conventions switch: ``published`` reproduces the study's setup.
CONVENTIONS: dict[str, dict[str, Any]] = {
    "published": {"friction": "published", "reference": "published",
                  "task_frame": "published", "gravity": PUBLISHED_GRAVITY},
    "physical": {"friction": "dissipative", "reference": "analytic",
                 "task_frame": "urdf", "gravity": 9.81},
}
#: The published reference's sample spacing, T / (N - 1) with N = 2000, T = 2 s.
PUBLISHED_SAMPLE_DT = 2.0 / 1999.0
#: Default steps [s]. ``published``: a quarter of the sample spacing h, so that the held
#: reference's jumps fall on step boundaries and each jump is followed by 4 steps (with 1
#: or 2 the stiff joint-4 mode's answer to a jump is damped wrongly and the torques do not
#: converge; h/4 agrees with h/16, see the report's step study); 0.5 ms otherwise.
DEFAULT_DT = {"published": PUBLISHED_SAMPLE_DT / 4.0, "physical": 5e-4}
#: Fewest steps per sample of a held reference that give converged torques.
MIN_STEPS_PER_SAMPLE = 4
#: Fixed-step schemes of the engine, and ``scipy`` (solve_ivp, for verification).
INTEGRATORS = ("ros2", "rk4", "scipy")
#: Largest payload, horizon and control rate a spec accepts.
MAX_T_END_S = 1e7
PARTS = ("arm", "slider", "forearm", "tool")


# ------------------------------------------------------------------ field rules
def _number(value, name: str, *, low: float | None = None, positive: bool = False,
            high: float | None = None, integer: bool = False):
    if not is_number(value):
        raise ScaraPinTypeError(f"{name} must be a number, got {type(value).__name__} "
                                f"{value!r:.60}")
    if integer:
        if isinstance(value, np.integer):
            value = int(value)
        if isinstance(value, float) and not value.is_integer():
            raise ScaraPinError(f"{name} must be an integer, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value):
        raise ScaraPinError(f"{name} must be finite, got {value!r}")
    if positive and value <= 0:
        raise ScaraPinError(f"{name} must be > 0, got {value!r}")
    if low is not None and value < low:
        raise ScaraPinError(f"{name} must be >= {low:g}, got {value!r}")
    if high is not None and value > high:
        raise ScaraPinError(f"{name} must be <= {high:g}, got {value!r}")
    return value


def _per_joint(value, name: str, *, low: float = 0.0, positive: bool = False):
    """A number or a tuple of numbers (one per joint)."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise ScaraPinError(f"{name} must be a number or a non-empty list, got []")
        return tuple(_number(v, name, low=low, positive=positive) for v in value)
    if hasattr(value, "tolist") and not isinstance(value, (int, float)):
        return _per_joint(tuple(value.tolist()), name, low=low, positive=positive)
    return _number(value, name, low=low, positive=positive)


def _names(kind: str) -> tuple[str, ...]:
    """The allowed names of a choice field."""
    if kind == "robot":
        return (*ROBOT_NAMES, *EXAMPLE_ROBOTS)
    if kind == "trajectory":
        return tuple(STUDY_TRAJECTORIES)
    if kind == "controller":
        return CONTROLLERS
    if kind == "friction":
        return FRICTION_MODELS
    if kind == "plant":
        return ("pinocchio", *PUBLISHED_MODELS)
    if kind == "preset":
        return tuple(PRESETS)
    if kind == "reference":
        return REFERENCE_MODES
    if kind == "actuators":
        return tuple(ACTUATOR_SETS)
    return {"conventions": tuple(CONVENTIONS), "integrator": INTEGRATORS,
            "elbow": (1, -1)}[kind]


def _choice(kind: str, *, optional: bool = False, objects: tuple[type, ...] = ()):
    def check(value, name):
        if value is None and optional:
            return None
        if not isinstance(value, (str, int)) or isinstance(value, bool):
            if isinstance(value, objects):  # or a subclass
                return value
            if kind == "plant" and hasattr(value, "aba") and hasattr(value, "aba_derivatives"):
                return value
            raise ScaraPinError(f"{name} must be a name, got {type(value).__name__}")
        if kind == "robot" and isinstance(value, str) and value.lower().endswith(".urdf"):
            return value  # a path: load_robot reads it (a value object does no I/O)
        options = _names(kind)
        if value not in options:
            raise ScaraPinError(f"unknown {name} {value!r}{suggestion(value, options)}: "
                                "expected one of "
                                f"{', '.join(map(str, options))}")
        return value
    return check


def _optional(parse: Callable, **kw):
    """A field check ``parse(value, name, **kw)`` that lets None through if ``optional``."""
    optional = kw.pop("optional", False)

    def check(value, name):
        if value is None and optional:
            return None
        return parse(value, name, **kw)
    return check


def _num(**kw):
    return _optional(_number, **kw)


def _joint_values(**kw):
    return _optional(_per_joint, **kw)


def _scales(keys: tuple[str, ...], *, allow_zero: bool):
    def check(value, name):
        items = value.items() if isinstance(value, dict) else value
        try:
            pairs = tuple(sorted((str(k), v) for k, v in items))
        except (TypeError, ValueError):
            raise ScaraPinError(f"{name} must be pairs (name, factor), got {value!r}") from None
        out = []
        names = [k for k, _ in pairs]
        twice = sorted({k for k in names if names.count(k) > 1})
        if twice:
            raise ScaraPinError(f"{name} names {twice[0]!r} twice: give each part once")
        for k, v in pairs:
            if k not in keys:
                raise ScaraPinError(f"unknown {name} key {k!r}{suggestion(k, keys)}: "
                                    "expected one of "
                                    f"{', '.join(keys)}")
            out.append((k, _number(v, f"{name}.{k}", low=0.0, positive=not allow_zero)))
        return tuple(out)
    return check


def _gains(value, name):
    if value is None or isinstance(value, Gains):
        return value
    raise ScaraPinTypeError(f"{name} must be a Gains (sp.Gains(...), Gains.load(path)) or "
                            f"None, got {type(value).__name__} {value!r:.60}")


def _robot_or_none(value, name):
    if value is None or isinstance(value, Robot):
        return value
    raise ScaraPinTypeError(f"{name} must be a Robot (sp.load_robot(...)) or None, got "
                            f"{type(value).__name__} {value!r:.60}")


#: The RunSpec fields that hold (key, factor) pairs, with their keys; scenarios write
#: them dotted (``mass_scale.tool``).
SCALE_KEYS = {"mass_scale": PARTS, "inertia_scale": PARTS, "nominal_mass_scale": PARTS,
              "gain_scale": PARAMETER_NAMES}
SCALE_GROUPS = tuple(SCALE_KEYS)


def _rule(check: Callable, *, sweep: bool = True, help: str = "") -> dict:
    return {"check": check, "sweep": sweep, "help": help}


# ------------------------------------------------------------------ the spec
@dataclass(frozen=True)
class RunSpec:
    """One simulation, by value. Every field is checked on construction.

    Objects may stand for names where a library user has them: ``robot`` a
    :class:`~scara_pin.model.robot.Robot` or URDF path, ``trajectory`` a
    :class:`~scara_pin.motion.trajectory.Trajectory` or ``JointTrajectory``, ``gains`` a
    :class:`~scara_pin.control.controller.Gains`, ``friction`` a ``Friction``, ``plant`` a
    plant object.
    """

    robot: Any = field(default="rprr", metadata=_rule(
        _choice("robot", objects=(Robot, PurePath)),
        help="rprr, rrpr, an example-robot-data name or a URDF path"))
    trajectory: Any = field(default="linear-1", metadata=_rule(
        _choice("trajectory", objects=(Trajectory, JointTrajectory)),
        help="a study trajectory"))
    controller: str = field(default="apd-smc", metadata=_rule(
        _choice("controller"), help=", ".join(CONTROLLERS)))
    conventions: str = field(default="physical", metadata=_rule(
        _choice("conventions"), help="published = the study's setup"))
    preset: str = field(default="thesis", metadata=_rule(
        _choice("preset"), help="thesis (the appendix code's parameters) or table-5.1"))
    actuators: Any = field(default=None, metadata=_rule(
        _choice("actuators", optional=True, objects=(ActuatorSet,)),
        help="an actuator set (rprr, rrpr): armature, torque and speed limits; None = "
             "ideal torque sources"))
    payload: float = field(default=0.0, metadata=_rule(
        _num(low=0.0, high=MAX_PAYLOAD_KG), help="point mass on the tool [kg]"))
    mass_scale: tuple = field(default=(), metadata=_rule(
        _scales(PARTS, allow_zero=False), sweep=False, help="(part, factor) on masses"))
    inertia_scale: tuple = field(default=(), metadata=_rule(
        _scales(PARTS, allow_zero=False), sweep=False, help="(part, factor) on Izz"))
    nominal_payload: float = field(default=0.0, metadata=_rule(
        _num(low=0.0, high=MAX_PAYLOAD_KG),
        help="the payload the controller's model assumes [kg]"))
    nominal_mass_scale: tuple = field(default=(), metadata=_rule(
        _scales(PARTS, allow_zero=False), sweep=False,
        help="(part, factor) on the masses of the controller's model"))
    nominal: Any = field(default=None, metadata=_rule(
        _robot_or_none, sweep=False,
        help="the controller's model as a Robot; None = the robot without payload"))
    gains: Any = field(default=None, metadata=_rule(
        _gains, sweep=False, help="Gains; None = the study's (SCARAs) or the controller's rule"))
    gain_scale: tuple = field(default=(), metadata=_rule(
        _scales(PARAMETER_NAMES, allow_zero=True), sweep=False,
        help="(gain, factor): a gain, or a parameter of the controller's law"))
    torque_limit: Any = field(default=None, metadata=_rule(
        _joint_values(positive=True, optional=True), help="|u| limit [N m, N]"))
    friction: Any = field(default=None, metadata=_rule(
        _choice("friction", optional=True, objects=(Friction,)),
        help="None = the conventions' model"))
    friction_scale: float = field(default=1.0, metadata=_rule(
        _num(low=0.0, high=1e6), help="factor on b, fc, fs"))
    smooth_eps: float | None = field(default=None, metadata=_rule(
        _num(positive=True, optional=True), help="tanh(dq/eps) sign [rad/s]"))
    reference: str | None = field(default=None, metadata=_rule(
        _choice("reference", optional=True), help="None = the conventions' reference"))
    plant: Any = field(default="pinocchio", metadata=_rule(
        _choice("plant", objects=(ClosedFormPlant, PinocchioPlant)),
        help="pinocchio, a published closed-form model, or a plant object"))
    integrator: str = field(default="ros2", metadata=_rule(
        _choice("integrator"), help="ros2 (L-stable), rk4 (stability-checked) or scipy"))
    dt: float | None = field(default=None, metadata=_rule(
        _num(positive=True, optional=True), help="step [s]; None = the conventions'"))
    t_end: float | None = field(default=None, metadata=_rule(
        _num(positive=True, high=MAX_T_END_S, optional=True), help="horizon [s]"))
    rk4_max_substeps: int = field(default=1, metadata=_rule(
        _num(low=1, integer=True, high=10**6), sweep=False, help="most RK4 substeps per dt"))
    control_rate: float | None = field(default=None, metadata=_rule(
        _num(positive=True, high=MAX_RATE_HZ, optional=True),
        help="sampled-data control rate [Hz]"))
    control_delay: int = field(default=0, metadata=_rule(
        _num(low=0, integer=True, high=MAX_DELAY_SAMPLES),
        help="computation delay of sampled-data control [samples]"))
    noise_q: Any = field(default=0.0, metadata=_rule(
        _joint_values(), help="sensor noise SD on q [rad, m]"))
    noise_dq: Any = field(default=0.0, metadata=_rule(
        _joint_values(), help="sensor noise SD on dq [rad/s, m/s]"))
    seed: int = field(default=0, metadata=_rule(_num(low=0, integer=True),
                                                help="seed of the sensor noise"))
    elbow: int = field(default=1, metadata=_rule(_choice("elbow"), sweep=False,
                                                 help="IK branch of the reference, +1 or -1"))

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = f.metadata["check"](getattr(self, f.name), f.name)
            object.__setattr__(self, f.name, value)

        check_delay(self.control_rate, self.control_delay)  # a delay needs a rate

    def replace(self, **changes) -> RunSpec:
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)

    @property
    def robot_name(self) -> str:
        r = self.robot
        return getattr(r, "name", None) or str(r)

    @property
    def trajectory_name(self) -> str:
        return getattr(self.trajectory, "name", None) or str(self.trajectory)

    def label(self) -> str:
        return "/".join((self.robot_name, self.trajectory_name, self.controller,
                         self.conventions))

    def as_dict(self) -> dict:
        """JSON-ready: objects are described by name (gains and a friction object by
        value); :meth:`from_dict` reads it back."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in SCALE_GROUPS:
                v = dict(v)
            elif f.name == "nominal" and v is not None:
                v = v.source or v.name
            elif f.name == "gains" and v is not None:
                v = v.as_dict()
            elif f.name == "robot":
                v = self.robot_name
            elif f.name == "trajectory":
                v = self.trajectory_name
            elif f.name == "friction" and v is not None and not isinstance(v, str):
                v = v.model if v == Friction(v.model) else {  # a model other than by name
                    "model": v.model, "params": dataclasses.asdict(v.params),
                    "smooth_eps": v.smooth_eps,
                    "joint_scale": None if v.joint_scale is None else list(v.joint_scale),
                    "source": v.source}
            elif f.name == "plant" and not isinstance(v, str):
                v = getattr(v, "name", type(v).__name__)
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    to_dict = as_dict

    @classmethod
    def from_dict(cls, data: dict) -> RunSpec:
        """The spec :meth:`as_dict` wrote: ``from_dict(s.to_dict()) == s`` for every spec
        whose robot, trajectory, plant and nominal model are given by name (gains and
        friction objects come back by value). A field that held another object (a Robot,
        a plant object) comes back as its name, or is refused when no name stands for it."""
        if not isinstance(data, dict):
            raise ScaraPinError(f"a run spec must be a JSON object, got {type(data).__name__}")
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - fields
        if unknown:
            raise ScaraPinError(f"unknown run spec field(s) {', '.join(sorted(unknown))}; the "
                                f"fields are {', '.join(sorted(fields))}")
        plain = dict(data)
        if plain.get("gains") is not None:
            plain["gains"] = Gains.from_dict(plain["gains"])
        friction = plain.get("friction")
        if isinstance(friction, dict):  # a friction model given as an object
            try:
                plain["friction"] = Friction(
                    friction["model"], FrictionParams(**friction["params"]),
                    friction.get("smooth_eps"),
                    None if friction.get("joint_scale") is None
                    else tuple(friction["joint_scale"]),
                    friction.get("source", Friction.source))
            except (KeyError, TypeError) as exc:
                raise ScaraPinError(f"the spec's friction object is incomplete ({exc})"
                                    ) from None
        if plain.get("nominal") is not None:
            raise ScaraPinError("the spec's nominal model was a Robot object "
                                f"({plain['nominal']!r}); load it and pass nominal=")
        for k in SCALE_GROUPS:
            if k in plain:
                plain[k] = tuple(sorted(dict(plain[k] or {}).items()))
        for k in ("torque_limit", "noise_q", "noise_dq"):
            if isinstance(plain.get(k), list):
                plain[k] = tuple(plain[k])
        return cls(**plain)

    @classmethod
    def from_params(cls, params: dict) -> RunSpec:
        """A spec from flat parameters, with dotted scale keys (``mass_scale.tool``),
        as a sweep scenario writes them."""
        plain = {k: v for k, v in params.items() if "." not in k}
        for group in SCALE_GROUPS:
            items = tuple(sorted((k.split(".", 1)[1], v) for k, v in params.items()
                                 if k.startswith(group + ".")))
            if items:
                plain[group] = items
        unknown = set(plain) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ScaraPinError(f"unknown run parameter(s) {', '.join(sorted(unknown))}")
        return cls(**plain)

    def gains_or_default(self, robot):
        """The gains of this run: ``gains``, else the study's (SCARAs, torque gains) or
        the controller's rule at the run's control rate
        (:func:`~scara_pin.design.gain_rule.default_gains`); the law's own parameters
        by their default rules where not given; then ``gain_scale`` applied."""
        g = self.gains
        law = get_law(self.controller)
        if g is None:
            g = THESIS_GAINS if robot.is_scara and not law.acceleration_gains \
                else default_gains(robot, self.controller, control_rate=self.control_rate,
                                   control_delay=self.control_delay)
        return law.with_parameters(g).scaled(dict(self.gain_scale))


RunSpec.__doc__ += "\n    Fields (default):\n\n" + "".join(  # derived from the fields, not restated
    f"    {f.name} ({f.default!r}): {f.metadata['help'] or f.name}\n"
    for f in dataclasses.fields(RunSpec))


def _sweep_parameters() -> dict[str, Callable]:
    """Scenario parameter -> check(value) -> value, derived from RunSpec's fields."""
    out: dict[str, Callable] = {}
    for f in dataclasses.fields(RunSpec):
        check = f.metadata["check"]
        if f.metadata["sweep"]:
            out[f.name] = (lambda c, n: (lambda v: c(v, n)))(check, f.name)
    for group, keys in SCALE_KEYS.items():
        for key in keys:
            name = f"{group}.{key}"
            positive = group != "gain_scale"
            out[name] = (lambda n, p: (lambda v: _number(v, n, low=0.0, positive=p)))(
                name, positive)
    return out


#: Sweep scenario parameters: name -> check(value) (derived from :class:`RunSpec`).
SWEEP_PARAMETERS = _sweep_parameters()
#: The unit of each RunSpec field that has one, as its help text states it ("[kg]").
PARAMETER_UNITS: dict[str, str] = {
    f.name: m.group(1) for f in dataclasses.fields(RunSpec)
    if (m := re.search(r"\[([^\]]+)\]", f.metadata["help"]))}


# ------------------------------------------------------------------ what a run did
@dataclass(frozen=True)
class RunInfo:
    """What a run resolved and did (typed; JSON through :meth:`as_dict`).

    robot, trajectory, controller, conventions, preset : names of what ran
    joint_names, joint_units : the robot's joints and their units ("rad" or "m")
    payload_kg [kg], gravity [m/s^2]: the model's payload and g
    gains, torque_limit : the controller's gains (dict) and |u| limits [N m, N]
    speed_limit, actuators : the actuators' joint speed limits [rad/s, m/s] and the set's
    name (None: ideal torque sources)
    friction, friction_params : the friction model and its parameters
    reference, task_frame : the joint reference and the frame of task errors
    integrator, plant : the scheme and the plant's name
    dt [s], substeps, store_every, steps : the step taken, RK4 substeps per step, steps per
    stored sample, and steps in all
    control_rate [Hz], noise_q, noise_dq [rad, m, rad/s, m/s], seed : sampling and noise
    control_delay : the computation delay of sampled-data control [control samples]
    wall_time_s [s] : time of the integration (without compiling the kernels)
    compile_s [s] : time to compile or load the kernels the run uses (about 0 when loaded)
    closest_sin_elbow : the path's closest approach to the elbow singularity
    step_check : RK4's stability figures (fastest eigenvalue, largest stable step)
    robot_source : "rprr", "rrpr" or the absolute path of the URDF that ran
    nominal : the controller's model (source, payload_kg, mass_scale), or None
    """

    robot: str
    joint_names: tuple[str, ...]
    joint_units: tuple[str, ...]
    preset: str | None
    payload_kg: float
    gravity: float
    trajectory: str
    controller: str
    gains: dict
    torque_limit: list | None
    speed_limit: list | None
    actuators: str | None
    friction: str
    friction_params: dict
    reference: str
    task_frame: str
    conventions: str
    integrator: str
    plant: str
    dt: float
    substeps: int
    store_every: int
    steps: int
    control_rate: float | None
    noise_q: list
    noise_dq: list
    seed: int
    wall_time_s: float
    closest_sin_elbow: float | None
    step_check: dict | None = None
    robot_source: str = ""
    compile_s: float = 0.0
    nominal: dict | None = None
    control_delay: int = 0

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def torque_units(self) -> tuple[str, ...]:
        """'N m' or 'N' per joint (of u, tau_hat, friction)."""
        return tuple(force_unit(u) for u in self.joint_units)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunInfo:
        """Rebuild from :meth:`as_dict`; raises ScaraPinError on missing or wrong fields."""
        if not isinstance(data, dict):
            raise ScaraPinError("run information must be a JSON object")
        names = {f.name for f in dataclasses.fields(cls)}
        required = {f.name for f in dataclasses.fields(cls)
                    if f.default is dataclasses.MISSING}
        missing = required - set(data)
        if missing:
            raise ScaraPinError(f"run information lacks {', '.join(sorted(missing))}")
        kw = {k: v for k, v in data.items() if k in names}
        for k in ("joint_names", "joint_units"):
            if not isinstance(kw[k], (list, tuple)) or not all(isinstance(x, str)
                                                                for x in kw[k]):
                raise ScaraPinError(f"run information field {k} must be a list of names")
            kw[k] = tuple(kw[k])
        for k in ("dt", "gravity", "wall_time_s", "payload_kg"):
            if isinstance(kw[k], bool) or not isinstance(kw[k], (int, float)):
                raise ScaraPinError(f"run information field {k} must be a number, "
                                    f"got {kw[k]!r}")
        for k in ("substeps", "store_every", "steps", "seed"):
            if isinstance(kw[k], bool) or not isinstance(kw[k], int):
                raise ScaraPinError(f"run information field {k} must be an integer, "
                                    f"got {kw[k]!r}")
        return cls(**kw)
