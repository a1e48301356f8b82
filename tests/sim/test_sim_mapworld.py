"""Worlds from the campus map, and the automatic elevators."""

import math

import numpy as np
import pytest

maps = pytest.importorskip("maps")


@pytest.fixture(scope="module")
def campus():
    return maps.load_map()


def test_world_from_map_has_levels_corridors_and_elevators(campus):
    from sim.mapworld import world_from_map

    w = world_from_map(campus)
    assert w.levels == campus.levels
    assert len(w.elevators) == len([e for e in campus.elevators if len(e.levels) >= 2])
    for lv in w.levels:
        assert w.walkable[lv].area == pytest.approx(campus.corridors(lv).area, rel=0.05)
    for e in w.elevators:
        for lv in e.levels:
            assert w.full_walkable(lv).contains(e.interior().buffer(-0.01))


def test_every_elevator_door_approach_is_walkable(campus):
    """The floor from each cabin's doorway to its hall node is walkable on every level served (a simplified
    corridor end left a notch in front of the COM2 lift way/26 on level 1 that blocked the door)."""
    from shapely.geometry import Point, Polygon

    from sim.mapworld import world_from_map

    w = world_from_map(campus)
    assert len(w.elevators) >= 2
    for e in w.elevators:
        h, half = e.inner_m / 2 + e.wall_m, e.door_width_m / 2
        front = Polygon([e.to_world(u, v) for u, v in ((h, -half), (h + 0.6, -half), (h + 0.6, half), (h, half))])
        for lv in e.levels:
            missing = front.difference(w.walkable[lv])
            assert missing.area < 1e-6, (e.name, lv, missing.bounds)
            assert w.full_walkable(lv).contains(Point(e.to_world(h - 0.5 * e.wall_m, 0.0)))  # door joins hall


def test_map_world_renders(campus):
    from sim.mapworld import map_session

    e = campus.elevators[0]
    s = map_session(campus, e.nodes[e.levels[0]], render=True, seed=0)
    try:
        f = s.render()
        assert f.shape == (112, 112, 3) and f.std() > 5  # walls, floor, not a blank frame
        assert f[-12:].min() > 10  # the floor right in front of the robot is drawn (clip planes in metres)
    finally:
        s.close()


def test_map_session_drives_and_elevator_comes(campus):
    from sim.mapworld import map_session

    e = campus.elevators[0]
    lv = e.levels[0]
    s = map_session(campus, e.nodes[lv], render=False, seed=0)
    car = next(iter(s.cars.values()))
    d = car.desc
    # wait at the hall point in front of the door, facing it: the car opens
    hx, hy = d.to_world(d.inner_m / 2 + d.wall_m + 1.2, 0.0)
    s.teleport(hx, hy, d.yaw + math.pi, lv)
    for _ in range(40):
        s.apply_command(0.0, 0.0)
        s.advance()
        s.auto_elevators.update()
    assert car.door == 1.0
    # drive in: the robot ends up inside the cabin
    for _ in range(150):
        x, y, _, _ = s.pose()
        dist = math.hypot(x - d.x, y - d.y)
        s.apply_command(min(0.4, dist), 0.0)
        s.advance()
        s.auto_elevators.update()
        if dist < 0.05:
            break
    assert s.inside_cabin(d.name)
    # wait: doors close, the car rides to the other level, the robot with it
    for _ in range(15 * 30):
        s.apply_command(0.0, 0.0)
        s.advance()
        s.auto_elevators.update()
        if s.pose()[3] != lv:
            break
    assert s.pose()[3] == e.levels[1]
    _ = np
