"""`--split` restarts: child command lines that survive negative values, backoff, a reason said once.

No stack and no robot: fake processes on a fake clock, and real child processes that exit at once.
"""

from __future__ import annotations

import io
import logging
import math
import sys
from types import SimpleNamespace

import pytest

from stack.runtime.bus import BusConfig
from stack.runtime.groups import GroupProcesses, RestartPolicy, child_argv
from stack.runtime.launch import LaunchError, RunConfig
from stack.runtime.split import parser

POSE = (-63.48, -12.5, -1.25, 0.0)


def _parsed(argv: list[str]):
    assert argv[:3] == [sys.executable, "-m", "stack.runtime.split"]
    return parser().parse_args(argv[3:])


def test_negative_values_round_trip_through_the_child_parser():
    cfg = RunConfig(start="-3.5,2", name="-bot", seed=-1, bus=BusConfig(listen=("tcp/127.0.0.1:7447",)))
    a = _parsed(child_argv(cfg, "localization", "tcp/127.0.0.1:7447", init_pose=POSE))
    assert tuple(float(v) for v in a.init_pose.split(",")) == pytest.approx(POSE)
    assert (a.node, a.start, a.name, a.seed, a.connect) == ("localization", "-3.5,2", "-bot", -1, "tcp/127.0.0.1:7447")
    assert not a.take_lease


def test_the_space_separated_form_parses_too():
    """The old command line (`--init-pose -63.48,...`, what a plain argparse parser read as an option
    and exited 2 on) parses to the same pose as `--init-pose=-63.48,...`."""
    base = ["--node", "localization", "--connect", "tcp/x:1"]
    spaced = parser().parse_args([*base, "--init-pose", "-63.48,1.0,0.0,0"])
    joined = parser().parse_args([*base, "--init-pose=-63.48,1.0,0.0,0"])
    assert spaced.init_pose == joined.init_pose == "-63.48,1.0,0.0,0"


def test_spot_options_and_take_lease_reach_the_robot_group():
    cfg = RunConfig(robot="spot", hostname="127.0.0.1", spot_port=4443, spot_ca="/tmp/ca.pem", take_lease=True)
    a = _parsed(child_argv(cfg, "robot", "tcp/127.0.0.1:7447"))
    assert (a.robot, a.hostname, a.spot_port, a.spot_ca, a.take_lease) == ("spot", "127.0.0.1", 4443, "/tmp/ca.pem",
                                                                           True)
    assert a.init_pose is None


def test_backoff_doubles_up_to_the_cap():
    p = RestartPolicy(initial_s=0.5, max_s=30.0, factor=2.0)
    assert [p.delay(n) for n in range(1, 10)] == [0.5, 1, 2, 4, 8, 16, 30, 30, 30]
    assert p.delay(10_000) == 30.0


@pytest.mark.parametrize(("field", "value"), [("initial_s", 0.0), ("max_s", float("nan")), ("factor", 0.5),
                                              ("healthy_s", -1.0), ("max_s", 0.1)])
def test_policy_validation_names_field_and_value(field, value):
    with pytest.raises(LaunchError, match=field):
        RestartPolicy(**{field: value})


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class FakeProc:
    """A child that runs until `exit(code)`."""

    def __init__(self) -> None:
        self.returncode = None
        self.stderr = None

    def poll(self):
        return self.returncode

    def exit(self, code: int) -> None:
        self.returncode = code


def _fakes(clock, policy):
    procs: list[FakeProc] = []

    def popen(argv, **kw):
        procs.append(FakeProc())
        return procs[-1]
    groups = GroupProcesses(lambda name: ["child", name], policy, clock=clock, popen=popen, echo=io.StringIO())
    return groups, procs


