"""The simulator on every committed real map (the bundled campus, tests/data, ../shared/maps): the world
builds around the robot, renders real frames within the renderer's default scene, and follows the robot
to the far end of the map."""

import math

import pytest

pytest.importorskip("maps")

SCENE_GEOMS = 400  # the renderer's default scene buffer (`sim.gl.Renderer(max_geoms=400)`)


def _seen(frame) -> bool:
    """A frame with a floor and walls in it (not the black of a dropped scene, not one flat colour)."""
    return frame.mean() > 20 and frame.std() > 5


def test_the_sim_world_builds_and_renders_on_every_committed_map(committed_map, load_committed):
    from sim.mapworld import map_session, node_pose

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
        fx, fy, fyaw, flv = node_pose(m, far.node)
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
