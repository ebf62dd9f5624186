"""Sweep throughput: study runs per second on 1 and 2 local worker processes.

Run:  python benchmarks/bench_sweep.py [--runs 24] [--repeats 5]

The study's stiff case (variant, linear-1, APD-SMC, published conventions, ROS2
at the default step) repeated over a payload grid, through ``run_sweep`` (the
same path as ``scara-pin sweep``: runs.jsonl written per run, tables at the end).
Median of ``repeats`` sweeps on 1 and 2 workers, one run per task. Goals: 2 workers
faster than 1, and >= 40 study runs per second on 2 workers.

Measured in the same run, as the baseline: the two Pinocchio calls of each ROS2 step
alone (``computeABADerivatives`` and ``aba`` from Python), which bound an engine that
calls Pinocchio from Python. The engine's step now runs the generated dynamics
(:mod:`scara_pin.dynamics.codegen`) in compiled code instead, so it passes that bound; the ratio
still says how the machine ran, which the rate alone does not.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np
import pinocchio as pin

from scara_pin import load_robot
from scara_pin.sweeps.sweep import parse_scenario, run_sweep

T_END = 2.0  # s, the study's runs


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"{args.runs} study runs per sweep, {os.cpu_count()} cores; median of "
          f"{args.repeats} sweeps")
    for label, dt in (("dt = h/2 = 1/1999 s, the step the goal was set at", 1 / 1999),
                      ("dt = h/4 = 1/3998 s, the default now", None)):
        base_params = {"robot": "rprr", "trajectory": "linear-1", "controller": "apd-smc",
                       "conventions": "published"}
        if dt is not None:
            base_params["dt"] = dt
        n_steps = round(T_END * (1999 if dt is not None else 3998))
        scenario = parse_scenario({
            "name": "bench", "base": base_params,
            "grid": {"payload": [float(x) for x in np.linspace(0.0, 2.0, args.runs)]},
        })
        print(f" {label} ({n_steps} steps):")
        measure(scenario, n_steps, args)


def pinocchio_floor(n_steps: int, repeats: int = 7) -> float:
    """Seconds per study run of the two Pinocchio calls of each ROS2 step alone, median
    of ``repeats``: no engine that calls Pinocchio from Python runs faster."""
    robot = load_robot("rprr")
    model, data = robot.model, robot.data
    q, v, tau = np.full(4, 0.3), np.full(4, 0.1), np.full(4, 0.2)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n_steps):
            pin.computeABADerivatives(model, data, q, v, tau)
            pin.aba(model, data, q, v, tau)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def measure(scenario, n_steps: int, args) -> None:
    floor = pinocchio_floor(n_steps)
    print(f"  baseline: the Pinocchio calls alone take {floor * 1e3:.1f} ms a run "
          f"({floor / n_steps * 1e6:.2f} us a step): {2 / floor:.0f} runs/s on 2 workers for a "
          "step that called them")
    base = None
    for workers in (1, 2):
        times = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_sweep(scenario, f"{tmp}/out", workers=workers, figures=False)
                times.append(time.perf_counter() - t0)
        t = statistics.median(times)
        base = base or t
        rate = args.runs / t
        print(f"  {workers} worker(s): {t:.2f} s, {rate:.1f} runs/s ({base / t:.2f}x 1 "
              f"worker; {rate / (workers / floor):.0%} of the Pinocchio bound; goal on 2: "
              ">= 40 runs/s and faster than 1)")


if __name__ == "__main__":
    main()
