"""The route tracker: pose estimates in, the current intention and the route status out.

Per update it projects the pose onto the route near the previous progress (level-aware), advances
a latched state machine over the route's maneuvers (pending -> active -> done, with a hysteresis
band so jitter does not make the mode chatter), detects a missed turn or leaving the route and then
replans from the pose, and reports last/next node, current edge, distances and ETA.
"""

from __future__ import annotations

import bisect
import itertools
import logging
import math
from dataclasses import dataclass

from core.config import ConfigError
from core.modes import Mode
from maps import CampusMap, MapError, format_level
from planner.errors import PlanError
from planner.planner import Planner, PlannerConfig
from planner.route import Maneuver, Route

log = logging.getLogger(__name__)

_PENDING, _ACTIVE, _DONE = 0, 1, 2


@dataclass(frozen=True)
class TrackerConfig:
    """When intentions start and end, and when to replan (metres unless named otherwise).

    turn_lead_m: a turn intention starts this far before its junction; it is done once the robot is
    turn_exit_m past the junction (the last one of a merged turn, `Maneuver.end_m`) with its yaw
    within turn_done_deg of the outgoing direction, or turn_exit_max_m past it. hysteresis_m: an
    active intention falls back to go-forward only when the robot is this far back before the
    start. elevator_approach_m / elevator_exit_m: take-elevator
    from this far before the elevator until this far out of it on the target level.
    off_route_m: distance from the route that triggers a replan; missed_turn_m: overshoot past a
    junction that counts as a missed turn; both grow by sigma_k times the pose's sigma_m.
    replan_after: consecutive updates beyond a threshold before replanning. back_window_m /
    ahead_window_m: progress search window. arrive_m: arrival radius, which the pose's sigma widens
    by at most arrive_sigma_max_m (an uncertain estimate must not declare arrival far short of the
    goal: a fix that split the cloud once made the demo's stack arrive 4 m short). level_tol: level
    matching.
    """

    turn_lead_m: float = 4.0
    turn_exit_m: float = 1.5
    turn_exit_max_m: float = 6.0
    turn_done_deg: float = 30.0
    hysteresis_m: float = 1.0
    elevator_approach_m: float = 3.0
    elevator_exit_m: float = 2.0
    off_route_m: float = 4.0
    missed_turn_m: float = 3.0
    sigma_k: float = 1.0
    replan_after: int = 2
    replan: bool = True
    back_window_m: float = 6.0
    ahead_window_m: float = 12.0
    arrive_m: float = 1.0
    arrive_sigma_max_m: float = 1.0
    level_tol: float = 0.5

    def __post_init__(self) -> None:
        for name in ("turn_lead_m", "turn_exit_m", "turn_exit_max_m", "hysteresis_m", "elevator_approach_m",
                     "elevator_exit_m", "off_route_m", "missed_turn_m", "sigma_k", "back_window_m",
                     "ahead_window_m", "arrive_m", "arrive_sigma_max_m", "level_tol"):  # fmt: skip
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"TrackerConfig.{name} must be a number >= 0, got {value!r}")
        if self.turn_exit_max_m < self.turn_exit_m:
            raise ConfigError(
                f"TrackerConfig.turn_exit_max_m ({self.turn_exit_max_m}) must be >= turn_exit_m ({self.turn_exit_m})"
            )
        if not 0 < self.turn_done_deg <= 180:
            raise ConfigError(f"TrackerConfig.turn_done_deg must be in (0, 180], got {self.turn_done_deg!r}")
        if not (isinstance(self.replan_after, int) and self.replan_after >= 1):
            raise ConfigError(f"TrackerConfig.replan_after must be an int >= 1, got {self.replan_after!r}")


@dataclass(frozen=True, slots=True)
class PoseInput:
    """A pose estimate: x, y (m, map frame), yaw (rad, x east = 0, CCW; None if unknown),
    level (None if unknown), sigma_m (1-sigma position uncertainty), stamp (s)."""

    x: float
    y: float
    yaw: float | None
    level: float | None
    sigma_m: float = 0.0
    stamp: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.x) and math.isfinite(self.y)):
            raise ValueError(f"PoseInput.x and .y must be finite, got ({self.x!r}, {self.y!r})")
        if self.yaw is not None and not math.isfinite(self.yaw):
            raise ValueError(f"PoseInput.yaw must be finite or None, got {self.yaw!r}")
        if self.level is not None and not math.isfinite(self.level):
            raise ValueError(f"PoseInput.level must be finite or None, got {self.level!r}")
        if not (math.isfinite(self.sigma_m) and self.sigma_m >= 0):
            raise ValueError(f"PoseInput.sigma_m must be a finite number >= 0, got {self.sigma_m!r}")


