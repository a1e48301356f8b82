"""LevelTracker: elevator rides (with and without an altimeter), stairs, and rides nobody began."""

from __future__ import annotations

import math
from collections import namedtuple
from types import SimpleNamespace

import networkx as nx
import numpy as np

from localization.levels import LevelTracker

Elevator = namedtuple("Elevator", "nodes levels")


def _small_map():
    """Level 1: nodes 1 (0, 0), 2 (10, 0), 3 (20, 0); level 2: nodes 11 (0, 0), 12 (10, 0), 13 (30, 0).
    An elevator 1 <-> 11 and stairs 3 <-> 13; walkways along each level."""
    g = nx.MultiDiGraph()
    for n, x, level in ((1, 0, 1), (2, 10, 1), (3, 20, 1), (11, 0, 2), (12, 10, 2), (13, 30, 2)):
        g.add_node(n, x=float(x), y=0.0, level=float(level))
    for u, v, kind in ((1, 2, "walk"), (2, 3, "walk"), (11, 12, "walk"), (12, 13, "walk"),
                       (1, 11, "elevator"), (3, 13, "stairs")):
        g.add_edge(u, v, kind=kind)
        g.add_edge(v, u, kind=kind)
    return SimpleNamespace(graph=g, elevators=(Elevator({1.0: 1, 2.0: 11}, (1.0, 2.0)),))


class FakeLocalizer:
    """A pose set by the test and the level-change calls, like the Localizer's."""

    def __init__(self, x: float, level: float) -> None:
        self.x, self.y, self.level, self.target = x, 0.0, level, None

    def begin_level_change(self, level):
        self.target = level

    def end_level_change(self, level=None):
        self.level, self.target = (level if level is not None else self.target), None

    def estimate(self):
        return SimpleNamespace(x=self.x, y=self.y, level=self.level)


def _stand(tracker, t0, heights, dt=0.1):
    """Odometry standing still with the altimeter reading `heights` in turn; the stamp after the last."""
    for k, z in enumerate(heights):
        tracker.record_height(float(z))
        tracker.on_step(0.0, dt, t0 + dt * k)
    return t0 + dt * len(heights)


def test_an_elevator_ride_with_an_altimeter_ends_on_the_target_level_once_the_cabin_arrived():
    loc = FakeLocalizer(0.0, 1.0)
    tracker = LevelTracker(loc, _small_map())
    tracker.record_height(0.0)
    tracker.on_intention(True, 2, 1, (2, 1))  # next node: the cabin's level-1 node; its elevator edge reaches 2
    assert loc.target == 2.0
    t = _stand(tracker, 0.0, np.linspace(0.0, 3.5, 30))
    assert loc.level == 1.0, "the ride ended while the cabin was still moving"
    _stand(tracker, t, np.full(15, 3.5))
    assert loc.level == 2.0 and loc.target is None


def test_with_an_altimeter_leaving_take_elevator_without_a_height_change_keeps_the_level():
    loc = FakeLocalizer(0.0, 1.0)
    tracker = LevelTracker(loc, _small_map())
    tracker.record_height(0.0)
    tracker.on_intention(True, 2, 11, (2, 1))
    _stand(tracker, 0.0, np.zeros(60))  # 6 s in the cabin, the height never changes
    loc.x = 3.0
    tracker.on_step(3.0, 0.1, 6.1)
    tracker.on_intention(False, 11, 12, (11, 12))
    assert loc.level == 1.0


def test_without_an_altimeter_walking_out_after_the_dwell_ends_the_ride():
    loc = FakeLocalizer(0.0, 1.0)
    tracker = LevelTracker(loc, _small_map())
    tracker.record_height(math.nan)
    tracker.on_intention(True, 2, 11, (2, 1))
    _stand(tracker, 0.0, np.full(20, math.nan))  # 2 s: shorter than the dwell
    loc.x = 3.0
    tracker.on_step(3.0, 0.1, 2.1)
    assert loc.level == 1.0, "walking out before the dwell ended the ride"
    loc.x = 0.0
    _stand(tracker, 3.0, np.full(45, math.nan))
    loc.x = 3.0
    tracker.on_step(3.0, 0.1, 8.0)
    assert loc.level == 2.0


def test_a_stairs_climb_ends_on_the_far_level_near_the_flights_end():
    loc = FakeLocalizer(20.0, 1.0)
    tracker = LevelTracker(loc, _small_map())
    tracker.on_intention(False, 3, 13, (3, 13))
    assert loc.target == 2.0 and loc.level == 1.0
    loc.x = 25.0
    tracker.on_intention(False, 3, 13, (3, 13))
    assert loc.level == 1.0, "the climb ended half way up the flight"
    loc.x = 29.5
    tracker.on_intention(False, 3, 13, (3, 13))
    assert loc.level == 2.0
    tracker.on_intention(False, 13, 3, (13, 3))  # heading back down: a climb to level 1 begins
    assert loc.target == 1.0
    tracker.on_intention(False, 13, 12, (13, 12), replanned=True)  # replanned off the flight at its top
    assert loc.level == 2.0 and loc.target is None


def test_a_height_change_near_an_elevator_outside_a_ride_moves_the_level_and_far_from_one_does_not():
    ramp = np.concatenate([np.full(10, 3.5), np.linspace(3.5, 0.0, 40), np.full(20, 0.0)])
    loc = FakeLocalizer(0.5, 2.0)
    _stand(LevelTracker(loc, _small_map()), 0.0, ramp)
    assert loc.level == 1.0
    far = FakeLocalizer(30.0, 2.0)
    _stand(LevelTracker(far, _small_map()), 0.0, ramp)
    assert far.level == 2.0


def _stand_filter(loc, tracker, t0, heights):
    """As the localization node does, standing still with the altimeter reading `heights` in turn
    at 10 Hz: the first message only gives the height (no odometry step), the others step the filter."""
    for k, z in enumerate(heights):
        tracker.record_height(float(z))
        if k and loc.predict(0.0, 0.0, 0.0, t0 + 0.1 * k):
            tracker.on_step(0.0, 0.1, t0 + 0.1 * k)
    return t0 + 0.1 * len(heights)


def test_with_an_altimeter_a_ride_nobody_began_moves_the_level(campus_map):
    """The robot stays in the cabin after its ride and the car takes it back down: the height settling
    3.5 m lower next to the elevator is a ride too (level 2 -> 1); far from any elevator a height
    change moves nothing."""
    from localization import Localizer, LocalizerConfig

    campus = campus_map
    e = campus.elevators[0]
    lo, hi = e.levels[0], e.levels[1]
    node = campus.graph.nodes[e.nodes[hi]]
    loc = Localizer(campus, LocalizerConfig(), seed=0)
    loc.reset(node["x"], node["y"], 0.0, hi, 0.3, 0.05, 0.0)
    tracker = LevelTracker(loc, campus)
    ramp = np.concatenate([np.full(10, 3.5), np.linspace(3.5, 0.0, 40), np.full(20, 0.0)])
    t = _stand_filter(loc, tracker, 0.0, ramp)
    assert loc.estimate().level == lo
    t = _stand_filter(loc, tracker, t, ramp[::-1])
    assert loc.estimate().level == hi
    far = max(campus.graph.nodes(data=True), key=lambda nd: math.hypot(nd[1]["x"] - e.x, nd[1]["y"] - e.y)
              if nd[1].get("level") == hi else -1.0)[1]
    loc.reset(far["x"], far["y"], 0.0, hi, 0.3, 0.05, t)
    tracker = LevelTracker(loc, campus)
    _stand_filter(loc, tracker, t + 1.0, ramp)
    assert loc.estimate().level == hi
