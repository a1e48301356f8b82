"""Privileged experts: careful operators that read the true state (hidden baskets, the adversary, the floor).

`make_expert(task_or_env)` returns one with `reset()`, `act(env) -> np.ndarray (2,)` (the clean label)
and `perturb(action, env)` (noise injection for recovery data: bursts of steering/speed noise; the label
stays the clean action). HG-DAgger-style takeover lives in `sim.collect.run_episode`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

import numpy as np

from sim.errors import SimError
from sim.spot import wrap_angle


@dataclass
class ExpertConfig:
    """Driving style and noise injection of an expert."""

    cruise_mps: float = 0.7
    turn_mps: float = 0.45  # near junctions
    lookahead_m: float = 1.2
    heading_gain: float = 2.0
    # where the swerve around a basket ramps in: the pursuit target's distance before the basket at
    # which the offset starts, and where it is full (the robot itself is lookahead_m further back).
    # Until 2026-12-17 3.6 and 1.6: the swerve began 4.8 m out, where a 26 cm basket is 2-3 px wide
    # in the controller's 64 x 64 input, so the cue of the demonstrated swerve was barely visible.
    swerve_start_m: float = 2.0
    swerve_full_m: float = 0.6
    # How far beyond the collision distances the experts' lines keep (docs/sim.md, "Experts";
    # lab/results/expert-margin/). RouteExpert: its line passes a basket at basket radius + half the robot's
    # width + collision distance + basket_margin_m centre to centre (0.88 m; 0.70 m until 2026-12-20,
    # basket_margin_m 0.12, which left 2-9 cm at the pass), but keeps basket_wall_margin_m beyond the wall
    # collision distance (0.07 until 2026-12-20), which binds for baskets within 5 cm of the centreline of a
    # 2.5 m corridor. PedestrianExpert: it aims at adversary radius + half width + collision distance +
    # pedestrian_margin_m beside the adversary (0.14 until 2026-12-20).
    basket_margin_m: float = 0.30
    basket_wall_margin_m: float = 0.12
    # RouteExpert's side of a basket: "away", the side away from it (the side with more room; for a basket
    # near the centreline a sub-pixel offset the camera hardly shows decides it, and a robot already on
    # the other side is labelled across the basket's front); "robot", the side the robot is on relative
    # to the basket wherever that side's line passes at least 0.58 + basket_margin_m / 2 m centre to
    # centre (baskets within 0.10 m of the centreline of a 2.5 m corridor), else away; a choice is kept
    # until the robot is 5 cm on the other side of the basket.
    basket_side: str = "away"
    pedestrian_margin_m: float = 0.20
    # ElevatorExpert turning round in the cabin: with the heading error within this of +-pi it turns
    # left. Its direction was the sign of the error, set by a heading deviation of a few degrees that
    # the camera cannot show: 42 left and 38 right turns in 80 episodes, which a regressing learner
    # averages to no turn (it stood facing the back wall; lab notebook, section 16).
    turn_round_left_rad: float = 0.5
    # ElevatorExpert: a number, it drives on until its centre is within that of the cabin's centre,
    # then turns round (0.15: the turning footprint's corners, 0.60 m from its centre, keep 0.25 m from
    # the doorway); None, it turns as soon as the footprint is inside, where they reach the doorway
    # (it gets away by coasting; 6 of 20 learners swept out). Unmirrored (controller flip_modes), 11 of
    # the 12 learners that entered finished with 0.15 (lab notebook, sections 23 and 25).
    cabin_turn_at_m: float | None = 0.15
    # ElevatorExpert: None, its turn round is a turn in place (v = 0 from the moment the footprint is in:
    # a step from the entering speed at a switch the camera does not show, which a regressing learner
    # smooths into braking early, then turns in the doorway); a number, through the first quarter of the
    # turn it keeps the entering speed law (0.8 x its depth ahead of the cabin's centre) until its centre
    # is within that of the centre, so the label runs on continuously from the entry into the turn.
    # With 0.2 the rung fell from 65 to 35 % SR: nobody swept out, but 8 of 20 learners drove on to the
    # back wall without turning, the turn no longer starting at a stop they could see (lab notebook,
    # section 18).
    cabin_creep_to_m: float | None = None
    # ElevatorExpert waiting for the door at the wait line 1.35 m before it: "point", it pursues the
    # point on the axis there to within 8 cm, so a robot 0.1-0.3 m off the axis (a learner's drift, a
    # noise burst) sees the point swing to its side as it closes in and gets labels that spin it in
    # place at 1 rad/s until the door opens; learners trained on them (one DAgger round) repeat that
    # 2 m before the door and turn away from it (lab notebook, section 21). "doorway": it heads for
    # the doorway's centre (yaw rate at most 0.5 rad/s) and slows to a stop at the line (0.8 x its
    # distance to it, at most 0.3 m/s, backing up at up to 0.1 m/s when past it).
    door_wait: str = "point"
    # ElevatorExpert: None, entering it pursues a point 0.5 m beyond the cabin's centre, so that a robot
    # waiting beside the axis goes through the doorway beside it and at an angle; a number L, it
    # pursues the point on the door's axis L ahead of its own projection there (until that point is the
    # cabin's), converging on the axis before the doorway, and waiting under door_wait "doorway" heads
    # for that point rather than the doorway's centre. With 1.0 the elevator rung fell from 75 to 65 %, the
    # same 5 learners of 20 touching the frame (lab notebook, section 33).
    door_axis_lookahead_m: float | None = None
    noise_rate_per_s: float = 0.0  # expected perturbation bursts per second (0: none)
    noise_duration_s: tuple[float, float] = (0.4, 1.2)
    noise_yaw_rate: float = 0.6  # rad/s, std of a burst's yaw-rate offset
    noise_velocity: float = 0.15  # m/s, std of a burst's velocity offset
    # the task phases in which bursts start (empty: all); a task lists its own in `Task.PHASES`
    # (the elevator's "enter" perturbs only the approach: noise in the cabin pushes the robot out of it)
    noise_phases: tuple[str, ...] = ()
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("cruise_mps", "turn_mps", "lookahead_m", "heading_gain"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0):
                raise SimError(f"expert.{name} = {v!r}: must be > 0")
        for name in ("basket_margin_m", "basket_wall_margin_m", "pedestrian_margin_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 <= v <= 1.0):
                raise SimError(f"expert.{name} = {v!r}: must be in [0, 1] (m beyond the collision distance)")
        if self.cabin_turn_at_m is not None and not (
                isinstance(self.cabin_turn_at_m, (int, float)) and 0 <= self.cabin_turn_at_m <= 0.5):
            raise SimError(f"expert.cabin_turn_at_m = {self.cabin_turn_at_m!r}: must be in [0, 0.5] (m from the cabin's centre)")
        if self.cabin_creep_to_m is not None and not (
                isinstance(self.cabin_creep_to_m, (int, float)) and 0 <= self.cabin_creep_to_m <= 0.5):
            raise SimError(f"expert.cabin_creep_to_m = {self.cabin_creep_to_m!r}: must be in [0, 0.5] (m from the cabin's centre)")
        if self.door_axis_lookahead_m is not None and not (
                isinstance(self.door_axis_lookahead_m, (int, float)) and 0.3 <= self.door_axis_lookahead_m <= 3.0):
            raise SimError(f"expert.door_axis_lookahead_m = {self.door_axis_lookahead_m!r}: must be in [0.3, 3] "
                           "(m ahead on the door's axis) or null")
        if self.basket_side not in ("away", "robot"):
            raise SimError(f"expert.basket_side = {self.basket_side!r}: expected away or robot")
        if self.door_wait not in ("point", "doorway"):
            raise SimError(f"expert.door_wait = {self.door_wait!r}: expected point or doorway")
        if not (isinstance(self.turn_round_left_rad, (int, float)) and 0 <= self.turn_round_left_rad <= math.pi / 2):
            raise SimError(f"expert.turn_round_left_rad = {self.turn_round_left_rad!r}: must be in [0, pi/2] "
                           "(rad from a half turn within which the cabin turn goes left)")
        if not (math.isfinite(self.noise_rate_per_s) and self.noise_rate_per_s >= 0):
            raise SimError(f"expert.noise_rate_per_s = {self.noise_rate_per_s!r}: must be a finite number >= 0")
        if not 0 < self.swerve_full_m < self.swerve_start_m:
            raise SimError(
                f"expert.swerve_start_m = {self.swerve_start_m!r}, swerve_full_m = {self.swerve_full_m!r}: "
                "need 0 < swerve_full_m < swerve_start_m"
            )
        lo, hi = self.noise_duration_s
        if not 0 < lo <= hi:
            raise SimError(f"expert.noise_duration_s = {self.noise_duration_s!r}: need 0 < lo <= hi")
        from sim.tasks import TASKS

        known = {p: name for name, t in TASKS.items() for p in t.PHASES}
        bad = [p for p in self.noise_phases if p not in known]
        if bad:
            raise SimError(f"expert.noise_phases = {self.noise_phases!r}: unknown {bad}; the tasks' phases are "
                           + ", ".join(f"{p} ({t})" for p, t in known.items()))


def expert_config(overrides: dict | None = None, **fields) -> ExpertConfig:
    """An ExpertConfig from user `overrides` (its field names) and `fields`; an unknown name is a SimError
    that lists the valid ones."""
    overrides = dict(overrides or {})
    valid = {f.name for f in dataclasses.fields(ExpertConfig)} - set(PER_EPISODE)
    bad = sorted(set(overrides) - valid)
    if bad:
        raise SimError(f"expert overrides {bad}: unknown; valid: {', '.join(sorted(valid))}")
    return ExpertConfig(**overrides, **fields)


PER_EPISODE = ("noise_rate_per_s", "noise_phases", "seed")  # set per collection item or episode


def driving_style(cfg: ExpertConfig) -> dict:
    """The fields of `cfg` that shape an expert's labels (all but the noise rate, its phases and the seed),
    JSON-ready: what a dataset records so that data from another expert is not taken for its own."""
    style = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name not in PER_EPISODE}
    return json.loads(json.dumps(style))


class Expert:
    """Base expert: pursuit helpers and noise injection."""

    def __init__(self, config: ExpertConfig | None = None) -> None:
        self.config = config or ExpertConfig()
        self.rng = np.random.default_rng(self.config.seed)
        self._burst_left = 0.0
        self._burst = np.zeros(2)

    def reset(self) -> None:
        self._burst_left = 0.0
        self._burst = np.zeros(2)

    def act(self, env) -> np.ndarray:
        raise NotImplementedError

    def perturb(self, action: np.ndarray, env) -> np.ndarray:
        """The action to execute: `action` plus a noise burst when one is active (noise injection)."""
        c = self.config
        dt = env.dt
        if (self._burst_left <= 0 and c.noise_rate_per_s > 0 and self.rng.random() < c.noise_rate_per_s * dt
                and self.noise_allowed(env)):
            self._burst_left = float(self.rng.uniform(*c.noise_duration_s))
            self._burst = np.array([self.rng.normal(0, c.noise_velocity), self.rng.normal(0, c.noise_yaw_rate)])
        if self._burst_left > 0:
            self._burst_left -= dt
            return np.asarray(action, float) + self._burst
        return np.asarray(action, float)

    def noise_allowed(self, env) -> bool:
        """Whether a burst may start now: in every state, or in the task phases of `noise_phases`."""
        if not self.config.noise_phases:
            return True
        phase = env.task.privileged().get("phase")
        return phase in self.config.noise_phases

    @property
    def perturbing(self) -> bool:
        return self._burst_left > 0

    def pursue(self, pose, target, v_des: float, w_max: float = 1.0) -> np.ndarray:
        """Drive toward a point: turn toward it, slow down (to a stop) when badly misaligned."""
        alpha = bearing(pose, target)
        w = float(np.clip(self.config.heading_gain * alpha, -w_max, w_max))
        v = v_des * max(0.0, math.cos(alpha)) ** 2 if abs(alpha) < 1.0 else 0.0
        return np.array([v, w])


def bearing(pose, target) -> float:
    """The angle (rad, left +, wrapped to [-pi, pi)) from the heading of pose (x, y, yaw) to the point target."""
    x, y, yaw = pose[:3]
    return wrap_angle(math.atan2(target[1] - y, target[0] - x) - yaw)


def predicted_clearance(env, action, horizon_s: float = 0.4) -> tuple[float, float]:
    """(object, wall) clearance of the footprint after `horizon_s` at a constant command."""
    import shapely

    from sim.geometry import footprint, rect_point_distance

    s = env.session
    c = s.config.spot
    x, y, yaw, level = s.pose()
    v, w = float(action[0]), float(action[1])
    mid = yaw + 0.5 * w * horizon_s
    x2, y2, yaw2 = x + v * horizon_s * math.cos(mid), y + v * horizon_s * math.sin(mid), yaw + w * horizon_s
    foot = footprint(x2, y2, yaw2, c.length_m, c.width_m)
    wall = float(shapely.distance(s._areas[level][2], foot))
    objs = [o for o in s.objects.values() if o[4] and o[2] == level]
    obj = np.inf
    if objs:
        a = np.array([o[:4] for o in objs], float)
        obj = float(np.min(rect_point_distance(x2, y2, yaw2, c.length_m, c.width_m, a[:, 0], a[:, 1]) - a[:, 3]))
    return obj, wall


def turn_in_place(env, w: float) -> np.ndarray:
    """Turn in place unless the footprint's corners would swing into a wall or an object; then turn on a
    short arc forward or backward instead (the first that keeps the margins; else the best of them)."""
    cfg = env.session.config
    need_obj, need_wall = cfg.collision_distance_m + 0.03, cfg.wall_collision_distance_m + 0.03

    def margin(a):
        o, wall = predicted_clearance(env, a)
        return min(o - need_obj, wall - need_wall)

    candidates = [np.array(c) for c in ((0.0, w), (0.15, w), (0.25, w / 2), (-0.15, w), (0.2, 0.0), (-0.15, 0.0))]
    for c in candidates:
        if margin(c) > 0:
            return c
    return max(candidates, key=margin)


class RouteExpert(Expert):
    """For blindspot, loop, corridor and campus: follow the route, swerve around baskets it knows are there."""

    def __init__(self, config: ExpertConfig | None = None) -> None:
        super().__init__(config)
        self._sides: dict[int, float] = {}  # basket index -> the side chosen under basket_side "robot"

    def reset(self) -> None:
        super().reset()
        self._sides = {}

    def act(self, env) -> np.ndarray:
        task, s = env.task, env.session
        pose = s.pose()
        x, y = pose[0], pose[1]
        k = task.k
        along, _ = task.local(x, y, k)
        w = task.width
        # the nearest of the current and the next segment (clamped projections) gives the arc position
        seg, pos = k, along
        if k < len(task.dirs) - 1:
            s2, lat2 = task.local(x, y, k + 1)
            _, lat1 = task.local(x, y, k)
            d1 = math.hypot(max(along - task.lens[k], 0.0), lat1)
            d2 = math.hypot(min(s2, 0.0), lat2)
            if d2 < d1:
                seg, pos = k + 1, s2
        target_s = max(pos, 0.0) + self.config.lookahead_m
        if seg < len(task.dirs) - 1 and target_s > task.lens[seg]:
            extra = target_s - task.lens[seg]
            d = task.dirs[seg + 1]
            p = task.pts[seg + 1] + d * extra + _normal(d) * self._lateral(task, seg + 1, extra, w, None)
        else:
            p = (
                task.pts[seg]
                + task.dirs[seg] * target_s
                + _normal(task.dirs[seg]) * self._lateral(task, seg, target_s, w, task.local(x, y, seg)[1])
            )
        near_turn = k < len(task.dirs) - 1 and task.lens[k] - along < 2.5
        just_turned = k > 0 and along < w / 2 + 0.8
        v = self.config.turn_mps if (near_turn or just_turned) else self.config.cruise_mps
        if any(b.seg == k and -3.5 < b.along - along < 1.5 for b in task.baskets):
            v = min(v, 0.55)
        return self.pursue(pose, p, v)

    def _lateral(self, task, k: int, s: float, width: float, robot_lat: float | None = None) -> float:
        """The lateral offset of the expert's line at along-position s of segment k (swerves around baskets).

        The line passes a basket at the `basket_line` distance, centre to centre, on the side `_side`
        picks (`basket_side`; robot_lat: the robot's lateral offset in segment k, None when it is not in
        it); where the walls' limit (`basket_wall_margin_m`) clamps it, clamped on that side."""
        cfg = self.config
        best, weight = 0.0, 0.0
        clear, limit = self.basket_line(task.session.config, width)
        for i, b in enumerate(task.baskets):
            if b.seg != k:
                continue
            side = self._side(i, b.lateral, robot_lat, clear, limit)
            o = float(np.clip(b.lateral + side * clear, -limit, limit))
            d = s - b.along
            if -cfg.swerve_full_m <= d <= 1.2:
                wgt = 1.0
            elif -cfg.swerve_start_m < d < -cfg.swerve_full_m:
                wgt = (d + cfg.swerve_start_m) / (cfg.swerve_start_m - cfg.swerve_full_m)
            elif 1.2 < d < 2.8:
                wgt = (2.8 - d) / 1.6
            else:
                wgt = 0.0
            if wgt > weight:
                best, weight = o, wgt
        return best * weight

    def _side(self, i: int, lateral: float, robot_lat: float | None, clear: float, limit: float) -> float:
        """+1 (left) or -1: the side of basket i (offset `lateral`) that the line passes on (`clear`,
        `limit`: `basket_line`'s)."""
        away = -1.0 if lateral >= 0 else 1.0
        if self.config.basket_side == "away":
            return away
        need = clear - self.config.basket_margin_m / 2  # a collision centre to centre + half the margin
        roomy = [sd for sd in (1.0, -1.0) if abs(float(np.clip(lateral + sd * clear, -limit, limit)) - lateral) >= need]
        if len(roomy) < 2:
            return roomy[0] if roomy else away
        side = self._sides.get(i)
        if robot_lat is not None:
            rel = robot_lat - lateral
            if side is None:
                side = 1.0 if rel > 0 else -1.0 if rel < 0 else away
            elif rel * side < -0.05:  # 5 cm on the other side: it follows the robot there
                side = -side
            self._sides[i] = side
        return away if side is None else side

    def basket_line(self, session_config, width: float) -> tuple[float, float]:
        """(clear, limit): the centre-to-centre lateral distance of the line past a basket (basket radius
        + half the robot's width + the collision distance + `basket_margin_m`), and the largest lateral
        offset of the line in a corridor of `width` (half the robot's width + the wall collision distance
        + `basket_wall_margin_m` from the wall). Until 2026-12-20: 0.70 m and width / 2 - 0.37 m."""
        from sim.tasks.route import BASKET_RADIUS_M

        cfg, half_w = self.config, session_config.spot.width_m / 2
        clear = BASKET_RADIUS_M + half_w + session_config.collision_distance_m + cfg.basket_margin_m
        limit = width / 2 - half_w - session_config.wall_collision_distance_m - cfg.basket_wall_margin_m
        return clear, limit


