"""Child processes that never outlive scara-pin.

Every process scara-pin starts (pool workers, the meshcat server) calls
:func:`die_with_parent` first: on Linux the kernel kills it when its parent dies
(``PR_SET_PDEATHSIG``, which also covers SIGKILL to the parent), and everywhere a
watchdog thread exits it once the parent PID changes.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor


def die_with_parent(parent: int | None = None, *, poll_s: float = 0.5) -> None:
    """Exit this process when ``parent`` (default: the current parent) exits."""
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - exotic libc
            pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(poll_s)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def worker_init() -> None:
    """Initializer of pool workers: die with the parent; let the parent handle Ctrl-C;
    SIGTERM ends a worker at once, without the parent's handler that a fork copies
    (which would raise inside the worker and print its traceback)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent()


def terminate_pool(pool) -> None:
    """Stop a ``ProcessPoolExecutor`` now: cancel what is queued, kill its workers.

    ``shutdown(wait=True)`` would wait for the running tasks to finish; on a signal
    that may take minutes. (``ProcessPoolExecutor.terminate_workers`` arrives only in
    Python 3.14, hence the executor's process table.)
    """
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=2)
        if p.is_alive():
            p.kill()


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator:
    """A process pool whose workers die with this process; on an error or a signal
    (SIGINT, SIGTERM) the workers are killed at once instead of being waited for."""
    pool = ProcessPoolExecutor(max_workers=workers, initializer=worker_init)
    try:
        yield pool
    except BaseException:
        terminate_pool(pool)
        raise
    pool.shutdown(wait=True)
