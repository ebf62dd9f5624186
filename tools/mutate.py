"""A plain mutation harness: apply each fault of ``tools/mutants.py`` to a copy of the
repository, clear numba's cache, run the fault's tests, and print the killed/survived
table. By hand or nightly, not in ``.ci/run`` (each fault recompiles the kernels).

Run:  python tools/mutate.py [--only ID ...] [--timeout 900] [--json out.json]

A fault its own tests miss is run against the whole suite (``tests/``) before it is called a
survivor, unless ``--own-tests-only``.

A fault is *killed* when its tests fail (pytest exit status 1), *survived* when they pass,
and *error* when they cannot run (exit status >= 2, a timeout). The copy is fresh for each
fault, so the working tree is never changed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
from mutants import MUTANTS  # noqa: E402

from scara_pin.core.errors import ScaraPinError  # noqa: E402
from scara_pin.core.io import text_writer, write_file  # noqa: E402
from scara_pin.core.validation import suggestion  # noqa: E402

#: Faults judged equivalent (no observable behaviour changes), with the reason.
EQUIVALENT: dict[str, str] = {}
_IGNORE_ANYWHERE = shutil.ignore_patterns(".venv", ".git", "build", "__pycache__", "*.nbi",
                                         "*.nbc", "*.egg-info")
#: Output folders at the repository's top only (scara_pin/report is the package's floor).
_IGNORE_AT_TOP = {"report", "sweeps", "docs/_build"}


def IGNORE(folder: str, names: list[str]) -> set[str]:
    """What the copy leaves out: caches and builds anywhere, output folders at the top."""
    rel = Path(folder).resolve().relative_to(ROOT)
    top = {n for n in names if (str(rel / n) if str(rel) != "." else n) in _IGNORE_AT_TOP}
    return set(_IGNORE_ANYWHERE(folder, names)) | top


class Stopped(BaseException):
    """SIGTERM or SIGINT: raised in the main thread so that the fault's test process group
    is killed and its copy of the repository removed on the way out."""


def _stop(signum, frame):
    raise Stopped(signum)


def _run_tests(argv: list[str], *, cwd: Path, env: dict, timeout: float) -> tuple[int, str]:
    """(exit status, last line of output) of pytest in a session of its own, so that a
    timeout or a signal kills it with every process it started."""
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, (out.strip().splitlines() or [""])[-1]
    except subprocess.TimeoutExpired:
        return 99, f"timeout after {timeout:g} s"
    finally:
        try:  # the whole group: the pytest child's own children may outlive it
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def run_one(mutant, timeout: float, whole_suite: bool = True) -> dict:
    """Apply one fault to a fresh copy and run its tests; a fault they miss is run against
    the whole suite before it is called a survivor (``whole_suite``)."""
    mid, rel, old, new, tests = mutant
    with tempfile.TemporaryDirectory(prefix=f"mutant-{mid}-") as tmp:
        work = Path(tmp) / "repo"
        shutil.copytree(ROOT, work, ignore=IGNORE)
        path = work / rel
        try:
            text = path.read_text()
        except OSError as exc:  # the fault names a file the copy lacks
            return {"id": mid, "file": rel, "status": "error",
                    "detail": f"cannot read {rel}: {exc.strerror or exc}"}
        if text.count(old) != 1:
            return {"id": mid, "status": "error", "detail": "the fault does not apply once"}
        path.write_text(text.replace(old, new))
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
               "SCARA_PIN_CACHE_DIR": str(Path(tmp) / "cache"), "PYTHONPATH": str(work)}
        t0 = time.perf_counter()
        pytest = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider"]
        code, tail = _run_tests([*pytest, "-n", "0", *tests.split()], cwd=work, env=env,
                                timeout=timeout)
        scope = "its tests"
        if code == 0 and whole_suite:  # a survivor of its own tests meets the whole suite
            code, tail = _run_tests([*pytest, "tests"], cwd=work, env=env, timeout=timeout)
            scope = "the whole suite"
        status = "killed" if code == 1 else "survived" if code == 0 else "error"
        return {"id": mid, "file": rel, "status": status, "seconds": time.perf_counter() - t0,
                "scope": scope, "detail": tail}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as the package's CLI
        self.exit(2, f"mutate: error: {message} (see --help)\n")


def _timeout(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return value


def main(argv=None) -> int:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="ID", help="fault ids to run (default all)")
    ap.add_argument("--timeout", type=_timeout, default=900.0,
                    help="per fault [s] (default: 900)")
    ap.add_argument("--json", help="write the results as JSON (default: none)")
    ap.add_argument("--own-tests-only", action="store_true",
                    help="call a fault its own tests miss a survivor without running the "
                         "whole suite (default: the whole suite decides)")
    args = ap.parse_args(argv)
    known = {m[0] for m in MUTANTS}
    unknown = [m for m in args.only or () if m not in known]
    if unknown:
        ap.error(f"unknown fault id {unknown[0]!r}{suggestion(unknown[0], known)}; the ids "
                 "are the first field of each fault in tools/mutants.py")
    todo = [m for m in MUTANTS if not args.only or m[0] in args.only]
    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    results = []
    try:
        for k, m in enumerate(todo, start=1):
            r = run_one(m, args.timeout, whole_suite=not args.own_tests_only)
            results.append(r)
            print(f"[{k}/{len(todo)}] {r['status']:8s} {r['id']:24s} "
                  f"{r.get('seconds', 0):6.1f} s  {r.get('scope', '')}: {r['detail'][:60]}",
                  flush=True)
    except Stopped as stop:
        signum = stop.args[0]
        print(f"mutate: {'interrupted' if signum == signal.SIGINT else 'terminated'} after "
              f"{len(results)} of {len(todo)} faults; nothing written", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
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
