"""A plain mutation harness: apply each fault of ``tools/mutants.py`` to a copy of the
repository, clear numba's cache, run the fault's tests, and print the killed/survived
table. By hand or nightly, not in ``.ci/run`` (each fault recompiles the kernels).

Run:  python tools/mutate.py [--only ID ...] [--timeout 900] [--json out.json]

A fault is *killed* when its tests fail (pytest exit status 1), *survived* when they pass,
and *error* when they cannot run (exit status >= 2, a timeout). The copy is fresh for each
fault, so the working tree is never changed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
from mutants import MUTANTS  # noqa: E402

from scara_pin.io import text_writer, write_file  # noqa: E402
from scara_pin.params import ScaraPinError  # noqa: E402

#: Faults judged equivalent (no observable behaviour changes), with the reason.
EQUIVALENT: dict[str, str] = {}
IGNORE = shutil.ignore_patterns(".venv", ".git", "build", "__pycache__", "*.nbi", "*.nbc",
                                "report", "docs/_build", "sweeps", "*.egg-info")


def run_one(mutant, timeout: float) -> dict:
    mid, rel, old, new, tests = mutant
    with tempfile.TemporaryDirectory(prefix=f"mutant-{mid}-") as tmp:
        work = Path(tmp) / "repo"
        shutil.copytree(ROOT, work, ignore=IGNORE)
        path = work / rel
        text = path.read_text()
        if text.count(old) != 1:
            return {"id": mid, "status": "error", "detail": "the fault does not apply once"}
        path.write_text(text.replace(old, new))
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
               "PYTHONPATH": str(work)}
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q",
                                   "-p", "no:cacheprovider", *tests.split()],
                                  cwd=work, env=env, capture_output=True, text=True,
                                  timeout=timeout)
            code = proc.returncode
            tail = (proc.stdout.strip().splitlines() or [""])[-1]
        except subprocess.TimeoutExpired:
            code, tail = 99, f"timeout after {timeout:g} s"
        status = "killed" if code == 1 else "survived" if code == 0 else "error"
        return {"id": mid, "file": rel, "status": status, "seconds": time.perf_counter() - t0,
                "detail": tail}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", help="fault ids to run (default all)")
    ap.add_argument("--timeout", type=float, default=900.0, help="per fault [s]")
    ap.add_argument("--json", help="write the results as JSON")
    args = ap.parse_args()
    todo = [m for m in MUTANTS if not args.only or m[0] in args.only]
    results = []
    for k, m in enumerate(todo, start=1):
        r = run_one(m, args.timeout)
        results.append(r)
        print(f"[{k}/{len(todo)}] {r['status']:8s} {r['id']:24s} {r.get('seconds', 0):6.1f} s"
              f"  {r['detail'][:70]}", flush=True)
    killed = sum(r["status"] == "killed" for r in results)
    survived = [r for r in results if r["status"] == "survived"]
    errors = [r for r in results if r["status"] == "error"]
    counted = len(results) - len(errors) - sum(r["id"] in EQUIVALENT for r in survived)
    print(f"\n{killed} killed, {len(survived)} survived, {len(errors)} errors of "
          f"{len(results)}; killed / non-equivalent: {killed}/{counted} = "
          f"{100 * killed / max(counted, 1):.0f} %")
    for r in survived:
        why = EQUIVALENT.get(r["id"])
        print(f"  survived: {r['id']} ({r['file']})" + (f": equivalent, {why}" if why else ""))
    if args.json:
        try:  # whole or not at all; an OS error is one line
            write_file(args.json, text_writer(json.dumps(results, indent=1)), overwrite=True)
        except ScaraPinError as exc:
            print(f"mutate: error: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
