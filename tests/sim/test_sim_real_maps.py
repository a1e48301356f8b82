"""The simulator on every committed real map (the bundled campus, tests/data, any other map in
../shared/maps): the world builds around the robot, renders real frames within the renderer's default
scene, follows the robot to the far end of the map, and a robot steered along a planned route drives its
first metres without touching a wall."""

import math

import pytest

pytest.importorskip("maps")

SCENE_GEOMS = 400  # the renderer's default scene buffer (`sim.gl.Renderer(max_geoms=400)`)


def _seen(frame) -> bool:
    """A frame with a floor and walls in it (not the black of a dropped scene, not one flat colour)."""
    return frame.mean() > 20 and frame.std() > 5


def test_the_sim_world_builds_and_renders_on_every_committed_map(committed_map, load_committed):
    from sim.mapworld import map_session

    m = load_committed(committed_map)
    s = map_session(m, m.places[0].node, render=True, seed=0)
    try:
        x, y, _, lv = s.pose()
        assert lv in s.world.walkable
        frame = s.render()
        assert _seen(frame), (m.name, float(frame.mean()), float(frame.std()))
        assert s.renderer._scene.ngeom <= SCENE_GEOMS
        # the place farthest away on the robot's level: the world comes along
        far = max((p for p in m.places if p.level == lv), key=lambda p: math.hypot(p.x - x, p.y - y))
        fx, fy, fyaw, flv = m.node_pose(far.node)
        s.teleport(fx, fy, fyaw, flv)
        assert s.bounds is None or (s.bounds[0] < fx < s.bounds[2] and s.bounds[1] < fy < s.bounds[3])
        frame = s.render()
        assert _seen(frame), (m.name, far.label, float(frame.mean()), float(frame.std()))
        assert s.renderer._scene.ngeom <= SCENE_GEOMS
    finally:
        s.close()


def test_a_building_of_five_levels_draws_one_level_at_a_time(load_committed):
    """TU Dresden APB has levels -1 to 3: the fifth level shares the last geom group with the moving things,
    and a frame still draws only the robot's level (the top level's walls are hidden below it)."""
    from pathlib import Path

    from sim.mapworld import map_session

    path = Path(__file__).resolve().parents[1] / "data" / "TUD_APB_indoor.osm"
    m = load_committed(path)
    assert len(m.levels) == 5
    top = m.levels[-1]
    for lv in (0.0, top):
        place = next(p for p in m.places if p.level == lv)
        s = map_session(m, place.node, render=True, seed=0)
        try:
            assert s.pose()[3] == lv
            assert _seen(s.render())
            assert s.built.static_geoms[top].size > 0, "the top level must be in the world, or this shows nothing"
            # this level and the moving things only (a few invisible parts are skipped): with the top level's
            # walls drawn too it would be static_geoms[top].size more
            assert s.renderer._scene.ngeom <= s.built.drawn_geoms(lv)
        finally:
            s.close()


DRIVE_M = 20.0  # metres driven along the route (or to its first stairs or elevator, when sooner)


def _route_to_drive(m):
    """A route from a place of the largest piece on its busiest level to the place farthest from it there."""
    import collections

    import networkx as nx

    from planner import Planner

    piece = max(nx.weakly_connected_components(m.graph), key=len)
    inside = [p for p in m.places if p.node in piece]
    level = collections.Counter(p.level for p in inside).most_common(1)[0][0]
    a = next(p for p in inside if p.level == level)
    b = max((p for p in inside if p.level == level), key=lambda p: math.hypot(p.x - a.x, p.y - a.y))
    return Planner(m).plan(a.node, b.node)


def test_a_short_drive_along_a_route_on_every_committed_map(committed_map, load_committed):
    """Pure pursuit along the route's polyline (no rendering, 0.8 m/s at most): the robot gets to the end
    of the first DRIVE_M metres without being stopped by a wall once, and without a collision."""
    from sim.mapworld import map_session

    m = load_committed(committed_map)
    r = _route_to_drive(m)
    goal = min(next((r.cum_m[i] for i, k in enumerate(r.seg_kind) if k != "walk"), r.length_m), DRIVE_M)
    assert goal > 5.0, (m.name, r.length_m)
    s = map_session(m, r.nodes[0], render=False, seed=0)
    try:
        along = blocked = collided = 0
        for _ in range(int(3 * goal / (0.8 * s.config.dt_s))):  # a hang guard: three times the time needed
            x, y, yaw, _ = s.pose()
            ahead = [along + 0.1 * k for k in range(31)]  # the nearest route point up to 3 m ahead
            along = min(ahead, key=lambda t: math.dist(r.point_at(min(t, r.length_m)), (x, y)))
            if along >= goal - 0.3:
                break
            tx, ty = r.point_at(min(along + 0.8, r.length_m))
            err = math.atan2(ty - y, tx - x) - yaw
            err = math.atan2(math.sin(err), math.cos(err))
            s.apply_command(0.8 * max(0.0, math.cos(err)) if abs(err) < 0.8 else 0.0, max(-1.0, min(1.0, 2 * err)))
            s.advance()
            blocked += s.blocked
            collided += s.collision()
        assert along >= goal - 0.3, (m.name, along, goal)
        assert blocked == 0 and collided == 0, (m.name, blocked, collided)
        assert s.pose()[3] == r.polyline[0][2]
    finally:
        s.close()