@dataclass(frozen=True, slots=True)
class RouteStatus:
    """The tracker's answer to one pose.

    mode: the intention now. last_node / next_node: route nodes behind and ahead (None at the ends).
    edge: graph edge (u, v, key) being travelled. dist_to_maneuver_m / next_maneuver_mode: to the
    next turn or elevator not yet done (None when none is left). dist_remaining_m, eta_s: to the
    destination. arrived: latched once within arrive_m of it. replanned: this update replaced the
    route (reason says why); replans: how many times so far. off_route_m: distance from the route.
    progress_m: distance along the (current) route.
    """

    mode: Mode
    last_node: int | None
    next_node: int | None
    edge: tuple[int, int, int] | None
    dist_to_maneuver_m: float | None
    next_maneuver_mode: Mode | None
    dist_remaining_m: float
    eta_s: float
    arrived: bool
    replanned: bool
    replans: int
    off_route_m: float
    reason: str
    progress_m: float = 0.0
    stamp: float = 0.0

    def to_json(self) -> dict:
        """A JSON-ready dict (modes as labels)."""
        return {
            "mode": self.mode.label, "last_node": self.last_node, "next_node": self.next_node,
            "edge": list(self.edge) if self.edge else None,
            "dist_to_maneuver_m": None if self.dist_to_maneuver_m is None else round(self.dist_to_maneuver_m, 3),
            "next_maneuver_mode": self.next_maneuver_mode.label if self.next_maneuver_mode is not None else None,
            "dist_remaining_m": round(self.dist_remaining_m, 3), "eta_s": round(self.eta_s, 2),
            "arrived": self.arrived, "replanned": self.replanned, "replans": self.replans,
            "off_route_m": round(self.off_route_m, 3), "reason": self.reason,
            "progress_m": round(self.progress_m, 3), "stamp": self.stamp,
        }  # fmt: skip


