"""Fixtures of the planner tests: a planner on the campus map and noisy pose traces along routes
(`campus` and `real_map` come from tests/conftest.py)."""

from __future__ import annotations

import pytest

_CACHE: dict = {}


@pytest.fixture(scope="session")
def planner(campus):
    from planner import Planner

    if "planner" not in _CACHE:
        _CACHE["planner"] = Planner(campus)
    return _CACHE["planner"]


def walk_trace(route, *, step=0.2, noise=0.3, yaw_noise=0.05, seed=0, dwell=12, upto=None):
    """Noisy poses along a route: [(true_s, PoseInput)], dwelling `dwell` poses per level in elevators.

    Positions get Gaussian noise (noise m), yaw the route heading plus noise, level the true level;
    sigma_m is the noise. `upto` stops the walk at that distance.
    """
    import bisect
    import random

    from planner import PoseInput

    rng = random.Random(seed)
    rides = {round(m.at_m, 6): m for m in route.maneuvers if m.mode.label == "take-elevator"}
    end = route.length_m if upto is None else min(upto, route.length_m)
    out, s, t = [], 0.0, 0.0
    ridden = set()

    def pose(s, level, x=None, y=None, yaw=None):
        nonlocal t
        if x is None:
            x, y = route.point_at(s)
        if yaw is None:
            yaw = route.heading_between(max(s - 0.6, 0.0), min(s + 0.6, route.length_m)) or 0.0
        t += 0.2
        return (s, PoseInput(x + rng.gauss(0, noise), y + rng.gauss(0, noise), yaw + rng.gauss(0, yaw_noise),
                             level, noise, t))  # fmt: skip

    while s <= end + 1e-9:
        i = max(0, min(bisect.bisect_right(route.cum_m, s) - 1, len(route.polyline) - 2))
        level = route.polyline[i][2]
        for at, m in rides.items():
            if at not in ridden and s >= at:
                ridden.add(at)
                x, y = route.point_at(at)
                out += [pose(at, m.level, x, y) for _ in range(dwell)]
                out += [pose(at, m.to_level, x, y) for _ in range(dwell)]
        if any(s >= at for at in rides):
            past = [m for at, m in rides.items() if s >= at]
            level = past[-1].to_level if s > past[-1].end_m else level
        out.append(pose(s, level))
        s += step
    return out


@pytest.fixture(scope="session")
def trace():
    """`walk_trace` as a fixture (test modules cannot import conftest under importlib mode)."""
    return walk_trace
