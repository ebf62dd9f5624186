"""Progress display on stderr for long runs.

On a terminal it redraws one line (``label [#####.....] 42% 1.3 s``); in a log (stderr
not a terminal) it writes a few plain lines instead, at 25 %, 50 %, 75 % and the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Callable progress line: ``p(fraction)`` redraws ``label [#####.....] 42% 1.3 s``.

    Draws at most every ``interval`` seconds; ``done()`` ends the line. Quiet
    when ``enabled`` is False.
    """

    def __init__(self, label: str, *, stream: TextIO | None = None, enabled: bool = True,
                 interval: float = 0.2, width: int = 24) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.interval = interval
        self.width = width
        self.t0 = time.perf_counter()
        self._last = -1.0
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self._next_quarter = 0.25

    def __call__(self, fraction: float) -> None:
        now = time.perf_counter()
        if not self.enabled:
            return
        if not self.tty:  # a log: a plain line at every quarter
            if fraction >= self._next_quarter and fraction < 1.0:
                self.stream.write(f"{self.label}: {100 * fraction:.0f}% "
                                  f"({now - self.t0:.1f} s)\n")
                self.stream.flush()
                while self._next_quarter <= fraction:
                    self._next_quarter += 0.25
            return
        if now - self._last < self.interval and fraction < 1.0:
            return
        self._last = now
        n = int(round(self.width * min(max(fraction, 0.0), 1.0)))
        bar = "#" * n + "." * (self.width - n)
        self.stream.write(f"\r{self.label} [{bar}] {100 * fraction:3.0f}% "
                          f"{now - self.t0:6.1f} s")
        self.stream.flush()

    def done(self, message: str = "") -> None:
        if not self.enabled:
            return
        if not self.tty:
            self.stream.write(f"{self.label}: done in {time.perf_counter() - self.t0:.1f} s"
                              + (f", {message}" if message else "") + "\n")
        else:
            self(1.0)
            self.stream.write(f" {message}\n" if message else "\n")
        self.stream.flush()