def test_quick_failures_back_off_and_a_healthy_run_resets(caplog):
    clock, policy = Clock(), RestartPolicy(initial_s=0.5, max_s=4.0, healthy_s=10.0)
    groups, procs = _fakes(clock, policy)
    groups.start(["localization"])
    caplog.set_level(logging.INFO, logger="stack.runtime.groups")
    clock.t += 60.0  # it ran healthy, then it is killed: back after initial_s
    procs[-1].exit(-9)
    assert groups.check(["localization"]) == []
    clock.t += 0.49
    assert groups.check(["localization"]) == []
    clock.t += 0.01
    assert groups.check(["localization"]) == ["localization"] and len(procs) == 2
    for _ in range(5):  # each restart dies at once: 1, 2, 4, 4, 4 s
        procs[-1].exit(2)
        groups.check(["localization"])
        clock.t += groups.groups["localization"].delays[-1]
        assert groups.check(["localization"]) == ["localization"]
    assert groups.groups["localization"].delays == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    clock.t += 10.0  # now it stays up: healthy again, said once
    groups.check(["localization"])
    assert sum("running again" in r.getMessage() for r in caplog.records) == 1
    procs[-1].exit(-9)
    groups.check(["localization"])
    assert groups.groups["localization"].delays[-1] == 0.5


def test_a_group_that_is_not_restartable_is_reported_once(caplog):
    clock = Clock()
    groups, procs = _fakes(clock, RestartPolicy())
    groups.start(["robot"])
    procs[0].exit(1)
    caplog.set_level(logging.WARNING, logger="stack.runtime.groups")
    for _ in range(5):
        clock.t += 1.0
        assert groups.check(["localization"]) == []
    assert len(procs) == 1
    assert [r.getMessage() for r in caplog.records] == ["node group robot exited with code 1"]


def test_a_child_that_cannot_start_says_why_once(caplog):
    """Real child processes that write a usage error and exit 2 (as the old `--init-pose -63.48` did)."""
    code = ("import sys; sys.stderr.write('usage: python -m stack.runtime.split ...\\n"
            "python -m stack.runtime.split: error: argument --init-pose: expected one argument\\n'); sys.exit(2)")
    clock, echo = Clock(), io.StringIO()
    groups = GroupProcesses(lambda name: [sys.executable, "-I", "-S", "-c", code],
                            RestartPolicy(initial_s=0.5, max_s=8.0), clock=clock, echo=echo)
    caplog.set_level(logging.DEBUG, logger="stack.runtime.groups")
    groups.start(["localization"])
    for _ in range(6):
        g = groups.groups["localization"]
        assert g.proc.wait(30) == 2
        assert groups.check(["localization"]) == []  # exit noticed, restart scheduled
        clock.t += g.delays[-1]
        assert groups.check(["localization"]) == ["localization"]
    groups.groups["localization"].proc.wait(30)
    assert groups.groups["localization"].delays == [0.5, 1.0, 2.0, 4.0, 8.0, 8.0]
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1, warnings
    assert "exited with code 2: python -m stack.runtime.split: error: argument --init-pose" in warnings[0]
    assert echo.getvalue().count("expected one argument") == 1  # only the first start's stderr is echoed


def test_the_launcher_restarts_localization_from_the_last_pose(bus, endpoint):
    """`_wait` with fake groups on a real bus: a localization restarted after a pose west and south of
    the origin gets it as `--init-pose=...`, which its own parser reads back."""
    import threading
    import time

    from stack.runtime import messages as m
    from stack.runtime.launch import _wait

    pub = bus.publisher(bus.keys.pose)
    stop = threading.Event()

    class FakeGroups:
        argv = None

        def __init__(self) -> None:
            self.seen: list[list[str]] = []
            self.restartable = None

        def check(self, restartable):
            self.restartable = tuple(restartable)
            pub.put(m.PoseEstimate(time.time(), 1, *POSE))
            argv = self.argv("localization")
            self.seen.append(argv)
            if any(a.startswith("--init-pose=") for a in argv):
                stop.set()
                return ["localization"]
            return []

    groups = FakeGroups()
    cfg = RunConfig(name="testbot", bus=BusConfig(listen=(endpoint,)), duration_s=120.0)  # a hang guard
    _wait(cfg, stop, bus, groups)
    assert stop.is_set(), "no pose reached the launcher"
    assert groups.restartable == ("robot", "localization", "planner", "controller")
    a = _parsed(groups.seen[-1])
    assert tuple(float(v) for v in a.init_pose.split(",")) == pytest.approx(POSE)
    assert _parsed(groups.argv("planner")).init_pose is None


