"""Time of the full comparison report (``scara-pin report``), per section, against a
baseline of 16,000 raw ``pin.aba`` calls measured in the same run.

Run:  python benchmarks/bench_report.py [--repeats 1] [--quick] [--workers N] [--cold]

The kernels are loaded (or compiled, once) before the clock starts: the figure is the
report with a warm kernel cache, as a user's second run. Prints each section's time
(median over ``repeats``), the total, the distinct simulations, and the ratio of the total
to the baseline (the median of 7 baselines taken before and after each report). Goal
(issue 19): at most 1,400 x the baseline. ``--cold`` also times the first compile of
every kernel, in a fresh process with an empty numba cache (what a fresh install pays
once, before its first report).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baseline import raw_aba

from scara_pin.report.build import write_report
from scara_pin.sweeps.warmup import warm_up

GOAL = 1400.0


def cold_compile() -> float:
    """Time [s] of importing scara-pin (its laws compile on import) and :func:`warm_up`,
    in a fresh process with an empty numba cache (and no generated dynamics)."""
    code = ("import time; t = time.perf_counter(); from scara_pin.sweeps.warmup import warm_up; "
            "warm_up(); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env={**os.environ, "NUMBA_CACHE_DIR": cache,
                                                  "SCARA_PIN_CACHE_DIR": cache})
    return float(out.stdout.split()[-1])


def baselines(n: int = 7) -> list[float]:
    return [raw_aba() for _ in range(n)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1, help="reports to build (default 1)")
    ap.add_argument("--quick", action="store_true", help="the reduced report")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    ap.add_argument("--cold", action="store_true",
                    help="also time the first compile (empty numba cache, fresh process)")
    args = ap.parse_args(argv)
    if args.cold:
        print(f"import and first compile of every kernel (empty cache): {cold_compile():.1f} s")
    warm_up(lambda m: print(m, file=sys.stderr))
    base, runs = baselines(), []
    for i in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "report"
            t0 = time.perf_counter()
            write_report(out, quick=args.quick, workers=args.workers)
            total = time.perf_counter() - t0
            runs.append((total, json.loads((out / "timings.json").read_text())))
        base += baselines()
        print(f"report {i + 1}/{args.repeats}: {total:.1f} s", file=sys.stderr)
    baseline = statistics.median(base)
    total = statistics.median(t for t, _ in runs)
    timings = [t for _, t in runs]
    print(f"baseline: 16,000 raw pin.aba calls {1e3 * baseline:.1f} ms (median of "
          f"{len(base)}, before and after each report)")
    print(f"{'section':22s} {'time [s]':>9s} {'x baseline':>11s} {'CPU [s]':>8s}  (the CPU "
          "of the process that built it, without its workers)")
    for key in timings[0]["sections_s"]:
        s = statistics.median(t["sections_s"][key] for t in timings)
        c = statistics.median(t["sections_cpu_s"][key] for t in timings)
        print(f"{key:22s} {s:9.1f} {s / baseline:11.0f} {c:8.1f}")
    ratio = total / baseline
    print(f"{'total':22s} {total:9.1f} {ratio:11.0f}   ({timings[0]['simulations']} distinct "
          f"simulations; {'quick' if args.quick else 'full'} report, median of "
          f"{args.repeats})")
    print(f"goal: total <= {GOAL:,.0f} x the baseline "
          f"({GOAL * baseline:.1f} s here): {'met' if ratio <= GOAL else 'MISSED'}")


if __name__ == "__main__":
    main()
