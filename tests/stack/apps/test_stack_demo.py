"""`decision-nav demo` end to end.

1. The full default demo route (COM1 -> Vision Lab: right, left, the elevator to level 2, left; clutter
   and a walking pedestrian) driven by the real planner, tracker, localizer, controller core and
   supervisor gate in lockstep with the simulator. The policy is a PRIVILEGED oracle
   (`demo_oracle.RouteOracle`: true pose + the planner's route, obeying the mode it is given), so
   this proves the stack pipeline, elevator ride included, not the learned controller.
2. The demo with a real (untrained) DECISION checkpoint for a few simulated seconds, through the CLI
   handler: summary, JSON, pictures and the recording are written.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("maps")
pytest.importorskip("mujoco")

HERE = Path(__file__).parent


def _oracle():
    spec = importlib.util.spec_from_file_location("demo_oracle", HERE / "demo_oracle.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.RouteOracle()


def test_demo_route_reaches_the_goal_with_turns_elevator_and_pedestrian(tmp_path):
    from core.modes import Mode
    from stack.apps.demo import DemoConfig, run_demo
    from stack.runtime.record import read_bag

    oracle = _oracle()
    result = run_demo(DemoConfig(out=str(tmp_path / "demo"), timeout_s=150.0), policy=oracle)
    d = result.to_dict()
    assert result.reached, d
    assert result.stopped_by == "arrived"
    modes = [i["mode"] for i in result.intentions]
    assert {"turn-left", "turn-right", "take-elevator"} <= set(modes), modes
    assert modes.index("turn-right") < modes.index("take-elevator")
    assert {Mode.TURN_LEFT, Mode.TURN_RIGHT, Mode.TAKE_ELEVATOR} <= set(oracle.modes)  # the controller saw them
    assert result.elevator_rides == 1
    # waiting at the hall, riding and facing the door stand still in take-elevator: no recovery fires there
    assert not [b for b in result.behaviors if b["kind"] in ("recovery", "stuck")], result.behaviors
    assert result.stack_arrived and result.goal_level_ok and result.goal_error_m <= 2.5, d  # estimate error + arrive radius
    assert result.scene["pedestrians"] >= 1 and result.scene["clutter"] >= 2
    assert result.collisions == 0 and result.collision_events == []
    assert 0.9 * result.route_length_m < result.distance_m < 1.3 * result.route_length_m
    assert result.time_s < 150.0
    out = tmp_path / "demo"
    assert json.loads((out / "summary.json").read_text())["reached"] is True
    for name in ("map.png", "frames.png"):
        assert (out / name).stat().st_size > 10_000
    kinds = {type(r.msg).__name__ for r in read_bag(out / "bag")}
    assert {"Frame", "Intention", "PoseEstimate", "Command", "SafeCommand", "SupervisorState"} <= kinds, kinds


def test_demo_cli_with_an_untrained_checkpoint_writes_summary_and_pictures(tmp_path, capsys):
    import torch

    from controller import build_model
    from controller.checkpoint import save_checkpoint
    from stack.apps import demo_cli

    torch.manual_seed(0)
    torch.set_num_threads(1)
    net = build_model("decision", "default")
    net.eval()
    ckpt = save_checkpoint(tmp_path / "ckpt", net, "decision")
    parser = argparse.ArgumentParser()
    demo_cli.register(parser.add_subparsers())
    out = tmp_path / "out"
    args = parser.parse_args(["demo", "--checkpoint", str(ckpt), "--timeout", "4", "--out", str(out), "--json"])
    rc = args.func(args)
    summary = json.loads(capsys.readouterr().out)
    assert rc == 1 and summary["reached"] is False and summary["stopped_by"] == "timeout"
    for key in ("reached", "time_s", "collisions", "intentions", "distance_m", "interventions", "route_length_m",
                "out_files"):
        assert key in summary
    assert summary["intentions"][0]["mode"] == "go-forward"
    assert len(summary["collision_events"]) == summary["collisions"]
    assert 3.9 < summary["time_s"] < 4.3
    assert summary["controller"].startswith("checkpoint")
    for name in ("map.png", "frames.png", "summary.json"):
        assert (out / name).is_file(), summary["out_files"]
    assert (out / "bag" / "metadata.yaml").is_file()
    # a second run into the same directory replaces the previous recording
    args = parser.parse_args(["demo", "--checkpoint", str(ckpt), "--timeout", "1", "--out", str(out), "--no-record"])
    assert args.func(args) == 1
    assert not (out / "bag").exists()


def test_demo_refuses_unknown_places_and_missing_checkpoints(tmp_path):
    from stack.apps.demo import DemoConfig, DemoError, run_demo

    with pytest.raises(DemoError, match="Nowhere"):
        run_demo(DemoConfig(goal="Nowhere Hall", out=str(tmp_path / "a"), checkpoint=str(tmp_path)))
    with pytest.raises(DemoError, match=r"config\.json"):
        run_demo(DemoConfig(out=str(tmp_path / "b"), checkpoint=str(tmp_path)))
    with pytest.raises(DemoError, match="timeout_s"):
        DemoConfig(timeout_s=0)


def test_demo_textures_fixed_by_default_or_one_seeded_draw_of_the_training_families():
    from sim.world import Appearance
    from stack.apps.demo import DemoConfig, DemoError, _appearance

    assert _appearance(DemoConfig()) is None  # the simulator's default materials
    a, b = (_appearance(DemoConfig(textures="random", seed=s)) for s in (1, 2))
    assert isinstance(a, Appearance) and a != Appearance() and a != b
    assert _appearance(DemoConfig(textures="random", seed=1)) == a  # the seed fixes the draw
    with pytest.raises(DemoError, match=r"textures.*fixed, random.*'wood'"):
        DemoConfig(textures="wood")


@pytest.mark.slow
def test_demo_realtime_over_the_bus_reaches_the_goal(tmp_path):
    """The same route with the node adapters on the zenoh bus and the simulator in real time (~80 s)."""
    from stack.apps.demo import DemoConfig, run_demo

    oracle = _oracle()
    result = run_demo(DemoConfig(out=str(tmp_path / "rt"), timeout_s=150.0, realtime=True), policy=oracle)
    assert result.reached, result.to_dict()
    assert result.elevator_rides == 1 and result.collisions == 0
    assert {"turn-left", "turn-right", "take-elevator"} <= {i["mode"] for i in result.intentions}


def test_scene_places_clutter_and_a_pedestrian_clear_of_the_route_inside_the_corridors():
    from shapely.geometry import LineString, Point

    import maps
    import planner as pl
    from stack.apps.demo import StairFreePlanner
    from stack.apps.demo_scene import SceneConfig, Walker, place_scene

    campus = maps.load_map()
    route = StairFreePlanner(pl.Planner(campus, pl.PlannerConfig())).plan("COM1", "Vision Lab")
    scene = place_scene(campus, route.polyline, SceneConfig(), seed=3)
    assert len(scene.clutter()) >= 3 and len(scene.walkers) == 1
    for lv in {o.level for o in scene.obstacles}:
        centre = LineString([(x, y) for x, y, lev in route.polyline if lev == lv])
        area = campus.corridors(lv)
        for o in (o for o in scene.obstacles if o.level == lv):
            assert area.contains(Point(o.x, o.y).buffer(o.radius_m)), o
            assert centre.distance(Point(o.x, o.y)) - o.radius_m >= 0.5, o
    w = Walker("p", (0.0, 0.0), (2.0, 0.0), 1.0, 1.0)
    xs = []
    for _ in range(50):
        w.update(0.1)
        xs.append(w.position()[0])
    assert max(xs) == 2.0 and min(xs[20:]) < 1.0  # walks to the end and back


def test_demo_stops_on_sigint_with_the_robot_stopped(tmp_path, capsys):
    import os
    import signal
    import threading
    import time

    from stack.apps import demo, demo_cli

    oracle = _oracle()
    original = signal.getsignal(signal.SIGINT)

    def interrupt():  # once the demo has installed its handler (setup takes a few seconds, more on a busy machine)
        t_end = time.monotonic() + 400  # (the test's own limit is 600 s)
        while signal.getsignal(signal.SIGINT) is original and time.monotonic() < t_end:
            time.sleep(0.05)
        time.sleep(1.5)
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=interrupt, daemon=True).start()
    stopped = {}
    real_run = demo.run_demo

    def run_with_oracle(cfg, policy=None, stop=None):
        result = real_run(cfg, policy=oracle, stop=stop)
        s = oracle.stack
        stopped["cmd"] = s.backend._cmd
        return result
    parser = argparse.ArgumentParser()
    demo_cli.register(parser.add_subparsers())
    args = parser.parse_args(["demo", "--timeout", "120", "--out", str(tmp_path), "--json", "--no-record"])
    demo.run_demo = run_with_oracle
    try:
        rc = args.func(args)
    finally:
        demo.run_demo = real_run
    summary = json.loads(capsys.readouterr().out)
    assert rc == 1 and summary["stopped_by"] == "interrupted" and summary["time_s"] < 100, summary
    assert stopped["cmd"] == (0.0, 0.0)
    assert signal.getsignal(signal.SIGINT) is original


def test_an_arrival_on_the_wrong_floor_is_not_reached():
    # The stack's arrival is judged on the localization estimate; a robot that left the cabin before
    # the ride while the estimate took it "arrives" under the goal, one floor down.
    from types import SimpleNamespace

    from stack.apps.demo import DemoResult, Trace, _goal_check, format_summary

    route = SimpleNamespace(polyline=[(-47.5, -31.0, 1.0), (-37.5, -16.0, 1.0), (-19.5, -21.3, 2.0)])
    trace = Trace(truth=[(0.0, -47.5, -31.0, 1.57, 1.0), (113.0, -20.0, -21.3, 0.0, 1.0)])
    reached, error, level_ok = _goal_check(route, trace, arrived=True)
    assert error == pytest.approx(0.5) and level_ok is False and reached is False
    trace.truth.append((114.0, -19.0, -21.0, 0.0, 2.0))
    assert _goal_check(route, trace, arrived=True)[::2] == (True, True)
    assert _goal_check(route, trace, arrived=False)[0] is False  # the stack must have arrived too
    assert _goal_check(route, Trace(), arrived=True) == (False, None, None)
    r = DemoResult(reached=False, time_s=113.0, distance_m=51.0, collisions=0, interventions=0, intentions=[],
                   route_length_m=49.9, start="COM1", goal="Vision Lab", mode="fast", controller="c",
                   stopped_by="arrived", wall_s=30.0, stack_arrived=True, goal_error_m=0.5, goal_level_ok=False)
    assert "the stack believed it arrived, but the robot is on another level" in format_summary(r)
    assert r.shortfall() == "on another level"


def test_demo_runs_sweeps_seeds_and_tabulates_them(tmp_path, monkeypatch):
    """`decision-nav demo --runs 2`: two seeds, a folder each, one sweep.jsonl line per finished run and
    a sweep.md with the count; the oracle reaches the goal on both."""
    import stack.apps.demo_sweep as sweep
    from stack.apps.demo import DemoConfig
    from stack.apps.demo_sweep import run_sweep

    oracle = _oracle()
    cfg = DemoConfig(out=str(tmp_path / "sweep"), timeout_s=150.0, seed=3, record=False)
    real = sweep.run_demo
    monkeypatch.setattr(sweep, "run_demo", lambda c, stop=None: real(c, policy=oracle, stop=stop))
    done = run_sweep(cfg, 2, progress=False)
    assert [s for s, _ in done] == [3, 4] and all(r.reached for _, r in done)
    lines = [json.loads(x) for x in (tmp_path / "sweep" / "sweep.jsonl").read_text().splitlines()]
    assert [d["seed"] for d in lines] == [3, 4] and all(d["reached"] for d in lines)
    assert "reached in 2 of 2 runs" in (tmp_path / "sweep" / "sweep.md").read_text()
    assert (tmp_path / "sweep" / "seed-4" / "map.png").is_file()


def test_the_summary_names_what_each_collision_hit():
    from stack.apps.demo import DemoResult, format_summary

    r = DemoResult(reached=False, time_s=10.0, distance_m=5.0, collisions=2, interventions=0, intentions=[],
                   route_length_m=50.0, start="A", goal="B", mode="fast", controller="c", stopped_by="timeout",
                   wall_s=1.0, collision_events=[{"t_s": 3.5, "with": "wall"}, {"t_s": 7.25, "with": "clutter_2"}])
    assert "collisions:    2 (wall@3.5s, clutter_2@7.2s)" in format_summary(r)


def test_a_goal_behind_the_start_is_reached_after_a_turn_in_place(tmp_path):
    """COM1 Lobby -> Bicycle Rack: the route leaves the start 180 degrees behind the robot's heading,
    so the stack turns in place first (a `turn` behaviour at t = 0 with its reason), then drives
    there. The oracle policy stands in for the learned controller, as in the first test."""
    from stack.apps.demo import DemoConfig, run_demo

    result = run_demo(DemoConfig(start="COM1 Lobby", goal="Bicycle Rack", out=str(tmp_path / "demo"),
                                 timeout_s=150.0, record=False), policy=_oracle())
    d = result.to_dict()
    assert result.reached and result.stopped_by == "arrived", d
    turns = [b for b in d["behaviors"] if b["kind"] == "turn"]
    assert turns and turns[0]["t_s"] < 1.0 and "behind" in turns[0]["reason"], d["behaviors"]
    assert 0.9 * result.route_length_m < result.distance_m < 1.3 * result.route_length_m


def test_the_sweep_table_counts_turns_and_recoveries_per_run():
    from stack.apps.demo import DemoConfig
    from stack.apps.demo_sweep import format_sweep_rows

    base = {"reached": True, "time_s": 100.0, "elevator_rides": 1, "stack_arrived": True, "goal_level_ok": True,
            "goal_error_m": 1.0, "collisions": 0, "stopped_by": "arrived", "behaviors": []}
    rows = [{**base, "seed": 0},
            {**base, "seed": 1, "reached": False, "stack_arrived": False, "stopped_by": "stuck",
             "behaviors": [{"kind": "turn", "t_s": 0.0}, {"kind": "recovery", "t_s": 50.0},
                           {"kind": "recovery", "t_s": 60.0}]}]
    md = format_sweep_rows(DemoConfig(timeout_s=240.0), rows)
    assert "reached in 1 of 2 runs" in md
    assert "Recoveries in 1 run(s) (seed 1: not reached); turns in place in 1." in md
    assert "Recoveries in take-elevator (stalls) in 0 run(s) (none); gave up (`stuck`) in 1 (seed 1)." in md
    lift = [{**base, "seed": 2, "behaviors": [{"kind": "recovery", "t_s": 50.0, "reason": "attempt 1/3: take-elevator: "
                                                "the commands asked for +1.0 m, the robot moved 0.00 m"}]}]
    assert "in take-elevator (stalls) in 1 run(s) (seed 2: reached)" in format_sweep_rows(DemoConfig(), rows + lift)
    assert md.splitlines()[-1].endswith("| stuck | 1 | 2 |") and md.splitlines()[-2].endswith("| arrived | 0 | 0 |")
