"""Sweep throughput: study runs per second on 1 and 2 local worker processes.

Run:  python benchmarks/bench_sweep.py [--runs 24] [--repeats 3]

The study's stiff case (variant, linear-1, APD-SMC, published conventions, ROS2
at the default step) repeated over a payload grid, through ``run_sweep`` (the
same path as ``scara-pin sweep``: runs.jsonl written per run, tables at the end).
Median of ``repeats`` sweeps, with lockstep batching (the default) and without
(one run per task), on 1 and 2 workers. Goal (issue 5): >= 8 study runs per second
with 2 workers.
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
    scenario = parse_scenario({
        "name": "bench",
        "base": {"robot": "rprr", "trajectory": "linear-1", "controller": "apd-smc",
                 "conventions": "published"},
        "grid": {"payload": [float(x) for x in np.linspace(0.0, 2.0, args.runs)]},
    })
    print(f"{args.runs} study runs per sweep, {os.cpu_count()} cores; median of "
          f"{args.repeats} sweeps")
    base = None
    for lockstep in (False, True):
        for workers in (1, 2):
            times = []
            for _ in range(args.repeats):
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    run_sweep(scenario, f"{tmp}/out", workers=workers, figures=False,
                              lockstep=lockstep)
                    times.append(time.perf_counter() - t0)
            t = statistics.median(times)
            base = base or t
            mode = "lockstep batches" if lockstep else "one run per task"
            print(f"  {mode:16s}, {workers} worker(s): {t:.2f} s, {args.runs / t:.2f} runs/s "
                  f"({base / t:.2f}x the 1-worker process pool)")


if __name__ == "__main__":
    main()
