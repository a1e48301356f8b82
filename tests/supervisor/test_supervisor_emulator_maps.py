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

    with pytest.raises(SupervisorError, match="unknown start place 'Atlantis'; places include") as err:
        campus_session(None, "Atlantis", 0)
    assert "\n" not in str(err.value)
