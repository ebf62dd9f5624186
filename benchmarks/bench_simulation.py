"""Speed of the engine, as ratios to raw Pinocchio measured in the same process.

Run:  python benchmarks/bench_simulation.py [--repeats 7] [--skip-scipy]

Baseline: 16,000 raw ``pin.aba`` calls (the study run's 4000 steps need 4000
``computeABADerivatives`` + 4000 ``aba``; 16,000 aba calls is the yardstick the
issue fixes). Printed, each the median of ``repeats``:

- one study run (rprr, linear-1, APD-SMC, 2 s at 0.5 ms, ROS2) under both
  conventions: goal <= 2x the baseline;
- the 24-run study matrix in one process: goal <= 60x the baseline;
- the first run of a fresh process with the kernel cache warm: goal <= 0.4 s;
- solve_ivp (Radau, rtol 1e-5, analytic Jacobian) on the same loop, with a smooth
  friction sign, against ROS2.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
import warnings

from baseline import median_time, raw_aba

import scara_pin as sp
from scara_pin.core.errors import ScaraPinError
from scara_pin.metrics.tracking import joint_error
from scara_pin.motion.trajectory import STUDY_TRAJECTORIES, SingularPathWarning
from scara_pin.sim.batch import run_many
from scara_pin.sim.simulate import StepWarning
from scara_pin.sim.spec import RunSpec

CASE = ("rprr", "linear-1", "apd-smc")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--skip-scipy", action="store_true", help="leave out solve_ivp")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", SingularPathWarning)
    warnings.simplefilter("ignore", StepWarning)  # 0.5 ms on the held reference, as the goal
    sp.simulate(*CASE, t_end=0.01)  # compile or load the kernels first

    base = median_time(lambda: raw_aba(16000), args.repeats)
    print(f"baseline: 16,000 raw pin.aba calls {base * 1e3:.1f} ms "
          f"({base / 16000 * 1e6:.2f} us each); median of {args.repeats}")
    for conv in ("published", "physical"):
        walls: list[float] = []
        t = median_time(lambda c=conv, w=walls: w.append(
            sp.simulate(*CASE, conventions=c, dt=5e-4).info.wall_time_s), args.repeats)
        step = statistics.median(walls) / 4000 * 1e6
        print(f"  study run ({conv:9s}, 4000 ROS2 steps): {t * 1e3:6.1f} ms = "
              f"{t / base:.2f}x baseline (goal <= 2); integration {step:.2f} us/step")

    keys = [(rb, tr, c) for rb in ("rprr", "rrpr") for tr in STUDY_TRAJECTORIES
            for c in ("pd", "pd-smc", "apd-smc")]
    for conv, dt, label in (("published", 1 / 1999, "h/2, the step of the goal"),
                            ("published", None, "h/4, the default now"),
                            ("physical", None, "0.5 ms, the default")):
        specs = [RunSpec(*k, conv, dt=dt) for k in keys]
        t = median_time(lambda s=specs: run_many(s, workers=1), max(3, args.repeats // 2))
        print(f"  24-run matrix ({conv:9s}, {label}), 1 process: {t:.2f} s = "
              f"{t / base:.1f}x baseline (goal <= 60 at the goal's step)")
        t2 = median_time(lambda s=specs: run_many(s, workers=2), 3)
        print(f"  24-run matrix ({conv:9s}), 2 worker processes: {t2:.2f} s "
              f"({t / t2:.2f}x the single process)")

    code = ("import time; t0 = time.perf_counter(); import scara_pin as sp; t1 = "
            "time.perf_counter(); sp.simulate('rprr', 'linear-1', 'apd-smc', dt=5e-4); "
            "print(t1 - t0, time.perf_counter() - t1)")
    firsts = []
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True).stdout.split()
        firsts.append((float(out[0]), float(out[1])))
    imp, first = (statistics.median(x) for x in zip(*firsts, strict=True))
    print(f"  fresh process, kernel cache warm: import {imp:.2f} s, first study run "
          f"{first:.3f} s (goal <= 0.4 s)")

    if args.skip_scipy:
        return
    fric = sp.Friction("dissipative", smooth_eps=0.01)
    kw = dict(conventions="physical", dt=5e-4, friction=fric)
    t_ros2 = median_time(lambda: sp.simulate(*CASE, **kw), args.repeats)
    e2 = joint_error(sp.simulate(*CASE, **kw))["mean"][1]
    t0 = time.perf_counter()
    try:
        ref = sp.simulate(*CASE, integrator="scipy",
                          scipy_options=dict(method="Radau", rtol=1e-5, max_wall_s=300), **kw)
    except ScaraPinError as exc:
        print(f"  solve_ivp Radau: {exc}")
        return
    t_ref = time.perf_counter() - t0
    e_ref = joint_error(ref)["mean"][1]
    print(f"  solve_ivp Radau (rtol 1e-5, analytic Jacobian, smooth sign): {t_ref:.2f} s, "
          f"{t_ref / t_ros2:.0f}x ROS2; joint-2 mean error differs by "
          f"{100 * abs(e2 - e_ref) / abs(e_ref):.3f} %")


if __name__ == "__main__":
    main()
