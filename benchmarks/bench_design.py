"""The design studies' times against their goals, with a baseline of 16,000 raw
``pin.aba`` calls measured in the same run: one sizing of one robot (goal <= 60 s on 2
cores), the design map's default grid (goal <= 120 s on 2 cores), one identification from
recorded data (goal <= 5 s).

Run:  python benchmarks/bench_design.py [--repeats 3] [--skip-map]

Prints the median over ``repeats`` runs of the identification, and one run each of the
sizing (per robot) and the map (they take tens of seconds; their own counts are printed).
"""

from __future__ import annotations

import argparse
import statistics
import time

from baseline import median_time, raw_aba

from scara_pin.dynamics.identification import identify
from scara_pin.engineering.design_map import design_map
from scara_pin.engineering.identification import run_identification
from scara_pin.engineering.sizing import size_actuators


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-map", action="store_true")
    args = ap.parse_args()
    baseline = median_time(raw_aba, args.repeats)
    print(f"baseline: 16,000 pin.aba calls in {1e3 * baseline:.1f} ms (median of "
          f"{args.repeats})")
    run, rec = run_identification("rprr", payload=2.0, noise_tau=0.2, noise_q=1e-6)
    data = {"t": rec.t, "q": rec.q, "tau": rec.u}
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        identify(run.identification.robot, data)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    print(f"identification from {len(rec.t)} samples of 4 joints: {med:.2f} s "
          f"({med / baseline:.0f} x the baseline; goal <= 5 s: "
          f"{'met' if med <= 5.0 else 'MISSED'})")
    for name in ("rprr", "rrpr"):
        t0 = time.perf_counter()
        s = size_actuators(name, cycle_time_s=0.5, payload=2.0)
        wall = time.perf_counter() - t0
        print(f"sizing {name} for 0.5 s: {wall:.1f} s, {s.timings} timings, {s.pruned} "
              f"pruned, {s.total_power_w:g} W (goal <= 60 s: "
              f"{'met' if wall <= 60.0 else 'MISSED'})")
    if not args.skip_map:
        t0 = time.perf_counter()
        m = design_map()
        wall = time.perf_counter() - t0
        print(f"design map, default grid ({len(m.records)} points, 2 robots each): "
              f"{wall:.1f} s (goal <= 120 s: {'met' if wall <= 120.0 else 'MISSED'})")


if __name__ == "__main__":
    main()
