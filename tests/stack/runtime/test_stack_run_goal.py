"""`decision-nav run --goal` for a goal the planner refuses: one line and exit 2, not a silent exit 0 with
the goal re-sent every 0.2 s (issue 29); while the planner has not answered yet the goal is sent again."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import pytest

from stack.runtime.bus import BusError
from stack.runtime.launch import LaunchError, RunConfig, _wait


class FakeBus:
    """Answers the goal query with `replies` in turn (an exception instance is raised: no answer yet)."""

    def __init__(self, replies) -> None:
        self.keys = SimpleNamespace(goal="spot/goal", status="spot/status")
        self.replies, self.asked = list(replies), []

    def query(self, key, request=None, timeout_s=2.0):
        self.asked.append((key, request))
        reply = self.replies.pop(0) if self.replies else {"ok": True}
        if isinstance(reply, Exception):
            raise reply
        return reply


def _no_wait(monkeypatch):
    """`stop.wait(0.2)` returns at once (the loop runs at full speed)."""
    monkeypatch.setattr(threading.Event, "wait", lambda self, timeout=None: self.is_set())


def test_a_refused_goal_stops_the_run_with_the_planners_reason(monkeypatch):
    _no_wait(monkeypatch)
    bus = FakeBus([BusError("no answer"), BusError("no answer"),
                   {"ok": False, "error": "unknown place 'Atlantis' on campus; did you mean ..."}])
    with pytest.raises(LaunchError, match=r"goal 'Atlantis' refused: unknown place 'Atlantis'.*did you mean"):
        _wait(RunConfig(goal="Atlantis", duration_s=30.0), threading.Event(), bus)
    assert len(bus.asked) == 3  # asked again while there was no answer, not after the refusal


def test_an_accepted_goal_is_sent_once_after_the_planner_answers():
    bus = FakeBus([BusError("no answer"), {"ok": True, "destination": "AdaComp Lab", "planned": False}])
    _wait(RunConfig(goal="AdaComp Lab", duration_s=0.7), threading.Event(), bus)  # about 3 loops of 0.2 s
    assert [r for _, r in bus.asked] == [{"place": "AdaComp Lab"}] * 2


@pytest.mark.parametrize("split", [False, True], ids=["one-process", "split"])
def test_run_refuses_an_unknown_goal_before_starting_anything(tmp_path, capsys, split):
    """In-process `decision-nav run` (and `--split`): the map's places are checked before the robot, the
    bus, the group processes and the bag start."""
    from stack.cli import main

    bag = tmp_path / "bag"
    code = main(["run", "--robot", "sim", "--goal", "Atlantis", "--duration", "30", "--record", str(bag),
                 *(["--split"] if split else [])])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(err) == 1 and "Atlantis" in err[0] and "Traceback" not in err[0], err
    assert not bag.exists()