def test_a_planner_restarted_just_after_its_goal_gets_the_goal_again(bus, endpoint):
    """`_wait` with fake groups and a fake planner on a real bus whose `status` answers before its `goal`
    queryable is up (a planner still starting): the launcher does not take that status's "no destination"
    for the goal it has yet to deliver, so a planner that dies right after the goal reached it gets it again."""
    import threading

    from stack.runtime.launch import _wait

    planner, stop = bus.child("fake-planner"), threading.Event()
    goals: list[str] = []
    state = {"destination": None}
    planner.queryable(bus.keys.status, lambda _r: {"ok": True, "route": {"destination": state["destination"]}})

    def on_goal(request: dict) -> dict:
        goals.append(request["place"])
        state["destination"] = request["place"]
        return {"ok": True, "destination": request["place"]}

    class FakeGroups:
        argv = None

        def __init__(self) -> None:
            self.calls = self.restarts = 0

        def check(self, _restartable):
            self.calls += 1
            if self.calls == 1:  # the first goal query found no planner; now it serves goals too
                planner.queryable(bus.keys.goal, on_goal)
            if len(goals) == 1 and not self.restarts:  # it died once the goal reached it: a new process
                self.restarts, state["destination"] = 1, None
                return ["planner"]
            if len(goals) == 2:
                stop.set()
            return []

    groups = FakeGroups()
    cfg = RunConfig(name="testbot", goal="AdaComp Lab", bus=BusConfig(listen=(endpoint,)), duration_s=60.0)  # a hang guard
    _wait(cfg, stop, bus, groups)
    assert groups.restarts == 1 and goals == ["AdaComp Lab", "AdaComp Lab"], goals


TRUTH = (-60.25, -21.0, 2.5, 1.0)


def test_the_launcher_restarts_the_sim_robot_group_where_it_was_and_as_it_was(bus, endpoint):
    """`_wait` with fake groups on a real bus, which carries a pose estimate, the simulator's true pose and
    an e-stopped supervisor state: a restarted sim robot group starts its world at the true pose, not the
    estimate, e-stopped for the same reason, and reclaims no lease (that is spot's)."""
    import threading
    import time

    from stack.runtime import messages as m
    from stack.runtime.launch import _wait

    pubs = {k: bus.publisher(k) for k in (bus.keys.pose, bus.keys.sim_truth, bus.keys.supervisor_state)}
    stop = threading.Event()

    class FakeGroups:
        argv = None

        def __init__(self) -> None:
            self.seen: list[str] = []

        def check(self, _restartable):
            t = time.time()
            pubs[bus.keys.pose].put(m.PoseEstimate(t, 0, *POSE))
            pubs[bus.keys.sim_truth].put(m.PoseEstimate(t, 0, *TRUTH, frame_id="truth"))
            pubs[bus.keys.supervisor_state].put(m.SupervisorState(t, 0, "estop", "e-stop: requested by alice"))
            self.seen = self.argv("robot")  # each of the three arrives in its own time: until all have
            if "--init-pose=" + ",".join(f"{v:.6f}" for v in TRUTH) in self.seen and any(
                    a.startswith("--estop=") for a in self.seen):
                stop.set()
            return []

    groups = FakeGroups()
    cfg = RunConfig(name="testbot", bus=BusConfig(listen=(endpoint,)), duration_s=120.0)  # a hang guard
    _wait(cfg, stop, bus, groups)
    assert stop.is_set(), f"no restart at the true pose, e-stopped: {groups.seen}"
    a = _parsed(groups.seen)
    assert tuple(float(v) for v in a.init_pose.split(",")) == pytest.approx(TRUTH)
    assert (a.node, a.estop, a.paused, a.reclaim_lease, a.take_lease) == ("robot", "requested by alice", False,
                                                                          False, False)


def test_a_restarted_spot_robot_group_reclaims_its_lease_and_keeps_no_pose():
    from stack.runtime.launch import Heard, restart_argv

    cfg = RunConfig(robot="spot", hostname="127.0.0.1", spot_port=4443)
    a = _parsed(restart_argv(cfg, "robot", Heard(pose=SimpleNamespace(x=1.0, y=2.0, yaw=0.0, level=1.0))))
    assert (a.robot, a.reclaim_lease, a.take_lease, a.init_pose, a.estop, a.paused) == ("spot", True, False, None,
                                                                                        None, False)
    assert _parsed(restart_argv(_with_take(cfg), "robot", Heard())).take_lease  # --take-lease stays as asked
    assert not _parsed(restart_argv(cfg, "planner", Heard())).reclaim_lease


