"""The privileged expert solves every task: SR 100 % over 20 seeded trials (headless)."""

import math

import numpy as np
import pytest

from sim.collect import evaluate_expert
from sim.metrics import completion_rate, success_rate


@pytest.mark.parametrize("task", ["pedestrian", "blindspot", "elevator", "loop", "corridor"])
def test_expert_sr_100_over_20_trials(task):
    results = evaluate_expert(task, 20, seed=1000, render=False)
    failed = [(r.seed, r.steps_done, r.n_steps, r.events) for r in results if not r.success]
    assert success_rate(results) == 1.0, failed
    assert completion_rate(results) == 1.0
    # nor a collision after a step has counted (the pedestrian expert's last block, until 2026-12-20)
    collided = [(r.seed, e) for r in results for e in r.events if e.split(":", 2)[1] == "collision"]
    assert not collided, collided
    assert all(
        r.n_steps >= {"pedestrian": 8, "blindspot": 5, "elevator": 4, "loop": 4, "corridor": 1}[task] for r in results
    )


def test_swerve_config_is_validated():
    from sim.errors import SimError
    from sim.expert import ExpertConfig

    with pytest.raises(SimError, match="swerve_full_m"):
        ExpertConfig(swerve_start_m=1.0, swerve_full_m=1.5)


def test_the_swerve_around_a_basket_starts_where_the_controller_can_see_it():
    """The demonstrated swerve must start where a basket is a few pixels wide in the 64 x 64 input
    (4.8 m out before 2026-12-17: 2.5 px), and be full before the basket leaves the view."""
    import math

    from controller.config import ModelConfig
    from sim.config import CameraConfig
    from sim.expert import ExpertConfig
    from sim.tasks.route import BASKET_RADIUS_M

    e, cam = ExpertConfig(), CameraConfig()
    f_px = ModelConfig().image_size / 2 / math.tan(math.radians(cam.hfov_deg) / 2)
    onset = e.swerve_start_m + e.lookahead_m - cam.x_m  # basket distance from the camera at the onset
    assert 2 * BASKET_RADIUS_M / onset * f_px >= 3.5
    # full offset while the basket is still in view (its top leaves the view at (z - 0.2) / tan(vfov / 2))
    leaves = (cam.z_m - 0.2) / math.tan(math.radians(cam.vfov_deg) / 2)
    assert e.swerve_full_m + e.lookahead_m - cam.x_m > leaves  # the camera is at the body's front


def _drive(task: str, seed: int, config):
    """One expert episode (headless, no noise): the env after it, the result, and per step (x, y, yaw,
    adversary (x, y) or None, adversary standing)."""
    from sim.collect import run_episode
    from sim.env import make_env
    from sim.expert import make_expert

    env = make_env(task, render=False)
    expert = make_expert(env, config)
    log = []
    step = env.step

    def logged(action):
        out = step(action)
        x, y, yaw, _ = env.session.pose()
        priv = env.task.privileged()
        log.append((x, y, yaw, priv.get("adversary"), priv.get("standing")))
        return out

    env.step = logged
    _, res, _ = run_episode(env, expert, seed=seed, record=False)
    return env, res, log


def _basket_separations(config, seeds):
    """Lateral robot-centre-to-basket-centre separation where the robot passes each basket (blindspot)."""
    seps = []
    for seed in seeds:
        env, res, log = _drive("blindspot", seed, config)
        assert res.success, (seed, res.events)
        p = [(r[0], r[1]) for r in log]
        for b in env.task.baskets:
            _, y = min(p, key=lambda q, b=b: abs(q[0] - b.x))
            seps.append(abs(y - b.y))
        env.close()
    return seps


def test_the_route_expert_passes_every_basket_with_a_margin_a_learner_can_hold():
    """Side by side, a basket counts as a collision below 0.58 m centre to centre (radius 0.13 + half the
    robot's width 0.25 + 0.20). The expert's line aims at basket_margin_m = 0.30 beyond that; pursuit lag
    (the first basket is 2 m ahead of the start) and the wall margin (baskets near the centreline) leave at
    least 0.12 m at every pass, a median of 0.20 m or more. The margin of 0.12 used until 2026-12-20
    passed baskets 2-9 cm beyond (lab/results/expert-margin/)."""
    import numpy as np

    from sim.expert import ExpertConfig

    collide, seeds = 0.13 + 0.25 + 0.2, range(10000, 10005)
    cfg = ExpertConfig()
    assert cfg.basket_margin_m == pytest.approx(0.30) and cfg.basket_wall_margin_m == pytest.approx(0.12)
    seps = np.array(_basket_separations(cfg, seeds))
    assert seps.size == 25
    assert seps.min() >= collide + 0.12, np.sort(seps)[:5]
    assert np.median(seps) >= collide + 0.20, np.median(seps)
    old = np.array(_basket_separations(ExpertConfig(basket_margin_m=0.12, basket_wall_margin_m=0.07), seeds))
    assert old.min() < collide + 0.12 and np.median(old) < collide + 0.20  # the test tells the two apart