def _normal(d: np.ndarray) -> np.ndarray:
    return np.array([-d[1], d[0]])


class PedestrianExpert(Expert):
    """Sees the adversary and where it is heading; passes it on the side with more room, slowing when close.

    Near a wall it turns on a short arc instead of in place (the corners would swing into the wall)."""

    def __init__(self, config: ExpertConfig | None = None) -> None:
        super().__init__(config)
        self.side = 0.0

    def reset(self) -> None:
        super().reset()
        self.side = 0.0

    def act(self, env) -> np.ndarray:
        s = env.session
        priv = env.task.privileged()
        x, y, yaw, _ = s.pose()
        px, py, r = priv["adversary"]
        w = priv["width"]
        half_w = s.config.spot.width_m / 2
        front = s.config.spot.length_m / 2
        c, sn = math.cos(yaw), math.sin(yaw)
        u = c * (px - x) + sn * (py - y)
        lat = -sn * (px - x) + c * (py - y)
        # the footprint's clearance to keep from the adversary, and the centre-to-centre lateral of the line
        # beside it (0.34 m and 0.84 m until 2026-12-20). The gate of full speed below (a clearance of 0.3 m on
        # the current heading) stays: tied to `keep`, the robot turned in place against a wall in 3 of 40
        # pedestrian_fast trials and never passed.
        keep = s.config.collision_distance_m + self.config.pedestrian_margin_m
        clear = r + half_w + keep
        limit = w / 2 - half_w - 0.1
        room_left = w / 2 - (py + r)
        room_right = (py - r) + w / 2
        if u > front - 0.05:
            side = 1.0 if room_left >= room_right else -1.0
            if self.side != 0.0 and abs(room_left - room_right) < 0.3:
                side = self.side  # keep a decision unless the other side is clearly better
            self.side = side
            y_pass = float(np.clip(py + side * clear, -limit, limit))
            target = (max(px, x + 0.8), y_pass)
            if not priv["standing"]:
                return np.array([0.0, 0.0])  # freeze while the adversary walks: it routes around us
            gap = u - front - r
            clr = abs(lat) - half_w - r  # lateral clearance if we keep the current heading
            act = self.pursue((x, y, yaw), target, 1.0)
            if clr > 0.3 and (lat * side < 0 or abs(lat) > clear):
                act[0] = min(act[0], 0.55)
            elif gap > 0.5:
                act[0] = min(act[0], 0.2)
            else:
                act = turn_in_place(env, 0.8 * side)  # turn toward the free side
            return act
        # passing or passed: while the adversary is beside the footprint, out to the line beside it if short of
        # it (it stands), else hold the line where the drift back would close on it; then drift back to the
        # centre. (Until 2026-12-20 the drift back began at once: the last block of 9 of 20 trials ended in a
        # collision with the person still standing beside the robot, after the block had counted.)
        self.side = 0.0
        beside = u > -(front + r + keep)
        toward = (py - y) * (0.0 - y) > 0  # the drift to the centre would close on the adversary
        ahead = 1.5
        if beside and abs(lat) < clear and priv["standing"]:
            ty, ahead = py + math.copysign(clear, y - py), 0.8
        elif beside and toward:
            ty = y
        else:
            ty = y * 0.5
        target = (x + ahead, float(np.clip(ty, -limit, limit)))
        act = self.pursue((x, y, yaw), target, 0.4)
        return act


