"""Time to find the standard cycle's minimum time (TOPP-RA, both legs, replay included) for
one robot, payload and actuator set, against a baseline of 16,000 raw ``pin.aba`` calls
measured in the same run.

Run:  python benchmarks/bench_cycle.py [--repeats 5]

Prints the median over ``repeats`` runs per robot and payload. Goal: at most 2 s each.
"""

from __future__ import annotations

import argparse
import statistics
import time

from baseline import median_time, raw_aba

from scara_pin.motion.cycle import cycle_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    baseline = median_time(raw_aba, args.repeats)
    print(f"baseline: 16,000 pin.aba calls in {1e3 * baseline:.1f} ms (median of "
          f"{args.repeats})")
    cycle_time("rprr", payload=0.0)  # warm the imports
    for name in ("rprr", "rrpr"):
        for payload in (0.0, 2.0):
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                c = cycle_time(name, payload=payload)
                times.append(time.perf_counter() - t0)
            med = statistics.median(times)
            print(f"{name}, {payload:g} kg: cycle {c.cycle_time_s:.4f} s found in "
                  f"{1e3 * med:.0f} ms ({med / baseline:.1f} x the baseline; goal <= 2 s: "
                  f"{'met' if med <= 2.0 else 'MISSED'})")


if __name__ == "__main__":
    main()
