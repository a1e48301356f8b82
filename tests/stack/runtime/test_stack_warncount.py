"""Repeated warnings: the first of each kind at once, then one summary per period and at shutdown."""

from __future__ import annotations

import logging

from stack.runtime.bus import DropCounter
from stack.runtime.warncount import WarningCounter


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _lines(caplog) -> list[str]:
    lines = [r.getMessage() for r in caplog.records]
    caplog.clear()
    return lines


def test_first_at_once_then_one_summary_per_period(caplog):
    clock = FakeClock()
    w = WarningCounter(logging.getLogger("test.warncount"), "loc: dropped", "input", every_s=10.0, clock=clock)
    caplog.set_level(logging.WARNING, logger="test.warncount")
    w.count("fix", "rejected fix 0")
    assert _lines(caplog) == ["loc: dropped input (fix: rejected fix 0); repeats summarized every 10 s"]
    for i in range(1, 37):  # 36 repeats over 9 s: nothing logged yet
        clock.t = i * 0.25
        w.count("fix", f"rejected fix {i}")
    assert _lines(caplog) == []
    w.count("stale", "age 1.3 s")  # a new kind is reported at once
    assert _lines(caplog) == ["loc: dropped input (stale: age 1.3 s); repeats summarized every 10 s"]
    w.count("stale", "age 1.5 s")
    clock.t = 10.0
    w.count("fix", "rejected fix 37")
    assert _lines(caplog) == ["loc: dropped 38 inputs in the last 10 s (fix 37: rejected fix 37; stale 1: age 1.5 s)"]
    clock.t = 12.0
    w.count("fix", "rejected fix 38")
    assert _lines(caplog) == []  # the next summary waits for the period
    clock.t = 14.5
    w.flush()  # shutdown: what is left
    assert _lines(caplog) == ["loc: dropped 1 input in the last 4.5 s (fix 1: rejected fix 38)"]
    w.flush()
    assert _lines(caplog) == []  # nothing left
    assert w.snapshot() == {"fix": 39, "stale": 2} and w.total() == 41


def test_drop_counter_summarizes_instead_of_logging_every_drop(caplog):
    clock = FakeClock()
    drops = DropCounter("localization", clock=clock)
    caplog.set_level(logging.WARNING, logger="stack.runtime.bus")
    for i in range(100):
        clock.t = i * 0.5  # 50 s of drops, two a second
        drops.drop("fix", "localizer rejected fix seq 0")
    drops.flush()
    lines = _lines(caplog)
    assert lines[0] == "localization: dropped input (fix: localizer rejected fix seq 0); repeats summarized every 10 s"
    assert len(lines) == 1 + 5 and all("inputs in the last" in line for line in lines[1:])
    assert sum(int(line.split("dropped ")[1].split()[0]) for line in lines[1:]) == 99
    assert drops.snapshot() == {"fix": 100}


class FakeSession:
    """Just enough of a zenoh session for `Bus.subscribe` and `Bus.close`."""

    def declare_subscriber(self, key, callback):
        return self

    def undeclare(self) -> None:
        pass


def test_bus_close_flushes_the_drops_of_its_subscriptions(caplog):
    from stack.runtime import messages as m
    from stack.runtime.bus import Bus
    from stack.runtime.keys import Keys

    clock = FakeClock()
    drops = DropCounter("planner", clock=clock)
    bus = Bus(FakeSession(), Keys("testbot"), "planner")
    bus.subscribe(bus.keys.pose, m.PoseEstimate, lambda msg: None, drops=drops)
    bus.subscribe(bus.keys.supervisor_state, m.SupervisorState, lambda msg: None, drops=drops)
    caplog.set_level(logging.WARNING, logger="stack.runtime.bus")
    for _ in range(3):
        drops.drop("stale", "age 2.0 s")
    clock.t = 1.0
    bus.close()
    assert _lines(caplog) == ["planner: dropped input (stale: age 2.0 s); repeats summarized every 10 s",
                              "planner: dropped 2 inputs in the last 1.0 s (stale 2: age 2.0 s)"]
