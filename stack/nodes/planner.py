"""The planner node: pose estimates in, intentions out; the `goal` and `status` queryables.

The core holds the destination and the route. It plans when a goal is set (or
at the first pose after a goal arrived before any pose), then turns every pose
into the tracker's RouteStatus and an `Intention`. Cancelling publishes one
last `arrived` intention with reason `cancelled` and then nothing, so the
controller stops driving.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

from stack import messages as m
from stack.bus import Bus, DropCounter
from stack.modes import Mode
from stack.nodes.common import NodeAdapter

log = logging.getLogger(__name__)


def _f(x: Any, default: float = 0.0) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return default
    return x


class PlannerCore:
    """Goal + route + tracker, without a bus.

    `planner` has `plan(origin, destination, heading=yaw) -> Route`; `make_tracker(route)`
    builds a RouteTracker; `make_pose(x, y, yaw, level, sigma_m, stamp)` builds
    its PoseInput. `status_extra()` (optional) adds fields to `status()`.
    """

    def __init__(self, planner: Any, make_tracker: Callable[[Any], Any], make_pose: Callable[..., Any],
                 drops: DropCounter | None = None) -> None:
        self.planner, self.make_tracker, self.make_pose = planner, make_tracker, make_pose
        self.drops = drops or DropCounter("planner")
        self.destination: str | None = None
        self.route: Any = None
        self.tracker: Any = None
        self.pose: m.PoseEstimate | None = None
        self.last: m.Intention | None = None
        self.last_status: Any = None
        self.arrived = False
        self.intentions = 0
        self.mode_changes: list[tuple[float, str]] = []
        self._cancelled = False

    # --------------------------------------------------------------- goal
    def set_goal(self, destination: str) -> dict:
        """Set the destination (a place name/ref or node id); plans now if a pose is known."""
        if not isinstance(destination, str) or not destination.strip():
            raise ValueError(f"destination must be a place name, got {destination!r}")
        self.destination, self.route, self.tracker, self.arrived = destination.strip(), None, None, False
        self._cancelled = False
        if self.pose is not None:
            try:
                self._plan()
            except Exception:
                self.destination = None
                raise
        return self.goal_info()

    def cancel(self) -> dict:
        had = self.destination
        self.destination, self.route, self.tracker = None, None, None
        self._cancelled = True
        return {"ok": True, "cancelled": had}

    def _plan(self) -> None:
        p = self.pose
        if p is None:
            return
        origin = (p.x, p.y, p.level)
        self.route = self.planner.plan(origin, self.destination, heading=p.yaw)
        self.tracker = self.make_tracker(self.route)
        log.info("planner: route to %s: %.1f m, %d maneuvers", self.destination,
                 _f(getattr(self.route, "length_m", math.nan)), len(getattr(self.route, "maneuvers", ())))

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
                return self._emit(m.Intention(msg.stamp, 0, Mode.GO_FORWARD, arrived=True, reason="cancelled"))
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
            _f(st.off_route_m), str(st.reason or ""),
        )
        if intention.arrived and not self.arrived:
            log.info("planner: arrived at %s", self.destination)
        self.arrived = intention.arrived
        return self._emit(intention)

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
                                "off_route_m": it.off_route_m, "reason": it.reason}
        out["intentions_emitted"] = [label for _, label in self.mode_changes]
        return out


class PlannerNode(NodeAdapter):
    """Subscribes pose; publishes intention; serves `goal` ({"place": P} / {"cancel": true}) and `status`.

    `status_extra()` (given by the launcher) adds e.g. the supervisor's last state to `status`.
    """

    name = "planner"

    def __init__(self, bus: Bus, core: PlannerCore, status_extra: Callable[[], dict] | None = None) -> None:
        super().__init__(bus)
        self.core, self.status_extra = core, status_extra
        self.core.drops = self.drops
        self.supervisor_state: m.SupervisorState | None = None

    def start(self) -> PlannerNode:
        self.pub = self.bus.publisher(self.keys.intention)
        self.bus.subscribe(self.keys.pose, m.PoseEstimate, self._on_pose, drops=self.drops)
        self.bus.subscribe(self.keys.supervisor_state, m.SupervisorState, self._on_state, drops=self.drops)
        self.bus.queryable(self.keys.goal, self._on_goal)
        self.bus.queryable(self.keys.status, self._on_status)
        return self

    def _on_pose(self, msg: m.PoseEstimate) -> None:
        with self.lock:
            out = self.core.on_pose(msg)
        if out is not None:
            self.pub.put(out)

    def _on_state(self, msg: m.SupervisorState) -> None:
        self.supervisor_state = msg

    def _on_goal(self, request: dict) -> dict:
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
        if self.status_extra is not None:
            out.update(self.status_extra())
        return out