def test_the_basket_line_is_clamped_on_the_side_with_more_room():
    """In a corridor too narrow for the full pass distance, the line stays on the side away from the
    basket (the wider one), clamped at the wall margin; it does not switch to the basket's near-wall side."""
    from types import SimpleNamespace

    from sim.config import SessionConfig
    from sim.expert import ExpertConfig, RouteExpert
    from sim.tasks.route import Basket

    e = RouteExpert(ExpertConfig())
    sc = SessionConfig()
    width = 2.0
    clear, limit = e.basket_line(sc, width)
    assert clear == pytest.approx(0.13 + 0.25 + 0.2 + 0.30) and limit == pytest.approx(1.0 - 0.25 - 0.05 - 0.12)
    for lateral in (0.05, -0.05, 0.2, -0.2):
        task = SimpleNamespace(session=SimpleNamespace(config=sc), baskets=[Basket("b", 0, 5.0, lateral, 5.0, lateral)])
        o = e._lateral(task, 0, 5.0, width)
        assert o * lateral < 0, (lateral, o)  # away from the basket
        assert abs(o) == pytest.approx(min(limit, clear - abs(lateral)))


def test_the_robot_side_rule_follows_the_robot_where_both_sides_have_room():
    """basket_side "robot": in a 2.5 m corridor a basket within 0.10 m of the centreline is passed on the
    robot's side of it (both sides then keep 0.58 + 0.15 m), kept until the robot is 5 cm on the other
    side; a basket farther out is passed away from it wherever the robot is."""
    from types import SimpleNamespace

    from sim.config import SessionConfig
    from sim.errors import SimError
    from sim.expert import ExpertConfig, RouteExpert
    from sim.tasks.route import Basket

    sc, width = SessionConfig(), 2.5

    def line(e, lateral, robot_lat, index=0):
        baskets = [Basket("x", 0, 0.0, 0.0, 0.0, 0.0)] * index + [Basket("b", 0, 5.0, lateral, 5.0, lateral)]
        task = SimpleNamespace(session=SimpleNamespace(config=sc), baskets=baskets)
        return e._lateral(task, 0, 5.0, width, robot_lat)

    away = RouteExpert(ExpertConfig())
    assert line(away, 0.05, 0.2) < 0  # the default: away from the basket, across it from the robot
    e = RouteExpert(ExpertConfig(basket_side="robot"))
    assert line(e, 0.05, 0.2) > 0.7 and line(e, -0.05, -0.2, index=1) < -0.7
    assert line(e, 0.2, 0.3, index=2) < 0  # on the left only 0.63 m: away
    assert line(e, -0.2, -0.3, index=3) > 0
    h = RouteExpert(ExpertConfig(basket_side="robot"))
    assert line(h, 0.02, 0.03) > 0  # 1 cm left of it: left
    assert line(h, 0.02, -0.01) > 0  # 3 cm right of it: kept
    assert line(h, 0.02, -0.04) < 0  # 6 cm right: it follows the robot
    h.reset()
    assert line(h, 0.02, 0.03) > 0
    assert line(h, 0.02, None) > 0  # outside the segment: the kept side
    with pytest.raises(SimError, match="basket_side"):
        ExpertConfig(basket_side="left")


def test_the_robot_side_expert_still_solves_blindspot():
    from sim.collect import run_episode
    from sim.env import make_env
    from sim.expert import ExpertConfig, make_expert

    env = make_env("blindspot", render=False)
    for seed in range(1000, 1004):
        expert = make_expert(env, ExpertConfig(basket_side="robot", seed=seed))
        _, res, _ = run_episode(env, expert, seed=seed, record=False)
        assert res.n_steps == 5 and res.success, (seed, res.events)
    env.close()


def test_the_pedestrian_expert_passes_the_standing_adversary_with_a_margin():
    """Beside the standing adversary (radius 0.25) a collision is below 0.70 m centre to centre. Until
    2026-12-20 (margin 0.14 and the drift back to the centre at once) the last block of about half the
    trials ended in a collision with the person standing beside the robot (after the block had counted)."""
    import math

    from sim.expert import ExpertConfig

    for seed in range(10000, 10005):
        env, res, log = _drive("pedestrian", seed, ExpertConfig())
        assert res.success, (seed, res.events)
        assert not [e for e in res.events if e.split(":", 2)[1] == "collision"], (seed, res.events)
        front = env.session.config.spot.length_m / 2
        for x, y, yaw, adv, standing in log:
            u = math.cos(yaw) * (adv[0] - x) + math.sin(yaw) * (adv[1] - y)
            lat = -math.sin(yaw) * (adv[0] - x) + math.cos(yaw) * (adv[1] - y)
            if standing and -front - 0.25 <= u <= front + 0.05:
                assert abs(lat) >= 0.70 + 0.06, (seed, x, y, adv, lat)  # 0.774 m at least over seeds 10000-10019
        env.close()