def _with_take(cfg: RunConfig) -> RunConfig:
    from dataclasses import replace

    return replace(cfg, take_lease=True)


def test_a_pause_hidden_by_an_estop_or_a_fault_is_kept():
    """The supervisor's published state shows one thing: an e-stop hides a pause, and so does a fault
    (`stopped`); the launcher keeps the pause until it sees the supervisor drive again."""
    from stack.runtime import messages as m
    from stack.runtime.launch import Heard

    heard = Heard()
    said = []
    for state, reason in [("active", ""), ("paused", "paused by operator"), ("estop", "e-stop: requested"),
                          ("stopped", "fault: robot: lease lost"), ("paused", "paused by operator"),
                          ("active", ""), ("estop", "e-stop: ")]:
        heard.on_supervisor(m.SupervisorState(0.0, 0, state, reason))
        said.append((heard.estop, heard.paused))
    assert said == [(None, False), (None, True), ("requested", True), (None, True), (None, True), (None, False),
                    ("e-stop", False)]


def test_a_dead_robot_group_is_restarted_with_backoff_from_what_was_heard_last():
    """`GroupProcesses` with the launcher's `RESPAWN` and `restart_argv` (fake processes, fake clock): the
    robot group is restarted after 0.5 s, then 1 s and 2 s as each restart dies at once, each time from
    the latest true pose heard."""
    from stack.runtime.launch import RESPAWN, Heard, restart_argv

    clock, argvs = Clock(), []
    procs: list[FakeProc] = []

    def popen(argv, **_kw):
        argvs.append(argv)
        procs.append(FakeProc())
        return procs[-1]

    heard, cfg = Heard(), RunConfig(name="testbot")
    groups = GroupProcesses(lambda name: restart_argv(cfg, name, heard), RestartPolicy(initial_s=0.5, max_s=30.0),
                            clock=clock, popen=popen, echo=io.StringIO())
    groups.start(["robot"])
    assert _parsed(argvs[0]).init_pose is None  # the first start: at --start
    clock.t += 60.0
    for k in range(3):
        heard.truth = SimpleNamespace(x=-10.0 - k, y=2.0, yaw=0.5, level=1.0)
        procs[-1].exit(-9)
        assert groups.check(RESPAWN) == []
        clock.t += groups.groups["robot"].delays[-1] - 0.01
        assert groups.check(RESPAWN) == []
        clock.t += 0.01
        assert groups.check(RESPAWN) == ["robot"]
        assert float(_parsed(argvs[-1]).init_pose.split(",")[0]) == -10.0 - k
    assert groups.groups["robot"].delays == [0.5, 1.0, 2.0]


def test_a_killed_localization_comes_back_again_and_again(bus, endpoint, fakes):
    """The issue's case, end to end: a real `python -m stack.runtime.split --node=localization` child on the
    bundled map, started west and south of the origin, SIGKILLed three times; the launcher's loop
    restarts it each time from the last published pose (`--init-pose=-92.5,...`) and it publishes
    poses again (before the fix each restart exited 2 at once)."""
    import threading

    from stack.runtime import messages as m
    from stack.runtime.groups import stop_groups
    from stack.runtime.launch import _wait

    cfg = RunConfig(name="testbot", start="Bicycle Rack", bus=BusConfig(listen=(endpoint,)))
    poses: list = []
    bus.subscribe(bus.keys.pose, m.PoseEstimate, poses.append, max_age_s=None)
    groups = GroupProcesses(lambda name: child_argv(cfg, name, endpoint), RestartPolicy(initial_s=0.2, max_s=1.0))
    groups.start(["localization"])
    stop = threading.Event()
    loop = threading.Thread(target=_wait, args=(cfg, stop, bus, groups), daemon=True)
    loop.start()
    try:
        for kill in range(4):
            g = groups.groups["localization"]
            mark = len(poses)
            up = fakes.wait_until(lambda g=g, k=kill, n=mark: g.restarts == k and len(poses) > n + 3, 120.0)
            assert up, (kill, g.restarts, len(poses) - mark)
            assert poses[-1].x < -50 and poses[-1].y < -20, poses[-1]  # where it started: west and south
            if kill < 3:
                g.proc.kill()
                assert fakes.wait_until(lambda g=g, k=kill: g.restarts == k + 1, 30.0)
                argv = _parsed(g.proc.args)
                assert float(argv.init_pose.split(",")[0]) < -50, argv.init_pose
    finally:
        stop.set()
        loop.join(5.0)
        stop_groups(groups.procs)
    assert len(groups.groups["localization"].delays) == 3
    assert all(0.2 <= d <= 1.0 for d in groups.groups["localization"].delays)


