"""The CLI's start: CPU time of ``scara-pin --help``, of a mistyped option (its one-line
error), of ``import scara_pin`` and of a command that loads the library (``dynamics``),
each in a fresh process, against a baseline of a bare ``python -c pass`` measured in the
same run.

Run:  python benchmarks/bench_start.py [--repeats 5]

Prints the median CPU time (user + system, of the child) over ``repeats`` starts.
Goals: ``--help`` and a bad option <= 0.5 s, ``import scara_pin`` <= 1 s, ``dynamics``
<= 1.5 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys


def cpu(argv: list[str]) -> float:
    """The child's user + system CPU time [s]."""
    before = os.times()
    subprocess.run(argv, capture_output=True)
    after = os.times()
    return (after.children_user - before.children_user
            + after.children_system - before.children_system)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    cases = {"python -c pass (baseline)": ([py, "-c", "pass"], None),
             "scara-pin --help": ([py, "-m", "scara_pin.cli", "--help"], 0.5),
             "scara-pin simulate --robot rprr --contoller pd (bad option)":
                 ([py, "-m", "scara_pin.cli", "simulate", "--robot", "rprr", "--contoller",
                   "pd"], 0.5),
             "import scara_pin": ([py, "-c", "import scara_pin"], 1.0),
             # the library loaded: Pinocchio, numba's cached kernels, one robot's dynamics
             "scara-pin dynamics --robot rprr --q 0 0 0 0 --json":
                 ([py, "-m", "scara_pin.cli", "dynamics", "--robot", "rprr", "--q", "0", "0",
                   "0", "0", "--json"], 1.5)}
    base = None
    for label, (argv, goal) in cases.items():
        med = statistics.median(cpu(argv) for _ in range(args.repeats))
        base = med if base is None else base
        verdict = "" if goal is None else \
            f"; goal <= {goal:g} s: {'met' if med <= goal else 'MISSED'}"
        print(f"{label}: {med:.3f} s CPU ({med / base:.1f} x the baseline{verdict})")


if __name__ == "__main__":
    main()
