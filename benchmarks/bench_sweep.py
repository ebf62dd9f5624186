"""Sweep throughput: study runs per second on 1 and 2 local worker processes.

Run:  python benchmarks/bench_sweep.py [--runs 24] [--repeats 3]

The study's stiff case (variant, linear-1, APD-SMC, published conventions, ROS2
at the default step) repeated over a payload grid, through ``run_sweep`` (the
same path as ``scara-pin sweep``: runs.jsonl written per run, tables at the end).
Median of ``repeats`` sweeps on 1 and 2 workers, one run per task. Goals: 2 workers
faster than 1, and >= 40 study runs per second on 2 workers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

from scara_pin.sweep import parse_scenario, run_sweep


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"{args.runs} study runs per sweep, {os.cpu_count()} cores; median of "
          f"{args.repeats} sweeps")
    for label, dt in (("dt = h/2 = 1/1999 s (4000 steps, the step the goal was set at)",
                       1 / 1999), ("dt = h/4, the default now (8000 steps)", None)):
        base_params = {"robot": "rprr", "trajectory": "linear-1", "controller": "apd-smc",
                       "conventions": "published"}
        if dt is not None:
            base_params["dt"] = dt
        scenario = parse_scenario({
            "name": "bench", "base": base_params,
            "grid": {"payload": [float(x) for x in np.linspace(0.0, 2.0, args.runs)]},
        })
        print(f" {label}:")
        measure(scenario, args)


def measure(scenario, args) -> None:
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
        print(f"  {workers} worker(s): {t:.2f} s, {args.runs / t:.1f} runs/s "
              f"({base / t:.2f}x 1 worker; goal on 2: >= 40 runs/s and faster than 1)")


if __name__ == "__main__":
    main()
