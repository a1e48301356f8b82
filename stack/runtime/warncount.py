"""Repeated warnings counted and summarized instead of logged one by one (`WarningCounter`)."""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable


class WarningCounter:
    """Counts warnings by kind: the first of each kind is logged at once, the repeats in one summary line
    at most every `every_s` seconds of `clock` (monotonic), and what is left by `flush()` (at shutdown).

    With `what="localization: dropped"` and `noun="input"` the lines read:

        localization: dropped input (fix: localizer rejected the fix); repeats summarized every 10 s
        localization: dropped 37 inputs in the last 10 s (fix 35: localizer rejected the fix; stale 2: ...)

    A summary is written by the first `count()` after the period (no timer thread); each kind shows its
    count and its latest detail. Thread-safe.
    """

    def __init__(self, logger: logging.Logger, what: str, noun: str, *, every_s: float = 10.0,
                 clock: Callable[[], float] = time.monotonic, level: int = logging.WARNING) -> None:
        self.logger, self.what, self.noun, self.every_s, self.level, self.clock = (
            logger, what, noun, float(every_s), level, clock)
        self.counts: Counter[str] = Counter()  # every event since the start, by kind
        self._pending: Counter[str] = Counter()  # repeats not logged yet, by kind
        self._detail: dict[str, str] = {}  # the latest detail of each pending kind
        self._since: float | None = None  # when the pending window began
        self._lock = threading.Lock()

    def count(self, kind: str, detail: str = "") -> None:
        """Count one event of `kind` (a short slug) with a one-line `detail` (cut to 200 characters)."""
        now, detail = self.clock(), detail[:200]
        with self._lock:
            self.counts[kind] += 1
            if self._since is None:
                self._since = now
            if self.counts[kind] == 1:
                first = f"{kind}: {detail}" if detail else kind
                line = f"{self.what} {self.noun} ({first}); repeats summarized every {self.every_s:g} s"
            else:
                self._pending[kind] += 1
                self._detail[kind] = detail
                line = self._summary(now) if now - self._since >= self.every_s else None
        if line is not None:
            self.logger.log(self.level, "%s", line)

    def flush(self) -> None:
        """Log the summary of the repeats not logged yet, if any (call at shutdown)."""
        with self._lock:
            line = self._summary(self.clock()) if self._pending else None
        if line is not None:
            self.logger.log(self.level, "%s", line)

    def _summary(self, now: float) -> str:
        n, dt = sum(self._pending.values()), now - (self._since if self._since is not None else now)
        kinds = "; ".join(f"{k} {c}: {self._detail[k]}" if self._detail[k] else f"{k} {c}"
                          for k, c in self._pending.most_common())
        self._pending.clear()
        self._detail.clear()
        self._since = now
        secs = f"{dt:.0f}" if dt >= 10 else f"{dt:.1f}"
        return f"{self.what} {n} {self.noun}{'' if n == 1 else 's'} in the last {secs} s ({kinds})"

    def total(self) -> int:
        """Events counted since the start."""
        with self._lock:
            return sum(self.counts.values())

    def snapshot(self) -> dict[str, int]:
        """Events counted since the start, by kind."""
        with self._lock:
            return dict(self.counts)


__all__ = ["WarningCounter"]