@pytest.mark.parametrize("field", ["basket_margin_m", "basket_wall_margin_m", "pedestrian_margin_m"])
def test_margin_config_is_validated(field):
    from sim.errors import SimError
    from sim.expert import ExpertConfig

    for bad in (-0.05, 1.5, float("nan")):
        with pytest.raises(SimError, match=field):
            ExpertConfig(**{field: bad})


def _expert_rides(expert_config, seeds, watch):
    """Drive the elevator expert with `expert_config` over `seeds` (each must succeed), calling
    `watch(seed, act, env)` before every step."""
    from sim.env import make_env
    from sim.expert import make_expert

    env = make_env("elevator", render=False)
    expert = make_expert(env, expert_config)
    try:
        for seed in seeds:
            env.reset(seed=seed)
            expert.reset()
            while True:
                act = expert.act(env)
                watch(seed, act, env)
                _, _, term, trunc, info = env.step(act)
                if term or trunc:
                    break
            assert info["result"].success, (seed, info["result"].events)
    finally:
        env.close()


@pytest.mark.parametrize("turn_at", [None, 0.15])
def test_the_elevator_expert_turns_round_in_the_cabin_always_to_the_left(turn_at):
    """The turn's direction must not hang on a heading deviation the camera cannot show: with the
    sign of the error it was a coin flip (42 left, 38 right over 80 episodes), averaged by a
    regressing learner into no turn at all. With cabin_turn_at_m (default 0.15) it drives on into the
    cabin first and turns within that of the centre; with None, as soon as the footprint is in."""
    from sim.expert import ExpertConfig

    first: dict[int, float] = {}
    depths = []

    def watch(seed, act, env):
        if seed not in first and env.task.privileged()["phase"] == "turn" and abs(act[1]) > 0.5:
            first[seed] = float(act[1])
            depths.append(env.session.pose()[0] - env.task.privileged()["cabin"][0])

    seeds = range(1000, 1008)
    _expert_rides(ExpertConfig(cabin_turn_at_m=turn_at), seeds, watch)
    assert sorted(first) == list(seeds) and all(t > 0 for t in first.values()), first
    if turn_at is None:  # just inside: the footprint's back (0.55 m behind its centre) at the doorway (x 1.0)
        assert all(0.3 < d < 0.46 for d in depths), depths
    else:
        assert all(d <= turn_at + 0.02 for d in depths), depths
    with pytest.raises(Exception, match="turn_round_left_rad"):
        ExpertConfig(turn_round_left_rad=2.0)
    with pytest.raises(Exception, match="cabin_turn_at_m"):
        ExpertConfig(cabin_turn_at_m=-0.1)


@pytest.mark.parametrize("creep_to", [None, 0.2])
def test_the_elevator_experts_turn_label_runs_on_from_the_entry_with_cabin_creep(creep_to):
    """With the turn as soon as the footprint is in (cabin_turn_at_m None): turning in place, the label
    steps from the entering speed to 0 at the switch into the turn and
    the footprint's far corner sweeps within 3 cm of the doorway (x = 1.0); with cabin_creep_to_m the
    first turn label keeps the entering speed law, the robot turns on its way in and the sweep keeps
    more than 4 cm from the doorway."""
    from sim.expert import ExpertConfig

    rides: dict[int, dict] = {}

    def watch(seed, act, env):
        r = rides.setdefault(seed, {"last_enter": None, "first_turn": None, "yaw0": None, "reach": -1.0})
        phase = env.task.privileged()["phase"]
        x, _, yaw, _ = env.session.pose()
        if phase == "enter":
            r["last_enter"] = float(act[0])
        elif phase == "turn":
            if r["first_turn"] is None:
                r["first_turn"], r["yaw0"] = float(act[0]), yaw
            elif abs(math.remainder(yaw - r["yaw0"], 2 * math.pi)) > 0.05:  # turning: the corners sweep
                spot = env.session.config.spot
                r["reach"] = max(r["reach"], x + abs(math.cos(yaw)) * spot.length_m / 2
                                 + abs(math.sin(yaw)) * spot.width_m / 2)

    _expert_rides(ExpertConfig(cabin_turn_at_m=None, cabin_creep_to_m=creep_to), range(1000, 1006), watch)
    steps = [r["last_enter"] - r["first_turn"] for r in rides.values()]
    reaches = [r["reach"] for r in rides.values()]
    if creep_to is None:
        assert all(s > 0.3 for s in steps) and all(0.97 < r < 1.0 for r in reaches), (steps, reaches)
    else:
        assert all(abs(s) < 0.05 for s in steps) and all(r < 0.96 for r in reaches), (steps, reaches)
    with pytest.raises(Exception, match="cabin_creep_to_m"):
        ExpertConfig(cabin_creep_to_m=0.9)


