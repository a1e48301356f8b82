"""The console's pure core: the page's state, built from bus messages (no bus, no threads, the caller's clock).

`ConsoleModel` takes each message the console subscribes to (`on_pose`, `on_truth`, `on_intention`,
`on_command`, `on_safe`, `on_supervisor`, `on_behavior`, `on_frame`) and the planner's `status` reply
(`on_status`: the destination, the route's polyline and maneuvers), and gives `snapshot(now)`: one
JSON-safe dict (no NaN or infinity: they become null) of everything the page shows. `version` grows
with every change, so an adapter sends a snapshot only when something changed. `wants_route(intention)`
says when the route it holds is not the planner's any more (a new goal, a replan): the adapter then
asks the planner's `status` once. The maneuvers are placed on the map by their graph node
(`node_xy(node) -> (x, y, level)`, from the map the console draws).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stack.runtime import messages as m

STALE_S = 1.0
"""Older than this (wall clock), a live value is shown as stale."""
MAX_EVENTS = 40


def finite(x: Any) -> float | None:
    """`x` as a float, or None when it is not a finite number (JSON has no NaN)."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def json_safe(obj: Any) -> Any:
    """`obj` with every non-finite float replaced by None (recursively), tuples as lists."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


def covariance_ellipse(cov: tuple[float, ...], k: float = 2.0) -> dict | None:
    """The `k`-sigma ellipse of the (x, y) block of a row-major 3x3 covariance: `{"a", "b", "angle"}`
    (semi-axes in metres, `a` >= `b`, `angle` of `a` from the x axis in rad); None when unusable."""
    if len(cov) < 5:
        return None
    sxx, sxy, syy = float(cov[0]), float(cov[1]), float(cov[4])
    if not all(math.isfinite(v) for v in (sxx, sxy, syy)) or sxx < 0 or syy < 0:
        return None
    mean, diff = (sxx + syy) / 2.0, math.hypot((sxx - syy) / 2.0, sxy)
    l1, l2 = mean + diff, max(mean - diff, 0.0)
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    return {"a": k * math.sqrt(l1), "b": k * math.sqrt(l2), "angle": angle}


@dataclass(frozen=True)
class Event:
    """One line of the page's event log: wall-clock stamp, kind (`mode`, `supervisor`, `behavior`, `goal`,
    `request`) and text."""

    stamp: float
    kind: str
    text: str


class ConsoleModel:
    """What the page shows, from the bus's messages (see the module docstring)."""

    def __init__(self, robot: str, node_xy: Callable[[int], tuple[float, float, float] | None] | None = None) -> None:
        self.robot = robot
        self.node_xy = node_xy or (lambda _node: None)
        self.version = 0
        self.pose: m.PoseEstimate | None = None
        self.truth: m.PoseEstimate | None = None
        self.intention: m.Intention | None = None
        self.command: m.Command | None = None
        self.safe: m.SafeCommand | None = None
        self.supervisor: m.SupervisorState | None = None
        self.behavior: m.BehaviorState | None = None
        self.frame: m.Frame | None = None
        self.frame_version = 0
        self.route: dict[str, Any] = {"destination": None, "planned": False, "path": [], "maneuvers": []}
        self.route_version = 0
        """Grows with every route fetched: the page is sent the (long) route only when it changed."""
        self.route_key: tuple[int, int] | None = None
        """(goal_id, replans) of the route held; the intention's pair differs when the planner has a new one."""
        self.events: deque[Event] = deque(maxlen=MAX_EVENTS)
        self._seen_behavior_events: set[tuple[float, str]] = set()

    def _changed(self) -> None:
        self.version += 1

    def log(self, stamp: float, kind: str, text: str) -> None:
        """Add a line to the event log."""
        self.events.append(Event(float(stamp), kind, text))
        self._changed()

    # ------------------------------------------------------------------ messages
    def on_pose(self, msg: m.PoseEstimate) -> None:
        if self.pose is not None and self.pose.level != msg.level:
            self.log(msg.stamp, "level", f"pose estimate on level {msg.level:g}")
        self.pose = msg
        self._changed()

    def on_truth(self, msg: m.PoseEstimate) -> None:
        self.truth = msg
        self._changed()

    def on_intention(self, msg: m.Intention) -> None:
        last = self.intention
        if last is None or last.mode != msg.mode or last.goal_id != msg.goal_id:
            self.log(msg.stamp, "mode", f"intention {msg.mode.label}")
        if msg.arrived and (last is None or not last.arrived or last.goal_id != msg.goal_id):
            self.log(msg.stamp, "goal", "cancelled" if msg.reason == "cancelled" else "arrived")
        self.intention = msg
        self._changed()

    def on_command(self, msg: m.Command) -> None:
        self.command = msg
        self._changed()

    def on_safe(self, msg: m.SafeCommand) -> None:
        self.safe = msg
        self._changed()

    def on_supervisor(self, msg: m.SupervisorState) -> None:
        last = self.supervisor
        if last is None or last.state != msg.state or (msg.state != "active" and last.reason != msg.reason):
            self.log(msg.stamp, "supervisor", f"supervisor {msg.state}" + (f": {msg.reason}" if msg.reason else ""))
        self.supervisor = msg
        self._changed()

    def on_behavior(self, msg: m.BehaviorState) -> None:
        for stamp, kind, reason in msg.events:
            if (stamp, kind) not in self._seen_behavior_events:
                self._seen_behavior_events.add((stamp, kind))
                self.log(stamp, "behavior", f"{kind}: {reason}" if reason else kind)
        self.behavior = msg
        self._changed()

    def on_frame(self, msg: m.Frame) -> None:
        self.frame = msg
        self.frame_version += 1

    # ------------------------------------------------------------------ route
    def wants_route(self) -> bool:
        """Whether the planner's route may differ from the one held: the last intention names another goal
        or replan count than the route was fetched for (or no route was fetched yet)."""
        it = self.intention
        if it is None:
            return self.route_key is None
        return self.route_key != (it.goal_id, it.replans)

    def on_status(self, reply: dict, stamp: float) -> None:
        """The planner's `status` reply: the destination, the route's polyline and its maneuvers (placed on
        the map by their node)."""
        route = reply.get("route") if isinstance(reply, dict) else None
        if not isinstance(route, dict):
            return
        maneuvers = []
        for mv in route.get("maneuvers") or ():
            if not isinstance(mv, dict):
                continue
            at = self.node_xy(int(mv.get("node", -1))) if isinstance(mv.get("node"), int) else None
            maneuvers.append({"mode": str(mv.get("mode", "")), "at_m": finite(mv.get("at_m")),
                              "x": at[0] if at else None, "y": at[1] if at else None, "level": at[2] if at else None})
        path = [[finite(p[0]), finite(p[1]), finite(p[2])] for p in route.get("path") or ()
                if isinstance(p, list | tuple) and len(p) >= 3]
        new = {"destination": route.get("destination"), "planned": bool(route.get("planned")),
               "length_m": finite(route.get("length_m")), "eta_s": finite(route.get("eta_s")),
               "path": [p for p in path if None not in p], "maneuvers": maneuvers}
        if new["destination"] != self.route.get("destination"):
            self.log(stamp, "goal", f"destination {new['destination'] or '-'}")
        if new != self.route:
            self.route_version += 1
        self.route = new
        it = route.get("intention") if isinstance(route.get("intention"), dict) else {}
        goal_id = route.get("goal_id")
        replans = it.get("replans", 0) if it else 0
        self.route_key = (int(goal_id), int(replans)) if isinstance(goal_id, int) and isinstance(replans, int) else None
        self._changed()

    # ------------------------------------------------------------------ snapshot
    def snapshot(self, now: float, with_route: bool = True) -> dict:
        """Everything the page shows, JSON-safe; ages in seconds on the wall clock `now`. `with_route`:
        include the route (its polyline and maneuvers; `route_version` says which it is)."""
        def age(msg) -> float | None:
            return None if msg is None else now - msg.stamp

        out: dict[str, Any] = {"robot": self.robot, "version": self.version, "stale_s": STALE_S,
                               "route_version": self.route_version}
        p = self.pose
        out["pose"] = None if p is None else {
            "x": p.x, "y": p.y, "yaw": p.yaw, "level": p.level, "confidence": p.confidence, "lost": p.lost,
            "ellipse": covariance_ellipse(p.covariance),
            "sigma_yaw": math.sqrt(p.covariance[8]) if len(p.covariance) > 8 and p.covariance[8] >= 0 else None,
            "age_s": age(p)}
        t = self.truth
        out["truth"] = None if t is None else {"x": t.x, "y": t.y, "yaw": t.yaw, "level": t.level, "age_s": age(t)}
        it = self.intention
        out["intention"] = None if it is None else {
            "mode": it.mode.label, "next_maneuver": it.next_maneuver_mode.label,
            "dist_to_maneuver_m": it.dist_to_maneuver_m, "dist_remaining_m": it.dist_remaining_m, "eta_s": it.eta_s,
            "arrived": it.arrived, "reason": it.reason, "replans": it.replans, "off_route_m": it.off_route_m,
            "goal_id": it.goal_id, "age_s": age(it)}
        c = self.command
        out["command"] = None if c is None else {
            "source": c.source, "velocity": c.velocity, "yaw_rate": c.yaw_rate, "velocity_std": c.velocity_std,
            "yaw_rate_std": c.yaw_rate_std, "age_s": age(c)}
        s = self.safe
        out["safe"] = None if s is None else {"velocity": s.velocity, "yaw_rate": s.yaw_rate, "age_s": age(s)}
        sup = self.supervisor
        out["supervisor"] = None if sup is None else {
            "state": sup.state, "reason": sup.reason, "active_source": sup.active_source,
            "refused": {k.split(":", 1)[1]: v for k, v in sup.counters.items() if k.startswith("refused:")},
            "age_s": age(sup)}
        b = self.behavior
        out["behavior"] = None if b is None else {
            "state": b.state, "reason": b.reason, "attempts": b.attempts,
            "recoveries": sum(1 for _, kind, _ in b.events if kind == "recovery"),
            "events": [{"stamp": st, "kind": k, "reason": r} for st, k, r in b.events], "age_s": age(b)}
        f = self.frame
        out["frame"] = None if f is None else {"width": int(f.image.shape[1]), "height": int(f.image.shape[0]),
                                               "age_s": age(f), "version": self.frame_version}
        if with_route:
            out["route"] = self.route
        out["events"] = [{"stamp": e.stamp, "age_s": now - e.stamp, "kind": e.kind, "text": e.text}
                         for e in reversed(self.events)]
        return json_safe(out)
