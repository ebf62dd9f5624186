"""Child processes that never outlive scara-pin.

Every process scara-pin starts (pool workers, a :class:`ForkedCall`, the meshcat
server) calls :func:`die_with_parent` first: on Linux the kernel kills it when its parent dies
(``PR_SET_PDEATHSIG``, which also covers SIGKILL to the parent), and everywhere a
watchdog thread exits it once the parent PID changes.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor

from .errors import ScaraPinError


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


def _forked_main(send, fn: Callable, args: tuple) -> None:
    worker_init()
    try:
        message = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the parent
        try:
            pickle.dumps(exc)
            message = ("error", exc)
        except Exception:  # noqa: BLE001 - an exception that does not pickle
            message = ("error", ScaraPinError("".join(traceback.format_exception(exc))))
    send.send(message)
    send.close()


class ForkedCall:
    """``fn(*args)`` in a forked child process that dies with this one, beside this
    process's own work; :meth:`result` waits for its value, or raises its exception.
    ``fn`` and ``args`` are inherited (not pickled); the value must pickle."""

    def __init__(self, fn: Callable, *args) -> None:
        mp = multiprocessing.get_context("fork")
        self._recv, send = mp.Pipe(duplex=False)
        self._proc = mp.Process(target=_forked_main, args=(send, fn, args))
        self._proc.start()
        send.close()

    def result(self):
        """The value of ``fn(*args)`` (or its exception, raised here)."""
        try:
            status, value = self._recv.recv()
        except EOFError:
            self._proc.join(5)
            raise ScaraPinError(f"a child process of scara-pin died (exit status "
                                f"{self._proc.exitcode}) before it finished") from None
        finally:
            self._recv.close()
        self._proc.join()
        if status == "error":
            raise value
        return value

    def cancel(self) -> None:
        """Stop the child now (no-op once it has finished)."""
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join(5)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()


def can_fork() -> bool:
    """Whether :class:`ForkedCall` works here (the fork start method exists)."""
    return "fork" in multiprocessing.get_all_start_methods()