class ElevatorExpert(Expert):
    """Knows the floor and the door: waits, enters, turns to face the door, waits for the ride, exits."""

    def act(self, env) -> np.ndarray:
        s = env.session
        priv = env.task.privileged()
        x, y, yaw, level = s.pose()
        cx, cy, cyaw = priv["cabin"]
        dx = priv["door_x"]
        phase = priv["phase"]
        look = self.config.door_axis_lookahead_m
        if phase == "enter":
            if priv["door"] < 1.0:
                wait = (dx + 1.35, cy)
                if self.config.door_wait == "doorway":
                    # not `pursue`: the speed is signed (back to the line when past it) and keeps the cos^2
                    # slow-down when the doorway is more than 1 rad off, where pursue stops
                    alpha = bearing((x, y, yaw), (dx, cy) if look is None else (x - look, cy))
                    v = float(np.clip(0.8 * (x - wait[0]), -0.1, 0.3)) * max(0.0, math.cos(alpha)) ** 2
                    return np.array([v, float(np.clip(self.config.heading_gain * alpha, -0.5, 0.5))])
                if math.hypot(x - wait[0], y - wait[1]) > 0.08:
                    act = self.pursue((x, y, yaw), (wait[0] - 0.0, wait[1]), 0.3)
                    if abs(x - wait[0]) < 0.3:
                        act[0] = min(act[0], 0.1)
                    return act
                return np.array([0.0, float(np.clip(2.0 * wrap_angle(math.pi - yaw), -0.5, 0.5))])
            dist = x - cx
            target = (cx - 0.5, cy) if dist > 0.6 else (cx - 1.0, cy)
            if look is not None and x - look > cx - 0.5:
                target = (x - look, cy)
            act = self.pursue((x, y, yaw), target, float(np.clip(0.8 * dist, 0.08, 0.4)))
            return act
        if phase == "turn" and self.config.cabin_turn_at_m is not None:
            depth = (x - cx) * math.cos(cyaw) + (y - cy) * math.sin(cyaw)  # ahead of the centre, toward the door
            if depth > self.config.cabin_turn_at_m and abs(wrap_angle(cyaw - yaw)) > math.pi / 2:
                back = (cx - math.cos(cyaw), cy - math.sin(cyaw))  # on in, toward the back wall
                return self.pursue((x, y, yaw), back, float(np.clip(0.8 * depth, 0.08, 0.3)))
        if phase in ("turn", "wait_close") or (phase == "exit" and (priv["door"] < 1.0 or level != 2.0)):
            err = wrap_angle(cyaw - yaw)
            if abs(err) > math.pi - self.config.turn_round_left_rad:  # about a half turn: always to the left
                err = abs(err)
            v = 0.0
            creep_to = self.config.cabin_creep_to_m
            if phase == "turn" and creep_to is not None and abs(err) > math.pi / 2:
                depth = (x - cx) * math.cos(cyaw) + (y - cy) * math.sin(cyaw)  # ahead of the centre, toward the door
                if depth > creep_to:
                    v = float(np.clip(0.8 * depth, 0.0, 0.4))  # the entering law, on into the cabin while it turns
            return np.array([v, float(np.clip(2.0 * err, -1.0, 1.0))])
        return self.pursue((x, y, yaw), (dx + 3.0, cy), 0.5)


EXPERTS = {
    "blindspot": RouteExpert,
    "loop": RouteExpert,
    "corridor": RouteExpert,
    "campus": RouteExpert,
    "pedestrian": PedestrianExpert,
    "elevator": ElevatorExpert,
}


def make_expert(task_or_env, config: ExpertConfig | None = None) -> Expert:
    """The privileged expert of a task (a name or a NavEnv); the error lists the tasks that have one."""
    name = task_or_env if isinstance(task_or_env, str) else task_or_env.task_name
    try:
        cls = EXPERTS[name]
    except KeyError:
        raise SimError(f"no expert for task {name!r}; experts exist for: {', '.join(EXPERTS)}") from None
    return cls(config)
