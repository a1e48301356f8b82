"""The Spot emulator starts on every committed real map (`decision-nav sim spot-emulator --map FILE`): its
physics thread builds the map's world and serves real camera frames."""

from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("maps")


def test_the_emulator_starts_on_every_committed_map(committed_map, load_committed, monkeypatch):
    import maps
    from supervisor.cli import campus_session
    from supervisor.emulator import SpotEmulator

    monkeypatch.setattr(maps, "load_map", lambda path=None, config=None: load_committed(
        None if path is None else Path(path)))  # each map is loaded once per test session
    path = None if committed_map is None else str(committed_map)
    with SpotEmulator(lambda: campus_session(path, None, 0)) as emu:
        frame = None
        for _ in range(1000):  # a hang guard, not a deadline: the physics thread renders on request
            frame = emu.robot.latest_frame(timeout=0.5)
            if frame is not None:
                break
        assert frame is not None, "the emulator served no camera frame"
        assert frame.mean() > 20 and frame.std() > 5, (float(frame.mean()), float(frame.std()))
        place = load_committed(committed_map).places[0]
        assert emu.robot.world.pose()[3] == place.level


def test_an_unknown_start_place_is_one_line(campus):
    from supervisor.cli import campus_session
    from supervisor.errors import SupervisorError

    with pytest.raises(SupervisorError, match="unknown start place 'Atlantis': unknown place 'Atlantis' on") as err:
        campus_session(None, "Atlantis", 0)
    assert "\n" not in str(err.value)


def test_start_is_read_as_run_reads_it(campus, monkeypatch):
    """`spot-emulator --start` takes what `run --start` takes (the same resolver): partial names, names
    without their accents or case, node ids, `xy:X,Y[,level]`, `lat,lon`; an ambiguous name is one line
    listing the candidates."""
    import maps
    import sim.mapworld
    from stack.runtime.compose import start_pose
    from supervisor.cli import campus_session
    from supervisor.errors import SupervisorError

    monkeypatch.setattr(maps, "load_map", lambda path=None, config=None: campus)
    monkeypatch.setattr(sim.mapworld, "map_session", lambda m, node, seed=0: node)  # the node it would start at
    vending = next(p for p in campus.places if p.name == "Vending Machine")
    n = campus.graph.nodes[vending.node]
    lat, lon = campus.to_geo(n["x"], n["y"])
    specs = ["vending", "VÉNDING  machine", f"node:{vending.node}", f"{lat:.7f},{lon:.7f}",
             f"xy:{n['x'] + 0.4:.2f},{n['y']:.2f},{n['level']:g}"]
    for spec in specs:
        assert campus_session(None, spec, 0) == start_pose(campus, spec)[1], spec
    assert campus_session(None, "vending", 0) == vending.node
    assert campus_session(None, None, 0) == campus.places[0].node
    with pytest.raises(SupervisorError, match=r"^unknown start place 'pantry': ambiguous place 'pantry': 2 pla") as err:
        campus_session(None, "pantry", 0)
    msg = str(err.value)
    assert "\n" not in msg and ("use its ref" in msg or "node id" in msg), msg