START_LIMIT_S = 300.0
"""How long a real group process may take to start and work: a hang guard (a controller child imports
torch and loads the map and the policy: about 100 s measured under a 30 % CPU cap on a loaded machine)."""


def _kill_twice(bus, endpoint, fakes, cfg: RunConfig, group: str, works_since, what: str) -> GroupProcesses:
    """`group` as a real `python -m stack.runtime.split` child under the launcher's loop (`_wait`), SIGKILLed twice.
    Before the first kill and after each restart `works_since(t)` must come true, `t` the wall-clock time
    once the current process runs: output stamped with inputs from after `t` is not the killed one's."""
    import threading
    import time

    from stack.runtime.groups import stop_groups
    from stack.runtime.launch import _wait

    groups = GroupProcesses(lambda name: child_argv(cfg, name, endpoint), RestartPolicy(initial_s=0.2, max_s=1.0))
    groups.start([group])
    stop = threading.Event()
    loop = threading.Thread(target=_wait, args=(cfg, stop, bus, groups), daemon=True)
    loop.start()
    try:
        g = groups.groups[group]
        for kill in range(3):
            t_up = time.time()
            fakes.wait_until(lambda t=t_up: works_since(t), START_LIMIT_S,
                             lambda k=kill: f"{what} after {k} restarts of {group} (launcher loop alive: "
                                            f"{loop.is_alive()}, child exit code {g.proc.poll()})")
            if kill < 2:
                g.proc.kill()
                fakes.wait_until(lambda k=kill: g.restarts == k + 1, 60.0,
                                 lambda k=kill: f"restart {k + 1} of {group} (launcher loop alive: {loop.is_alive()})")
    finally:
        stop.set()
        loop.join(5.0)
        stop_groups(groups.procs)
    assert len(g.delays) == 2 and all(0.2 <= d <= 1.0 for d in g.delays), g.delays
    return groups


@pytest.mark.timeout(4 * START_LIMIT_S)  # three starts, each within START_LIMIT_S
def test_a_killed_planner_comes_back_and_plans_again(bus, endpoint, fakes, campus):
    """A real `--node=planner` child on the bundled map, the test publishing the poses (at COM1 Lobby):
    the launcher's loop sets the goal and intentions towards it flow; SIGKILLed twice, the planner is
    restarted, the launcher gives it the destination again and it plans and publishes intentions again."""
    import math
    import time

    from stack.runtime import messages as m
    from stack.runtime.compose import start_pose
    from stack.runtime.nodes.common import Ticker

    (x, y, yaw, level), _ = start_pose(campus, "COM1 Lobby")
    pub = bus.publisher(bus.keys.pose)
    poses = Ticker("test-poses", 0.2, lambda _now: pub.put(m.PoseEstimate(time.time(), 0, x, y, yaw, level))).start()
    intentions: list = []
    bus.subscribe(bus.keys.intention, m.Intention, intentions.append, max_age_s=None)

    def planned_since(t: float) -> bool:
        return any(i.stamp > t and i.goal_id >= 1 and not i.arrived and math.isfinite(i.dist_remaining_m)
                   and i.dist_remaining_m > 0 for i in intentions[-20:])

    cfg = RunConfig(name="testbot", goal="AdaComp Lab", bus=BusConfig(listen=(endpoint,)))
    try:
        groups = _kill_twice(bus, endpoint, fakes, cfg, "planner", planned_since, "an intention towards AdaComp Lab")
    finally:
        poses.stop()
    assert groups.groups["planner"].restarts == 2