@pytest.mark.parametrize("wait", ["point", "doorway"])
def test_the_elevator_expert_waits_for_the_door_without_spinning_a_robot_off_the_axis(wait):
    """A learner that drives the expert's speed but not its small corrections (as the DAgger learners
    did) reaches the wait point 0.1-0.3 m off the axis. Pursuing the point, the expert then labels a
    spin in place (|yaw rate| 1, speed 0) until the door opens; heading for the doorway (door_wait
    "doorway") it labels a stop facing it (|yaw rate| <= 0.5). Either way it still rides when it drives itself."""
    from sim.env import make_env
    from sim.expert import ExpertConfig, make_expert

    cfg = ExpertConfig(door_wait=wait)
    env = make_env("elevator", render=False)
    expert = make_expert(env, cfg)
    spins, turns = 0, []
    try:
        for seed in range(1000, 1004):
            env.reset(seed=seed)
            expert.reset()
            for _ in range(3):  # a heading 3 degrees off, then held: the learner's drift
                env.step(np.array([0.0, 0.3]))
            while env.task.privileged()["door"] < 1.0:
                act = expert.act(env)
                spins += abs(act[1]) > 0.9 and act[0] < 0.11
                turns.append(abs(float(act[1])))
                _, _, term, trunc, _ = env.step(np.array([act[0], 0.0]))
                assert not (term or trunc)
    finally:
        env.close()
    if wait == "point":
        assert spins > 20, spins
    else:
        assert spins == 0 and max(turns) <= 0.5, (spins, max(turns))
    _expert_rides(cfg, range(1000, 1004), lambda seed, act, env: None)
    with pytest.raises(Exception, match="door_wait"):
        ExpertConfig(door_wait="pursue")


def _through_the_doorway(cfg, seeds, drift: float = 0.3):
    """Per seed: the robot's offset from the door's axis (m) and heading off it (deg) where its centre
    crosses the doorway, after a learner's drift on the way to the wait line (a heading `drift` rad/s
    for 3 steps, then the expert's speed without its steering), the expert driving from there."""
    import math

    from sim.env import make_env
    from sim.expert import make_expert

    env = make_env("elevator", render=False)
    expert = make_expert(env, cfg)
    out = []
    try:
        for seed in seeds:
            env.reset(seed=seed)
            expert.reset()
            for _ in range(3):
                env.step(np.array([0.0, drift]))
            while env.task.privileged()["door"] < 0.3:
                env.step(np.array([expert.act(env)[0], 0.0]))
            dx, cy = env.task.privileged()["door_x"], env.task.privileged()["cabin"][1]
            while True:
                _, _, term, trunc, info = env.step(expert.act(env))
                x, y, yaw, _ = env.session.pose()
                if x <= dx:
                    out.append((abs(y - cy), abs(math.degrees(wrap(math.pi - yaw)))))
                    break
                assert not (term or trunc), (seed, info["result"].events)
    finally:
        env.close()
    return out


def wrap(a):
    import math

    return (a + math.pi) % (2 * math.pi) - math.pi


def test_with_the_axis_lookahead_the_elevator_expert_enters_on_the_axis():
    """door_axis_lookahead_m: a robot that drifted off the door's axis on its way to the wait line goes
    through the doorway nearer the axis than when it pursues the cabin's point, and the expert still rides."""
    from sim.expert import ExpertConfig

    seeds = range(1000, 1004)
    near = _through_the_doorway(ExpertConfig(door_wait="doorway", door_axis_lookahead_m=1.0), seeds)
    far = _through_the_doorway(ExpertConfig(door_wait="doorway"), seeds)
    # over 6 seeds 1.0-8.2 cm against 3.1-23.5 cm (lab/results/ladder-elevator-axis/through_doorway.py; the
    # doorway leaves 0.3 m each side of a straight robot)
    assert all(a < 0.5 * b for (a, _), (b, _) in zip(near, far)) and max(o for o, _ in near) < 0.09, (near, far)
    _expert_rides(ExpertConfig(door_wait="doorway", door_axis_lookahead_m=1.0), range(1000, 1004),
                  lambda seed, act, env: None)
    with pytest.raises(Exception, match="door_axis_lookahead_m"):
        ExpertConfig(door_axis_lookahead_m=0.1)