class RouteTracker:
    """Tracks one route; `update(PoseInput) -> RouteStatus`. Replans with `planner` (made on demand)."""

    def __init__(self, campus_map: CampusMap, route: Route, config: TrackerConfig | None = None, *,
                 planner: Planner | None = None, planner_config: PlannerConfig | None = None) -> None:  # fmt: skip
        self.map = campus_map
        self.config = config or TrackerConfig()
        self._planner = planner
        self._planner_config = planner_config
        self.replans = 0
        self._cooldown = 0
        self._replan_error = ""
        self.set_route(route)

    @property
    def planner(self) -> Planner:
        """The planner used for replanning."""
        if self._planner is None:
            self._planner = Planner(self.map, self._planner_config)
        return self._planner

    def set_route(self, route: Route) -> None:
        """Start tracking `route` from its beginning (state reset, replan count kept)."""
        self.route = route
        tol = self.config.level_tol
        pl = route.polyline
        self._ax = [p[0] for p in pl[:-1]]
        self._ay = [p[1] for p in pl[:-1]]
        self._dx = [b[0] - a[0] for a, b in itertools.pairwise(pl)]
        self._dy = [b[1] - a[1] for a, b in itertools.pairwise(pl)]
        self._l2 = [dx * dx + dy * dy for dx, dy in zip(self._dx, self._dy)]
        self._s0 = route.cum_m[:-1]
        self._lo = [lo - tol for lo, _ in route.seg_levels]
        self._hi = [hi + tol for _, hi in route.seg_levels]
        self._man: list[Maneuver] = list(route.maneuvers)
        self._state = [_PENDING] * len(self._man)
        self._k = 0
        self._headings = []
        w = 3.0
        for m in self._man:
            h_in = route.heading_between(m.at_m - w, m.at_m)
            h_out = route.heading_between(m.end_m, m.end_m + w)
            self._headings.append((h_in, h_out))
        self._s = 0.0
        self._seg = 0
        self._first = True
        self._arrived = False
        self._off_count = 0
        self._missed_count = 0

    # -- projection --------------------------------------------------------------------------------
    def _project(self, x: float, y: float, level: float | None, lo_i: int, hi_i: int):
        best = None
        s_now = self._s
        ax, ay, dx, dy, l2, s0, los, his = (
            self._ax,
            self._ay,
            self._dx,
            self._dy,
            self._l2,
            self._s0,
            self._lo,
            self._hi,
        )
        for i in range(lo_i, hi_i):
            if level is not None and not (los[i] <= level <= his[i]):
                continue
            px, py = x - ax[i], y - ay[i]
            L2 = l2[i]
            t = 0.0 if L2 <= 1e-12 else (px * dx[i] + py * dy[i]) / L2
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ex, ey = px - t * dx[i], py - t * dy[i]
            dist = math.sqrt(ex * ex + ey * ey)
            s = s0[i] + t * math.sqrt(L2)
            score = dist + 0.05 * abs(s - s_now)
            if best is None or score < best[0]:
                best = (score, dist, s, i, t)
        return best

    def _locate(self, p: PoseInput):
        n = len(self._s0)
        if self._first:
            best = self._project(p.x, p.y, p.level, 0, n)
        else:
            cfg = self.config
            lo_i = max(bisect.bisect_right(self._s0, self._s - cfg.back_window_m) - 1, 0)
            hi_i = min(bisect.bisect_right(self._s0, self._s + cfg.ahead_window_m + p.sigma_m), n)
            best = self._project(p.x, p.y, p.level, lo_i, hi_i)
            if best is None or best[1] > cfg.off_route_m + cfg.sigma_k * p.sigma_m:
                wide = self._project(p.x, p.y, p.level, 0, n)
                if wide is not None and (best is None or wide[1] < best[1] - 1.0):
                    best = wide
        return best

    # -- update ------------------------------------------------------------------------------------
    def update(self, pose: PoseInput) -> RouteStatus:
        """Feed one pose estimate; returns the intention and route status for it."""
        status = self._step(pose, allow_replan=True)
        return status

    def _step(self, p: PoseInput, allow_replan: bool, reason: str = "", replanned: bool = False) -> RouteStatus:
        cfg = self.config
        sigma = max(float(p.sigma_m), 0.0)
        best = self._locate(p)
        if best is None:
            off = math.inf
        else:
            _, off, self._s, self._seg, _ = best
            self._first = False
        s = self._s
        if not self._arrived:
            self._advance(p, s)
        # missed turn / off route -> replan (rate-limited after a failed replan)
        if allow_replan and cfg.replan and not self._arrived:
            why = self._check_replan(p, s, off, sigma)
            if self._cooldown > 0:
                self._cooldown -= 1
                if why and self._replan_error:
                    reason = f"{why}; replan failed: {self._replan_error}"
            elif why:
                return self._replan(p, why)
        reach = cfg.arrive_m + min(cfg.sigma_k * sigma, cfg.arrive_sigma_max_m)
        if not self._arrived and s >= self.route.length_m - reach and off <= reach + 0.5:
            self._arrived = True
            reason = reason or "arrived"
        return self._status(p, s, off, reason, replanned)

    def _advance(self, p: PoseInput, s: float) -> None:
        cfg = self.config
        sigma_lead = cfg.sigma_k * max(p.sigma_m, 0.0)
        while self._k < len(self._man):
            k = self._k
            m = self._man[k]
            st = self._state[k]
            if m.mode == Mode.TAKE_ELEVATOR:
                start = m.at_m - cfg.elevator_approach_m - sigma_lead
                on_target = p.level is None or abs(p.level - m.to_level) <= cfg.level_tol
                done = on_target and s >= m.end_m + cfg.elevator_exit_m
            else:
                start = m.at_m - cfg.turn_lead_m - sigma_lead
                past = s - m.end_m  # a merged turn ends at its last junction (end_m == at_m otherwise)
                if p.yaw is None:
                    done = past >= cfg.turn_exit_m + 1.0
                else:
                    h_out = self._headings[k][1]
                    aligned = h_out is None or abs(_wrap(p.yaw - h_out)) <= math.radians(cfg.turn_done_deg)
                    done = (past >= cfg.turn_exit_m and aligned) or past >= cfg.turn_exit_max_m
            if st == _PENDING and s >= start:
                st = _ACTIVE
            elif st == _ACTIVE and s < start - cfg.hysteresis_m:
                st = _PENDING
            if st == _ACTIVE and done:
                st = _DONE
            self._state[k] = st
            if st == _DONE:
                self._k += 1
                continue
            break

    def _check_replan(self, p: PoseInput, s: float, off: float, sigma: float) -> str:
        cfg = self.config
        k = self._k
        if k < len(self._man) and self._man[k].mode != Mode.TAKE_ELEVATOR and self._state[k] == _ACTIVE:
            m = self._man[k]
            h_in = self._headings[k][0]
            jx, jy = self.route.point_at(m.at_m)
            over = 0.0 if h_in is None else (p.x - jx) * math.cos(h_in) + (p.y - jy) * math.sin(h_in)
            if (
                abs(s - m.at_m) <= cfg.missed_turn_m
                and off > cfg.missed_turn_m + cfg.sigma_k * sigma
                and (over > 0.7 * cfg.missed_turn_m)
            ):
                self._missed_count += 1
                if self._missed_count >= cfg.replan_after:
                    return f"missed {m.mode.label} at node {m.node}: {over:.1f} m past the junction"
                return ""
        self._missed_count = 0
        if off > cfg.off_route_m + cfg.sigma_k * sigma:
            self._off_count += 1
            if self._off_count >= cfg.replan_after:
                where = "" if math.isfinite(off) else " (no route segment on this level)"
                return f"off route by {off:.1f} m{where}"
        else:
            self._off_count = 0
        return ""

    def _replan(self, p: PoseInput, why: str) -> RouteStatus:
        if p.level is None:
            origin: tuple = (p.x, p.y)
        else:  # the map level nearest to the estimate (an estimate may sit between levels)
            origin = (p.x, p.y, min(self.map.levels, key=lambda lv: abs(lv - p.level)))
        try:
            new = self.planner.plan(origin, self.route.destination, avoid_stairs=self.route.avoid_stairs,
                                    heading=p.yaw)  # fmt: skip
        except (PlanError, MapError) as err:
            self._cooldown = 5
            self._replan_error = str(err)
            log.warning("replan failed: %s", err)
            return self._step(p, allow_replan=False, reason=f"{why}; replan failed: {err}")
        self.replans += 1
        self._replan_error = ""
        log.info("replanned (%s): %.1f m, %d maneuvers", why, new.length_m, len(new.maneuvers))
        self.set_route(new)
        return self._step(p, allow_replan=False, reason=f"replanned: {why}", replanned=True)

    def _status(self, p: PoseInput, s: float, off: float, reason: str, replanned: bool) -> RouteStatus:
        route = self.route
        k = self._k
        mode = Mode.GO_FORWARD
        nxt_m = nxt_mode = None
        if k < len(self._man) and not self._arrived:
            m = self._man[k]
            if self._state[k] == _ACTIVE:
                mode = m.mode
            nxt_m = max(0.0, m.at_m - s)
            nxt_mode = m.mode
            if not reason:
                reason = f"{m.mode.label} at node {m.node} (level {format_level(m.level)}) in {nxt_m:.1f} m"
        nm = route.node_m
        i = bisect.bisect_right(nm, s + 1e-9) - 1
        last_node = route.nodes[i] if i >= 0 else None
        next_node = route.nodes[i + 1] if i + 1 < len(route.nodes) else None
        seg = min(self._seg, len(route.seg_edge) - 1)
        edge = route.seg_edge[seg] if route.seg_edge else None
        cs, cm = route.cum_s, route.cum_m
        span = cm[seg + 1] - cm[seg]
        t = 0.0 if span <= 1e-12 else min(max((s - cm[seg]) / span, 0.0), 1.0)
        eta = max(cs[-1] - (cs[seg] + t * (cs[seg + 1] - cs[seg])), 0.0)
        remaining = max(route.length_m - s, 0.0)
        if self._arrived:
            eta, remaining = 0.0, 0.0
            reason = reason or "arrived"
        return RouteStatus(mode, last_node, next_node, edge, nxt_m, nxt_mode, remaining, eta, self._arrived,
                           replanned, self.replans, off, reason, s, p.stamp)  # fmt: skip


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))
