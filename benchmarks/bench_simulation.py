"""Speed of the closed-loop simulation: one study run, the 24-run matrix, and
``solve_ivp`` on the same closed loop, with a profile of where the time goes.

Run:  python benchmarks/bench_simulation.py [--repeats 5] [--scipy-cap 180] [--no-profile]

The study's stiff case: variant (rprr), linear-1, APD-SMC, ROS2 at 0.5 ms. It is
timed under both conventions. ``solve_ivp`` (Radau, rtol 1e-5, with the same
analytic closed-loop Jacobian, and again with scipy's finite-difference Jacobian)
runs on the same closed loop with a wall-clock cap. With sign(dq) friction the
ODE is discontinuous, so the scipy comparison is also run with a smooth sign
(tanh, eps = 0.01 rad/s), where both must agree.
Goals (issue 3): a study run <= 0.25 s; the 24-run matrix <= 10 s; >= 100x
faster than solve_ivp at matching metrics (joint 2 mean error within 1 %).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time
import warnings

import numpy as np

from scara_pin.experiments import RunSpec, run_many
from scara_pin.friction import Friction
from scara_pin.metrics import joint_error
from scara_pin.params import ScaraPinError
from scara_pin.simulate import simulate
from scara_pin.trajectory import STUDY_TRAJECTORIES, SingularPathWarning

CASE = ("rprr", "linear-1", "apd-smc")


def timed(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scipy-cap", type=float, default=180.0, help="wall-clock cap [s]")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--skip-scipy", action="store_true", help="leave out the solve_ivp part")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", SingularPathWarning)

    print(f"study case {'/'.join(CASE)}, ROS2, dt 0.5 ms (4000 steps); median of "
          f"{args.repeats} runs")
    for conv in ("published", "physical"):
        calls, integ = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            r = simulate(*CASE, conventions=conv, dt=5e-4)
            calls.append(time.perf_counter() - t0)
            integ.append(r.settings["wall_time_s"])
        t_call, t_int = statistics.median(calls), statistics.median(integ)
        print(f"  {conv:9s}: simulate() {t_call:.3f} s, of which integration {t_int:.3f} s "
              f"({t_int / 4000 * 1e6:.0f} us/step)")

    keys = [(rb, tr, c) for rb in ("rprr", "rrpr") for tr in STUDY_TRAJECTORIES
            for c in ("pd", "pd-smc", "apd-smc")]
    for conv in ("published", "physical"):
        t0 = time.perf_counter()
        for k in keys:
            simulate(*k, conventions=conv)
        print(f"  24-run matrix ({conv}, default steps), one by one: "
              f"{time.perf_counter() - t0:.2f} s")
        for workers in (1, 2):
            t0 = time.perf_counter()
            run_many([RunSpec(*k, conventions=conv) for k in keys], workers=workers)
            print(f"  24-run matrix ({conv}), lockstep batches on {workers} worker(s): "
                  f"{time.perf_counter() - t0:.2f} s")

    print(f"\nsolve_ivp on the same closed loop (cap {args.scipy_cap:g} s):")
    cases = [("published conventions (sign friction, held reference)",
              dict(conventions="published", dt=5e-4)),
             ("physical conventions, smooth sign (tanh, eps 0.01)",
              dict(conventions="physical", dt=5e-4,
                   friction=Friction("dissipative", smooth_eps=0.01)))]
    if args.skip_scipy:
        cases = []
    for label, kw in cases:
        ros2_t, ros2 = timed(lambda kw=kw: simulate(*CASE, **kw), args.repeats)
        e2 = joint_error(ros2)["mean"][1]
        print(f"  {label}\n    ros2 at 0.5 ms: {ros2_t:.3f} s, joint-2 mean error {e2:.6e} rad")
        for jac_label, options in (("analytic Jacobian", {}),
                                   ("finite-difference Jacobian", {"use_jacobian": False})):
            opts = dict(method="Radau", rtol=1e-5, max_wall_s=args.scipy_cap, **options)
            t0 = time.perf_counter()
            try:
                ref = simulate(*CASE, integrator="scipy", scipy_options=opts, **kw)
            except ScaraPinError as exc:
                print(f"    Radau ({jac_label}): {exc}")
                continue
            t_ref = time.perf_counter() - t0
            e_ref = joint_error(ref)["mean"][1]
            print(f"    Radau ({jac_label}): {t_ref:.2f} s, joint-2 mean error {e_ref:.6e} rad; "
                  f"ros2 is {t_ref / ros2_t:.1f}x faster, metric difference "
                  f"{100 * abs(e2 - e_ref) / abs(e_ref):.3f} %")

    if not args.no_profile:
        prof = cProfile.Profile()
        prof.enable()
        simulate(*CASE, conventions="published", dt=5e-4)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        print("\nprofile of one study run (tottime, cProfile inflates small calls):")
        print("\n".join(buf.getvalue().splitlines()[6:22]))
    np.set_printoptions()


if __name__ == "__main__":
    main()
