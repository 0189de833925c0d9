"""A small progress report on stderr for long loops (no dependency)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """``label: done/total (pct) rate ETA``, redrawn in place on a terminal.

    On a non-terminal stream (logs, CI) a line is written at most every ``every`` seconds.
    """

    def __init__(self, total, label, *, stream=None, every=10.0, enabled=True, unit="objects"):
        self.total, self.label, self.unit = total, label, unit
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = 0.2 if self.tty else every
        self.enabled = enabled
        self.start = self.last = time.perf_counter()
        self.done = 0

    def _line(self):
        el = time.perf_counter() - self.start
        rate = self.done / el if el > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta_s = f"{int(eta // 60)}m{int(eta % 60):02d}s" if eta == eta else "?"
        return (f"{self.label}: {self.done}/{self.total} {self.unit} ({pct:.0f}%) "
                f"{rate:.1f}/s, ETA {eta_s}")

    def update(self, n=1):
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self.last >= self.every or self.done >= self.total):
            self.last = now
            end = "\r" if self.tty and self.done < self.total else "\n"
            self.stream.write(self._line() + end)
            self.stream.flush()

    def close(self):
        if self.enabled and self.tty and self.done < self.total:
            self.stream.write("\n")