@pytest.mark.timeout(4 * START_LIMIT_S)  # three starts, each within START_LIMIT_S
def test_a_killed_controller_comes_back_and_commands_again(bus, endpoint, fakes):
    """A real `--node=controller` child with the shipped checkpoint, fed by in-process fake nodes (camera,
    localization, planner; the launcher's loop sets the goal): its commands flow; SIGKILLed twice, it is
    restarted and commands flow again, for frames taken after the restart."""
    import math

    from stack.runtime import messages as m
    from stack.runtime.compose import shipped_checkpoint

    if shipped_checkpoint() is None:
        pytest.skip("no controller checkpoint is shipped")
    h = fakes.Harness(bus)
    for name in ("camera", "localization", "planner"):
        h.start(name)
    commands: list = []
    bus.subscribe(bus.keys.cmd("controller"), m.Command, commands.append, max_age_s=None)

    def commands_since(t: float) -> bool:
        return any(c.stamp > t and math.isfinite(c.velocity) and math.isfinite(c.yaw_rate) for c in commands[-20:])

    cfg = RunConfig(name="testbot", goal="COM2-204", bus=BusConfig(listen=(endpoint,)))
    try:
        groups = _kill_twice(bus, endpoint, fakes, cfg, "controller", commands_since, "a command")
    finally:
        h.close()
    assert groups.groups["controller"].restarts == 2


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.timeout(4 * START_LIMIT_S)  # three starts, each within START_LIMIT_S
def test_a_killed_robot_group_comes_back_where_it_was_and_drives_again(bus, endpoint, fakes, campus):
    """A real `--node=robot --robot=sim` child (the supervisor and the camera on the simulated world of the
    bundled map, at Bicycle Rack), the test standing in for the other groups: a confident pose estimate and
    the controller's commands (turn in place). The robot turns (its true pose on `sim/truth`); SIGKILLed
    twice, the group is restarted by the launcher's loop, its world starts where the robot was (the last
    true pose, not the start) and the robot turns again."""
    import time
    from itertools import pairwise

    from stack.runtime import messages as m
    from stack.runtime.compose import start_pose
    from stack.runtime.nodes.common import Ticker

    (x, y, yaw, level), _ = start_pose(campus, "Bicycle Rack")
    pose_pub, cmd_pub = bus.publisher(bus.keys.pose), bus.publisher(bus.keys.cmd("controller"))

    def feed(_now: float) -> None:
        t = time.time()
        pose_pub.put(m.PoseEstimate(t, 0, x, y, yaw, level))
        cmd_pub.put(m.Command(t, 0, "controller", 0.0, 0.5))
    feeder = Ticker("test-feed", 0.1, feed).start()
    truths: list = []
    bus.subscribe(bus.keys.sim_truth, m.PoseEstimate, truths.append, max_age_s=None)

    def turned_since(t: float) -> bool:
        after = []
        for p in reversed(truths):
            if p.stamp <= t:
                break
            after.append(p)
        return len(after) >= 2 and abs(_wrap(after[0].yaw - after[-1].yaw)) > 0.3

    cfg = RunConfig(name="testbot", start="Bicycle Rack", bus=BusConfig(listen=(endpoint,)))
    try:
        groups = _kill_twice(bus, endpoint, fakes, cfg, "robot", turned_since, "the robot to turn")
    finally:
        feeder.stop()
    assert groups.groups["robot"].restarts == 2
    runs = [[truths[0]]]  # the true poses of each process (a new publisher's seq starts again)
    for p in truths[1:]:
        (runs[-1].append(p) if p.seq > runs[-1][-1].seq else runs.append([p]))
    assert len(runs) == 3, [len(r) for r in runs]
    assert abs(_wrap(runs[0][0].yaw - yaw)) < 0.05  # the first world starts at the start
    for before, after in pairwise(runs):
        a, b = before[-1], after[0]
        assert math.hypot(b.x - a.x, b.y - a.y) < 0.2 and abs(_wrap(b.yaw - a.yaw)) < 0.2, (a, b)
    assert _parsed(groups.groups["robot"].proc.args).init_pose


