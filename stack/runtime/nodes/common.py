"""What the node adapters share: clocks, the periodic loop, the adapter base class."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from stack.runtime.bus import Bus, DropCounter

log = logging.getLogger(__name__)


def wall_to_monotonic(stamp: float, now_mono: float, now_wall: float) -> float:
    """A wall-clock message stamp expressed on this process's monotonic clock (age preserved)."""
    return now_mono - (now_wall - stamp)


class Ticker:
    """Calls `fn(now_monotonic)` every `period_s` on a daemon thread until `stop()`.

    Deadlines are kept on the monotonic clock (no drift); a tick that overruns is
    counted in `missed` and the next deadline is re-based, never queued up.
    An exception in `fn` is logged and counted in `errors`; the loop goes on.
    """

    def __init__(self, name: str, period_s: float, fn: Callable[[float], None]) -> None:
        if not period_s > 0:
            raise ValueError(f"Ticker period_s must be > 0, got {period_s!r}")
        self.name, self.period_s, self.fn = name, float(period_s), fn
        self.ticks = self.missed = self.errors = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"tick-{name}", daemon=True)

    def start(self) -> Ticker:
        self._thread.start()
        return self

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                self.fn(now)
            except Exception:  # a periodic job must survive a bad input or a failing backend call
                self.errors += 1
                log.warning("%s: tick failed", self.name, exc_info=True)
            self.ticks += 1
            next_t += self.period_s
            now = time.monotonic()
            if now > next_t:
                self.missed += 1
                next_t = now
            self._stop.wait(max(0.0, next_t - now))

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)


class NodeAdapter:
    """Base of the zenoh adapters: a bus, a lock around the core, drop counters, tickers.

    Subclasses declare their subscriptions in `start()`; `close()` stops the
    tickers (the bus undeclares the rest when it closes) and logs the drops not
    summarized yet. Usable as a context manager.
    """

    name = "node"

    def __init__(self, bus: Bus) -> None:
        self.bus = bus.child(self.name)
        self.keys = bus.keys
        self.lock = threading.RLock()
        self.drops = DropCounter(self.name)
        self._tickers: list[Ticker] = []
        self.closed = False

    def every(self, period_s: float, fn: Callable[[float], None]) -> Ticker:
        t = Ticker(self.name, period_s, fn).start()
        self._tickers.append(t)
        return t

    def start(self) -> NodeAdapter:
        raise NotImplementedError

    def close(self) -> None:
        self.closed = True
        for t in self._tickers:
            t.stop()
        self.bus.close()
        self.drops.flush()  # the drops not summarized yet

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
