"""A small progress report on stderr for long loops (no dependency)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "Tee"]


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


class Tee:
    """A stream that writes to several (a workflow job's log and the console).

    Never a terminal, so a :class:`Progress` on it writes whole lines, not a line redrawn
    in place (the console is shared with Snakemake's own messages and the other jobs).

    >>> import io
    >>> log, console = io.StringIO(), io.StringIO()
    >>> p = Progress(2, "classify demo/t0", stream=Tee(log, console), every=0.0)
    >>> p.update(2)
    >>> print(console.getvalue().split(" (")[0], log.getvalue() == console.getvalue())
    classify demo/t0: 2/2 objects True
    """

    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for s in self.streams:
            s.write(text)
        return len(text)

    def flush(self):
        for s in self.streams:
            s.flush()

    def isatty(self):
        return False