class _NodeProc:
    """A `--split` child made of its group's in-process harness nodes: `kill()` is the SIGKILL (the nodes
    are gone at once), `reap()` makes the exit visible to `poll()` (the launcher then restarts the group).
    A robot group gets a new gate (a new process), on the same fake robot (a Spot stays where it is)."""

    def __init__(self, harness, argv: list[str]) -> None:
        from stack.runtime.launch import GROUPS

        self.args, self.stderr, self.returncode = argv, None, None
        self.group = _parsed(argv).node
        self.nodes = GROUPS[self.group]
        self.harness = harness
        if "supervisor" in self.nodes:
            harness.gate = type(harness.gate)(harness.gate.config)
            harness.sup_core = type(harness.sup_core)(harness.gate, harness.robot, send_duration_s=0.5)
        for name in self.nodes:
            harness.start(name)

    def poll(self):
        return self.returncode

    def kill(self) -> None:
        for name in self.nodes:
            self.harness.kill(name)

    def reap(self) -> None:
        self.returncode = -9

    def send_signal(self, _sig) -> None:
        if self.returncode is None:
            self.kill()
            self.reap()

    def wait(self, _timeout=None):
        return self.returncode


def _drives_after(robot, t0: float) -> bool:
    """A non-zero command reached the robot after monotonic time t0."""
    with robot.lock:
        return any(t > t0 and (v or w) for t, v, w in robot.log)


@pytest.mark.parametrize("group", ["robot", "localization", "planner", "controller"])
def test_every_restartable_group_killed_twice_drives_again(bus, endpoint, fakes, group):
    """The launcher's own loop (`_wait` with a `GroupProcesses`) on a real bus, each group's process
    in-process fake nodes (fake robot, localizer, planner, policy): the group under test is killed twice;
    each time the robot stops (its input goes stale, or its supervisor is gone), the launcher restarts the
    group (the planner gets the destination again, the robot group the last pose) and commands reach the
    robot again."""
    import threading
    import time

    from stack.runtime.launch import GROUPS, _wait

    h = fakes.Harness(bus)
    for other in GROUPS:  # the other groups: not the launcher's children here
        if other != group:
            for name in GROUPS[other]:
                h.start(name)
    cfg = RunConfig(name="testbot", goal="COM2-204", bus=BusConfig(listen=(endpoint,)))
    procs: list[_NodeProc] = []

    def popen(argv, **_kw):
        procs.append(_NodeProc(h, argv))
        return procs[-1]

    groups = GroupProcesses(lambda name: child_argv(cfg, name, endpoint), RestartPolicy(initial_s=0.2, max_s=1.0),
                            popen=popen, echo=io.StringIO())
    groups.start([group])
    stop = threading.Event()
    loop = threading.Thread(target=_wait, args=(cfg, stop, bus, groups), daemon=True)
    loop.start()
    try:
        fakes.wait_until(lambda: _drives_after(h.robot, 0.0), 60.0, f"the robot to drive ({h.gate.state})")
        for kill in range(2):
            procs[-1].kill()
            fakes.wait_until(lambda: not h.robot.moving(), 60.0,
                             lambda k=kill: f"the robot to stop after kill {k + 1} of {group} ({h.gate.state})")
            t_stopped = time.monotonic()
            assert len(procs) == kill + 1 and groups.groups[group].restarts == kill  # not restarted yet
            procs[-1].reap()
            fakes.wait_until(lambda k=kill: groups.groups[group].restarts == k + 1, 60.0, f"a restart of {group}")
            fakes.wait_until(lambda t=t_stopped: _drives_after(h.robot, t), 60.0,
                             lambda k=kill: f"the robot to drive again after restart {k + 1} of {group} "
                                            f"({h.gate.state})")
    finally:
        stop.set()
        loop.join(10.0)
        h.close()
    assert len(procs) == 3 and [p.group for p in procs] == [group] * 3
    assert len(groups.groups[group].delays) == 2 and all(0.2 <= d <= 1.0 for d in groups.groups[group].delays)
    if group == "robot":  # no simulator here: the sim world would start at the last estimate
        assert all(_parsed(p.args).init_pose for p in procs[1:]), [p.args for p in procs]
