"""Worlds from the campus map, and the automatic elevators."""

import math

import numpy as np
import pytest

from sim.geometry import footprint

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


def test_a_map_session_starts_at_a_pose_where_given(campus):
    """A world restarted where its robot was: `pose` wins over the node (and its heading); the odometry
    starts there too."""
    from sim.mapworld import map_session

    node = campus.places[0].node
    x, y, _, level = campus.node_pose(node)
    s = map_session(campus, node, heading=0.0, pose=(x + 0.5, y - 0.25, 1.25, level), render=False, seed=0)
    assert s.pose() == pytest.approx((x + 0.5, y - 0.25, 1.25, level))
    assert s.odometry() == pytest.approx((x + 0.5, y - 0.25, 1.25))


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


def _cabin_session(campus):
    from sim.mapworld import map_session

    e = campus.elevators[0]
    lv = e.levels[0]
    s = map_session(campus, e.nodes[lv], render=False, seed=0)
    car = next(iter(s.cars.values()))
    return s, car, car.desc, lv


def _stand(s, steps):
    for _ in range(steps):
        s.apply_command(0.0, 0.0)
        s.advance()
        s.auto_elevators.update()


def test_a_robot_just_inside_the_cabin_does_not_hold_the_doors_open(campus):
    """Wholly on the cabin floor, facing the door 10 cm behind the doorway: the light curtain is clear,
    so the doors close (hold_s after opening, clear_s after the robot cleared it) and the car rides."""
    from sim.config import SpotBodyConfig

    s, car, d, lv = _cabin_session(campus)
    half = SpotBodyConfig().length_m / 2
    u = d.inner_m / 2 - half - 0.1  # the robot's nose 10 cm inside the cabin's front edge
    x, y = d.to_world(u, 0.0)
    s.teleport(x, y, d.yaw, lv)
    assert s.inside_cabin(d.name)
    _stand(s, 20)
    assert car.door > 0.0, "the car opens for a robot inside"
    _stand(s, int(15 * (s.auto_elevators.hold_s + 2)))
    assert car.door < 1.0 or car.moving or car.level != lv, "the doors stayed open for a robot wholly inside"
    for _ in range(15 * 20):
        _stand(s, 1)
        if s.pose()[3] != lv:
            break
    assert s.pose()[3] == d.levels[1], "the car did not ride with the robot inside"


def test_a_robot_wholly_inside_within_the_curtain_margin_does_not_hold_the_doors(campus):
    """Nose 1 cm behind the cabin's front edge (inside `curtain_m` of the doorway, as the shipped
    controller stops in the demo): wholly on the floor, so out of the panels' path; the car rides."""
    from sim.config import SpotBodyConfig

    s, _car, d, lv = _cabin_session(campus)
    u = d.inner_m / 2 - SpotBodyConfig().length_m / 2 - 0.01
    x, y = d.to_world(u, 0.0)
    s.teleport(x, y, d.yaw, lv)
    assert s.inside_cabin(d.name)
    assert s.auto_elevators._curtains[d.name].intersects(
        footprint(x, y, d.yaw, SpotBodyConfig().length_m, SpotBodyConfig().width_m)
    ), "the pose must lie within the curtain's margin, or this test shows nothing"
    for _ in range(15 * 40):
        _stand(s, 1)
        if s.pose()[3] != lv:
            break
    assert s.pose()[3] == d.levels[1], "the doors stayed open for a robot wholly inside"


def test_a_robot_in_the_doorway_holds_the_doors_open(campus):
    """A footprint across the door line breaks the light curtain: the doors never close on it."""
    s, car, d, lv = _cabin_session(campus)
    x, y = d.to_world(d.inner_m / 2, 0.0)  # centred on the cabin's front edge, half in, half out
    s.teleport(x, y, d.yaw, lv)
    _stand(s, 15 * 30)
    assert car.door == 1.0 and car.level == lv
