"""The planner node: pose estimates in, intentions out; the `goal` and `status` queryables.

The core holds the destination and the route. It plans when a goal is set (or
at the first pose after a goal arrived before any pose), then turns every pose
into the tracker's RouteStatus and an `Intention`, which also carries the
route's bearing a couple of metres ahead of the robot (`route_yaw`: the
controller turns round when a route starts behind it) and the goal's number
(`goal_id`). Cancelling publishes one last `arrived` intention with reason
`cancelled` and then nothing, so the controller stops driving. `status` adds
the supervisor's and the controller's behaviours' last states (`format_status`
is its text). On an authenticated bus a goal (or cancel) from a sender the access policy does not
allow (only an operator or the robot computer) is refused; `status` lists every refusal of the
planner and of the supervisor (`refused`) and whether the bus is authenticated (`bus`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

from core.modes import Mode
from core.protocols import RoutePlanner, Tracker
from stack.runtime import messages as m
from stack.runtime.access import AccessPolicy, AccessRefusedError, Refusals, refused_counters
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.busauth import Sender
from stack.runtime.nodes.common import NodeAdapter

log = logging.getLogger(__name__)


def _f(x: Any, default: float = 0.0) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return default
    return x


class PlannerCore:
    """Goal + route + tracker, without a bus.

    `planner` has `plan(origin, destination, heading=yaw) -> Route` (`core.protocols.RoutePlanner`);
    `make_tracker(route)` builds a RouteTracker (`core.protocols.Tracker`); `make_pose(x, y, yaw, level, sigma_m, stamp)` builds
    its PoseInput. `heading_lookahead_m`: `Intention.route_yaw` is the route's heading from the
    robot's progress to this far ahead (`Route.heading_between`; NaN for a route without it).
    """

    def __init__(self, planner: RoutePlanner, make_tracker: Callable[[Any], Tracker], make_pose: Callable[..., Any],
                 drops: DropCounter | None = None, heading_lookahead_m: float = 2.0) -> None:
        if not (isinstance(heading_lookahead_m, int | float) and math.isfinite(heading_lookahead_m)
                and heading_lookahead_m > 0):
            raise ValueError(f"PlannerCore heading_lookahead_m must be > 0, got {heading_lookahead_m!r}")
        self.heading_lookahead_m = float(heading_lookahead_m)
        self.planner, self.make_tracker, self.make_pose = planner, make_tracker, make_pose
        self.drops = drops or DropCounter("planner")
        self.destination: str | None = None
        self.route: Any = None
        self.tracker: Tracker | None = None
        self.pose: m.PoseEstimate | None = None
        self.last: m.Intention | None = None
        self.last_status: Any = None
        self.arrived = False
        self.intentions = 0
        self.mode_changes: list[tuple[float, str]] = []
        self.goals = 0
        """Goals set so far: the `goal_id` of the intentions."""
        self._cancelled = False

    # --------------------------------------------------------------- goal
    def set_goal(self, destination: str) -> dict:
        """Set the destination (a place name/ref or node id); plans now if a pose is known, else checks the
        place (`planner.resolve`, when the planner has one). A destination that cannot be resolved or
        planned to raises and leaves the current goal and route as they were (the robot drives on)."""
        if not isinstance(destination, str) or not destination.strip():
            raise ValueError(f"destination must be a place name, got {destination!r}")
        destination = destination.strip()
        route = None
        if self.pose is not None:
            route = self._route_to(destination)
        elif callable(getattr(self.planner, "resolve", None)):
            self.planner.resolve(destination)
        self.destination, self.arrived, self._cancelled = destination, False, False
        self.route, self.tracker = route, (self.make_tracker(route) if route is not None else None)
        self.goals += 1
        return self.goal_info()

    def cancel(self) -> dict:
        had = self.destination
        self.destination, self.route, self.tracker = None, None, None
        self._cancelled = True
        return {"ok": True, "cancelled": had}

    def _plan(self) -> None:
        if self.pose is None:
            return
        self.route = self._route_to(self.destination)
        self.tracker = self.make_tracker(self.route)

    def _route_to(self, destination: str) -> Any:
        """The route from the current pose to `destination` (raises when there is none); changes nothing."""
        p = self.pose
        route = self.planner.plan((p.x, p.y, p.level), destination, heading=p.yaw)
        log.info("planner: route to %s: %.1f m, %d maneuvers", destination,
                 _f(getattr(route, "length_m", math.nan)), len(getattr(route, "maneuvers", ())))
        return route

    def goal_info(self) -> dict:
        r = self.route
        info: dict[str, Any] = {"ok": True, "destination": self.destination, "planned": r is not None}
        if r is not None:
            info.update(length_m=_f(r.length_m), eta_s=_f(r.eta_s), maneuvers=[
                {"mode": Mode.parse(int(mv.mode)).label, "at_m": _f(mv.at_m), "node": int(mv.node)}
                for mv in getattr(r, "maneuvers", ())
            ])
        return info

    # --------------------------------------------------------------- pose
    def on_pose(self, msg: m.PoseEstimate) -> m.Intention | None:
        """The intention for this pose; None without a destination. A cancel yields one final intention."""
        self.pose = msg
        if self.destination is None:
            if self._cancelled:
                self._cancelled = False
                return self._emit(m.Intention(msg.stamp, 0, Mode.GO_FORWARD, arrived=True, reason="cancelled",
                                              goal_id=self.goals))
            return None
        if self.tracker is None:
            try:
                self._plan()
            except Exception as err:  # unknown or unreachable place: drop the goal, say why
                log.warning("planner: cannot plan to %s: %s", self.destination, err)
                self.destination = None
                self.drops.drop("plan", str(err))
                return None
        sigma = math.sqrt(max(msg.covariance[0], msg.covariance[4], 0.0)) if len(msg.covariance) >= 5 else 0.0
        st = self.tracker.update(self.make_pose(msg.x, msg.y, msg.yaw, msg.level, sigma, msg.stamp))
        self.last_status = st
        if getattr(st, "replanned", False) and getattr(self.tracker, "route", None) is not None:
            self.route = self.tracker.route
        edge = getattr(st, "edge", None) or (-1, -1)
        intention = m.Intention(
            msg.stamp, 0, Mode.parse(int(st.mode)), int(_f(st.last_node, -1)), int(_f(st.next_node, -1)),
            (int(_f(edge[0], -1)), int(_f(edge[1], -1))), _f(st.dist_to_maneuver_m, math.inf),
            Mode.parse(int(st.next_maneuver_mode)) if st.next_maneuver_mode is not None else Mode.GO_FORWARD,
            _f(st.dist_remaining_m), _f(st.eta_s), bool(st.arrived), bool(st.replanned), int(_f(st.replans)),
            _f(st.off_route_m), str(st.reason or ""), self._route_yaw(st), self.goals,
        )
        if intention.arrived and not self.arrived:
            log.info("planner: arrived at %s", self.destination)
        self.arrived = intention.arrived
        return self._emit(intention)

    def _route_yaw(self, st: Any) -> float:
        """The route's heading from the robot's progress `heading_lookahead_m` on (rad; NaN: unknown)."""
        route = getattr(self.tracker, "route", None)
        heading = getattr(route if route is not None else self.route, "heading_between", None)
        s = getattr(st, "progress_m", None)
        if not callable(heading) or not isinstance(s, int | float) or not math.isfinite(s):
            return math.nan
        h = heading(float(s), float(s) + self.heading_lookahead_m)
        return float(h) if isinstance(h, int | float) and math.isfinite(h) else math.nan

    def _emit(self, intention: m.Intention) -> m.Intention:
        if self.last is None or self.last.mode != intention.mode:
            self.mode_changes.append((intention.stamp, intention.mode.label))
        self.last = intention
        self.intentions += 1
        return intention

    def status(self) -> dict:
        it = self.last
        out: dict[str, Any] = {"destination": self.destination, "arrived": self.arrived, **self.goal_info()}
        if self.pose is not None:
            p = self.pose
            out["pose"] = {"x": p.x, "y": p.y, "yaw": p.yaw, "level": p.level, "confidence": p.confidence,
                           "lost": p.lost, "age_s": time.time() - p.stamp}
        if it is not None:
            out["intention"] = {"mode": it.mode.label, "next_node": it.next_node, "last_node": it.last_node,
                                "dist_to_maneuver_m": it.dist_to_maneuver_m, "dist_remaining_m": it.dist_remaining_m,
                                "eta_s": it.eta_s, "arrived": it.arrived, "replans": it.replans,
                                "off_route_m": it.off_route_m, "reason": it.reason,
                                "route_yaw": it.route_yaw if math.isfinite(it.route_yaw) else None}
        out["intentions_emitted"] = [label for _, label in self.mode_changes]
        out["goal_id"] = self.goals
        out["path"] = self.route_path()
        return out

    def route_path(self) -> list[list[float]]:
        """The current route's polyline as [[x, y, level], ...] (cm resolution; [] without a route or
        for a planner whose routes have no polyline): what the operator console draws."""
        poly = getattr(self.route, "polyline", None) if self.route is not None else None
        try:
            return [[round(float(x), 2), round(float(y), 2), float(lv)] for x, y, lv in (poly or ())]
        except (TypeError, ValueError):
            return []


class PlannerNode(NodeAdapter):
    """Subscribes pose, supervisor/state and controller/state; publishes intention; serves `goal`
    ({"place": P} / {"cancel": true}) and `status`.

    `status_extra()` (given by the launcher) adds fields to `status`; `policy` says who may set goals.
    """

    name = "planner"

    def __init__(self, bus: Bus, core: PlannerCore, status_extra: Callable[[], dict] | None = None,
                 policy: AccessPolicy | None = None) -> None:
        super().__init__(bus)
        self.core, self.status_extra = core, status_extra
        self.policy = policy or AccessPolicy()
        self.refusals = Refusals("planner")
        self.core.drops = self.drops
        self.supervisor_state: m.SupervisorState | None = None
        self.behavior_state: m.BehaviorState | None = None

    def start(self) -> PlannerNode:
        self.pub = self.bus.publisher(self.keys.intention)
        self.bus.subscribe(self.keys.pose, m.PoseEstimate, self._on_pose, drops=self.drops)
        self.bus.subscribe(self.keys.supervisor_state, m.SupervisorState, self._on_state, drops=self.drops)
        self.bus.subscribe(self.keys.controller_state, m.BehaviorState, self._on_behavior, drops=self.drops)
        self.bus.queryable(self.keys.goal, self._on_goal, with_sender=True)
        self.bus.queryable(self.keys.status, self._on_status)
        return self

    def _on_pose(self, msg: m.PoseEstimate) -> None:
        with self.lock:
            out = self.core.on_pose(msg)
        if out is not None:
            self.pub.put(out)

    def _on_state(self, msg: m.SupervisorState) -> None:
        self.supervisor_state = msg

    def _on_behavior(self, msg: m.BehaviorState) -> None:
        self.behavior_state = msg

    def _on_goal(self, request: dict, sender: Sender | None = None) -> dict:
        why = self.policy.goal_request(sender)
        if why is not None:
            self.refusals.refuse("cancel" if request.get("cancel") else "goal", sender, why)
            raise AccessRefusedError(why)
        with self.lock:
            if request.get("cancel"):
                return self.core.cancel()
            place = request.get("place")
            if not isinstance(place, str):
                return {"ok": False, "error": 'goal request must be {"place": NAME} or {"cancel": true}'}
            return self.core.set_goal(place)

    def _on_status(self, _request: dict) -> dict:
        with self.lock:
            out = {"ok": True, "robot": self.keys.robot, "route": self.core.status()}
        s = self.supervisor_state
        if s is not None:
            out["supervisor"] = {"state": s.state, "reason": s.reason, "active_source": s.active_source,
                                 "velocity": s.velocity, "yaw_rate": s.yaw_rate, "counters": s.counters,
                                 "age_s": time.time() - s.stamp}
        b = self.behavior_state
        if b is not None:
            now = time.time()
            out["behavior"] = {"state": b.state, "reason": b.reason, "attempts": b.attempts, "age_s": now - b.stamp,
                               "events": [{"stamp": t, "age_s": now - t, "kind": k, "reason": r}
                                          for t, k, r in b.events]}
        refused = {**refused_counters(s.counters if s is not None else {}), **refused_counters(self.refusals.counters())}
        out["bus"] = {"authenticated": bool(getattr(self.bus, "authenticated", False))}
        out["refused"] = refused
        if self.status_extra is not None:
            out.update(self.status_extra())
        return out


def format_status(reply: dict) -> str:
    """The text of `decision-nav status` for a `status` reply: destination, intention, pose, supervisor,
    whether the bus is authenticated, what was refused (by kind, most first), and the controller's
    behaviours (state, reason, and every turn, recovery or give-up of the route)."""
    route = reply.get("route", {})
    lines = [f"robot {reply.get('robot')}: destination {route.get('destination') or '-'}"
             f"{' (arrived)' if route.get('arrived') else ''}"]
    it = route.get("intention")
    if it:
        lines.append(f"  intention {it['mode']}, {_f(it['dist_remaining_m']):.1f} m to go, next maneuver in "
                     f"{_f(it['dist_to_maneuver_m'], math.inf):.1f} m, replans {it['replans']}")
    pose = route.get("pose")
    if pose:
        lines.append(f"  pose x {pose['x']:.1f} y {pose['y']:.1f} level {pose['level']:g} "
                     f"confidence {pose['confidence']:.2f}")
    sup = reply.get("supervisor")
    if sup:
        lines.append(f"  supervisor {sup['state']}: {sup['reason']} (v {sup['velocity']:+.2f}, w {sup['yaw_rate']:+.2f})")
    bus = reply.get("bus")
    if bus is not None:
        lines.append("  bus: " + ("authenticated (logins, access control, signed commands)" if bus.get("authenticated")
                                  else "NOT authenticated (--no-bus-auth): anyone on the bus may command the robot"))
    refused = reply.get("refused") or {}
    if refused:
        lines.append(f"  refused ({sum(refused.values())}): " + ", ".join(
            f"{kind} x{n}" for kind, n in sorted(refused.items(), key=lambda kv: -kv[1])))
    beh = reply.get("behavior")
    if beh:
        lines.append(f"  behaviour {beh['state']}: {beh['reason']}")
        events = beh.get("events") or []
        if events:
            lines.append(f"  behaviours taken over ({len(events)}): " + ", ".join(
                f"{e['kind']} {_f(e['age_s']):.0f} s ago ({e['reason']})" for e in events))
    return "\n".join(lines)
