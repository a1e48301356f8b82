"""Map worlds built around the robot (`sim.mapwindow`): whole when the map fits, else a crop that follows."""

import math
import re

import networkx as nx
import pytest
from shapely.geometry import box

from sim.errors import SimError
from sim.geometry import footprint

maps = pytest.importorskip("maps")


@pytest.fixture(scope="module")
def town():
    """A 2 km x 2 km street grid (51 x 51 junctions 40 m apart, straight 6 m streets): a campus of the size
    the simulator must start on, with no file involved."""
    from maps.synthetic import street_grid

    return street_grid(51 * 51, spacing_m=40.0, jitter=0.0, drop=0.0)


def _centre_node(m):
    xy = m.node_xy
    i = int(((xy - xy.mean(axis=0)) ** 2).sum(axis=1).argmin())
    return int(m.node_ids[i])


@pytest.mark.parametrize(("field", "value", "words"), [
    ("mode", "tiles", "mode must be one of auto, whole, window"),
    ("size_m", 0.0, "size_m must be a positive number"),
    ("size_m", math.nan, "size_m must be a positive number"),
    ("min_size_m", 10.0, "min_size_m must be >= 20"),
    ("min_size_m", 400.0, "min_size_m (400.0) must be <= size_m"),
    ("max_geoms", 12, "max_geoms must be an integer >= 50"),
    ("limit_geoms", 100, "limit_geoms (100) must be >= max_geoms"),
    ("shrink", 1.0, "shrink must be in [0.3, 0.9]"),
])
def test_window_config_names_the_bad_field(field, value, words):
    from sim.mapwindow import WindowConfig

    with pytest.raises(SimError, match=re.escape(words)) as err:
        WindowConfig(**{field: value})
    assert "\n" not in str(err.value)


def test_the_bundled_campus_is_built_whole_as_before(campus):
    """It fits one window: the session's world is `world_from_map(campus)` itself and is never re-cropped."""
    from sim.builder import build_world
    from sim.mapworld import map_session, world_from_map

    s = map_session(campus, campus.places[0].node, render=False, seed=0)
    whole = world_from_map(campus)
    assert s.bounds is None
    assert s.world.levels == whole.levels
    for lv in whole.levels:
        assert s.world.walkable[lv].equals_exact(whole.walkable[lv], 0.0)
    assert s.built.n_geoms == build_world(whole).n_geoms
    x, y, _, lv = s.pose()
    far = max((p for p in campus.places if p.level == lv), key=lambda p: math.hypot(p.x - x, p.y - y))
    s.teleport(far.x, far.y, 0.0, lv)
    assert s.recrops == 0 and s.bounds is None


def test_a_2km_town_is_a_window_around_the_robot(town):
    from sim.mapwindow import WindowConfig, busiest_level_geoms
    from sim.mapworld import map_session

    cfg = WindowConfig()
    s = map_session(town, _centre_node(town), render=False, seed=0)
    x, y, _, lv = s.pose()
    minx, miny, maxx, maxy = s.bounds
    assert maxx - minx <= cfg.size_m + 1e-9 and minx < x < maxx and miny < y < maxy
    assert busiest_level_geoms(s.world) <= cfg.max_geoms
    assert s.built.drawn_geoms(lv) <= 400  # the renderer's default scene holds it
    assert box(*s.bounds).buffer(1e-6).contains(s.world.walkable[lv])  # only the window is built


def test_driving_out_of_the_window_recrops_and_keeps_the_motion(town):
    """Driving straight along a street: the world is rebuilt around the robot once it is `recrop_m` from the
    window's centre; time, odometry, speed and the robot's place carry over, and the robot keeps driving on
    the street (never blocked, the footprint inside the new walkable area)."""
    from sim.mapworld import map_session
    from sim.world import Obstacle

    walker = Obstacle("walker", "pedestrian", 0.0, 0.0, level=0.0, dynamic=True, height_m=1.7)
    s = map_session(town, _centre_node(town), render=False, seed=0, obstacles=[walker])
    x0, y0, _, lv = s.pose()
    s.teleport(x0, y0, 0.0, lv)  # east, along the street
    s.move_object("walker", x0 + 300.0, y0, math.pi)  # far ahead, on the street
    first = s.bounds
    before = None
    for _ in range(15 * 120):
        s.apply_command(1.2, 0.0)
        before = (s.time_s, s.odometry(), s.velocity(), s.pose())
        s.advance()
        assert not s.blocked
        if s.recrops:
            break
    assert s.recrops == 1, "the robot drove 120 s without a re-crop"
    x, y, yaw, level = s.pose()
    assert x - x0 > s.window_config.recrop_m and abs(y - y0) < 1e-6 and level == lv
    assert s.bounds != first and abs((s.bounds[0] + s.bounds[2]) / 2 - x) < 1e-6
    t, odom, vel, pose = before
    assert s.time_s == pytest.approx(t + s.config.dt_s)
    assert math.hypot(s.odometry()[0] - odom[0], s.odometry()[1] - odom[1]) < 0.2
    assert s.velocity()[0] == pytest.approx(vel[0], abs=0.05)
    assert 0.0 < x - pose[0] < 0.2  # one control period of driving, no jump
    c = s.config.spot
    assert s.world.full_walkable(lv).contains(footprint(x, y, yaw, c.length_m, c.width_m))
    assert s.objects["walker"][:2] == [x0 + 300.0, y0]  # the pedestrian stayed where it was put
    for _ in range(30):
        s.apply_command(1.2, 0.0)
        s.advance()
    assert s.pose()[0] > x + 2.0 and not s.blocked


def test_a_window_beyond_the_renderer_is_one_clear_error():
    """Streets 10 m apart: even the smallest window has more wall geoms than the limit allows."""
    from maps.synthetic import street_grid
    from sim.mapwindow import WindowConfig
    from sim.mapworld import map_session

    dense = street_grid(40 * 40, spacing_m=10.0, jitter=0.0, drop=0.0)
    cfg = WindowConfig(mode="window", size_m=60.0, min_size_m=60.0, max_geoms=50, limit_geoms=50)
    with pytest.raises(SimError, match="more than the renderer's limit of 50") as err:
        map_session(dense, _centre_node(dense), render=False, window=cfg)
    assert "\n" not in str(err.value)


def test_a_level_without_walkable_area_is_left_out(town):
    """A level made only of an isolated node (an elevator stub): the world leaves it out instead of failing;
    asking for that level by name still fails with a clear error."""
    from maps.model import CampusMap
    from sim.mapworld import map_session, world_from_map

    g = nx.MultiDiGraph(town.graph)
    n0 = _centre_node(town)
    d = g.nodes[n0]
    g.add_node(-1, x=d["x"], y=d["y"], level=1.0, lat=d["lat"], lon=d["lon"])
    m = CampusMap(g, center=town.center, name="stubby")
    assert m.levels == (0.0, 1.0)
    s = map_session(m, n0, render=False)
    assert s.world.levels == (0.0,)
    with pytest.raises(SimError, match="no walkable area on level 1"):
        world_from_map(m, levels=(1.0,), bounds=s.bounds)
