"""The localization node: odometry and fixes in, `PoseEstimate` out (wraps `localization.Localizer`).

Odometry arrives as poses in the robot's odom frame; the core turns two
consecutive ones into the robot-frame delta the localizer expects. Fixes arrive
in WGS84 and are projected with the map. Level changes follow the planner's
intention: `take-elevator` begins one (target: the level of the intention's
next node when it differs from the current level). How it ends depends on what
the odometry says about height:

- with an altimeter (odometry z finite, as the simulator's): the ride is the
  height changing by `RIDE_DZ_M` or more towards the target; it ends on the
  target once the height has settled for `RIDE_SETTLE_S` (the cabin arrived).
  Without that change nothing moves the estimate off its level: leaving the
  leg (the controller walked out before the doors closed) cancels the change,
  and the tracker keeps `take-elevator`, so the robot is sent back in. A ride
  nobody began (the robot stayed in the cabin and it rode on) is taken as one
  too: the height settling `RIDE_DZ_M` or more away from where it rested, with
  the estimate within `UNPLANNED_RIDE_M` of an elevator, moves the estimate to
  the next level that elevator serves in that direction (one floor: the map
  has no floor heights).
- without one (z NaN, as on a Spot, whose leg odometry does not see the cabin
  move): leaving the leg ends the change on the level of the node the robot is
  at; so does walking out of the cabin (the estimate leaving `CABIN_RADIUS_M`
  of the elevator's node) after standing in it for `RIDE_DWELL_S`, which ends
  the ride on its target level first: the tracker leaves `take-elevator` only
  once the estimate is on the target level, so a goal right at the exit is
  otherwise never reached. A robot that stood that long in an open cabin and
  walked out without riding is then placed one floor off.

Stairs get the same (the planner emits `go-forward` on them): an intention whose `edge` is a map edge of kind "stairs"
begins a level change to the level of its far node, and the climb ends on that
level once the estimate is within `STAIRS_END_M` of the far node along the
flight (the tracker keeps a climbing robot on the stairs edge until then: the
estimate stays on the old level), or on the level of `last_node` when the
intention leaves the stairs edge first (turned back, replanned).
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

from core.modes import Mode
from core.protocols import Localizer
from stack import messages as m
from stack.bus import Bus, DropCounter
from stack.nodes.common import NodeAdapter

if TYPE_CHECKING:
    from maps import CampusMap

log = logging.getLogger(__name__)

STAIRS_END_M = 1.0
"""A climb ends when the estimate is this close (along the flight) to the far end of the stairs edge."""
CABIN_RADIUS_M = 1.5
"""The estimate is in an elevator cabin within this distance of the elevator's node."""
RIDE_DWELL_S = 4.0
"""Standing in a cabin this long (odometry still) during `take-elevator` counts as the ride."""
STILL_MPS = 0.1
"""Odometry slower than this is standing still (turning in place included)."""
RIDE_DZ_M = 1.0
"""With an altimeter: a height change this large (towards the target level) is the ride."""
RIDE_SETTLE_S = 1.0
"""With an altimeter: the ride ends once the height has changed by less than 5 cm for this long."""
UNPLANNED_RIDE_M = 4.0
"""With an altimeter: a height change outside a ride counts as one when an elevator is this close."""


def odom_delta(prev: m.Odometry, cur: m.Odometry) -> tuple[float, float, float]:
    """(dx, dy, dyaw) of `cur` in the body frame of `prev`."""
    ex, ey = cur.x - prev.x, cur.y - prev.y
    c, s = math.cos(prev.yaw), math.sin(prev.yaw)
    dyaw = (cur.yaw - prev.yaw + math.pi) % (2 * math.pi) - math.pi
    return c * ex + s * ey, -s * ex + c * ey, dyaw


class LocalizationCore:
    """A pure core around a Localizer-like object (`core.protocols.Localizer`: `predict`, `update_fix`,
    `estimate`, level changes)."""

    def __init__(self, localizer: Localizer, campus_map: CampusMap | None = None,
                 drops: DropCounter | None = None) -> None:
        self.localizer, self.map = localizer, campus_map
        self.drops = drops or DropCounter("localization")
        self._prev: m.Odometry | None = None
        self._mode: Mode | None = None
        self._riding_from: float | None = None
        self._climb: tuple[int, int, float] | None = None  # (u, v, target level) of the stairs edge climbed
        self._still_s = 0.0  # time stood still in a cabin during the ride
        self._cabin: tuple[float, float] | None = None  # the cabin stood in (x, y), once RIDE_DWELL_S was reached
        self._cabins: list[tuple[float, float]] | None = None
        self._z: float | None = None  # the latest height from the odometry (None: no altimeter)
        self._z0: float | None = None  # the height when the ride began
        self._ride_dir = 0.0  # +1 up, -1 down: the sign of the target level minus the current one
        self._rode = False  # the height changed by RIDE_DZ_M towards the target since the ride began
        self._z_ref: tuple[float, float] | None = None  # (stamp, z) the height last moved from
        self._z_rest: float | None = None  # the height outside rides and climbs (where the level was set)

    def on_odom(self, msg: m.Odometry) -> bool:
        prev, self._prev = self._prev, msg
        self._z = float(msg.z) if math.isfinite(msg.z) else None
        if prev is None:
            return False
        dx, dy, dyaw = odom_delta(prev, msg)
        ok = bool(self.localizer.predict(dx, dy, dyaw, msg.stamp))
        if not ok:
            self.drops.drop("odom", self._rejected("odometry", msg.seq))
        elif self._riding_from is not None and self._z0 is not None and self._z is not None:
            self._watch_height(self._z, msg.stamp)
        elif self._riding_from is not None:
            self._watch_ride(math.hypot(dx, dy), msg.stamp - prev.stamp)
        elif self._z is not None and self._climb is None:
            self._watch_unplanned(self._z, msg.stamp)
        return ok

    def _settled(self, z: float, stamp: float) -> bool:
        """Whether the height has stayed within 5 cm for RIDE_SETTLE_S (tracked in `_z_ref`)."""
        if self._z_ref is None or abs(z - self._z_ref[1]) > 0.05:
            self._z_ref = (stamp, z)
        return stamp - self._z_ref[0] >= RIDE_SETTLE_S

    def _watch_unplanned(self, z: float, stamp: float) -> None:
        """Outside a ride: a height that settled RIDE_DZ_M away from its rest near an elevator is a ride."""
        if self._z_rest is None:
            self._z_rest = z
            return
        dz = z - self._z_rest
        if not self._settled(z, stamp) or abs(dz) < RIDE_DZ_M:
            return
        est = self.localizer.estimate()
        target = self._next_level_served(float(est.x), float(est.y), float(est.level), dz)
        self._z_rest, self._z_ref = z, None
        if target is None:
            log.warning("localization: the height changed %+.1f m away from any elevator: level kept", dz)
            return
        log.warning("localization: an elevator ride nobody began (height %+.1f m): now on level %s", dz, target)
        self.localizer.begin_level_change(target)
        self.localizer.end_level_change(target)

    def _next_level_served(self, x: float, y: float, level: float, dz: float) -> float | None:
        """The level next to `level` in the direction of dz that the elevator nearest (x, y) serves, if
        one is within UNPLANNED_RIDE_M."""
        elevators = getattr(self.map, "elevators", None) or ()
        g = self.map.graph if self.map is not None else None
        best, best_d = None, UNPLANNED_RIDE_M
        for e in elevators:
            node = e.nodes.get(level)
            if g is None or node not in g.nodes:
                continue
            d = math.hypot(float(g.nodes[node]["x"]) - x, float(g.nodes[node]["y"]) - y)
            if d <= best_d:
                best, best_d = e, d
        if best is None:
            return None
        served = [lv for lv in best.levels if (lv - level) * dz > 0]
        return min(served, key=lambda lv: abs(lv - level)) if served else None

    def _watch_height(self, z: float, stamp: float) -> None:
        """With an altimeter: the ride happened once z moved RIDE_DZ_M towards the target; it is over once
        z has settled for RIDE_SETTLE_S."""
        settled = self._settled(z, stamp)
        if not self._rode and (z - self._z0) * self._ride_dir >= RIDE_DZ_M:
            self._rode = True
            log.info("localization: the height changed %.1f m: riding", z - self._z0)
        if self._rode and settled:
            log.info("localization: the cabin arrived (height %+.1f m): the ride is over", z - self._z0)
            self.localizer.end_level_change(None)
            self._reset_ride()

    def _reset_ride(self) -> None:
        """No ride in progress; the height now is where the robot rests."""
        self._riding_from, self._cabin, self._still_s = None, None, 0.0
        self._z0, self._rode, self._z_ref = None, False, None
        self._z_rest = self._z

    def _cabin_near(self, x: float, y: float) -> tuple[float, float] | None:
        """The (x, y) of the elevator node within CABIN_RADIUS_M of (x, y), if any."""
        if self._cabins is None:
            g = self.map.graph if self.map is not None else None
            nodes = {u for u, _, d in g.edges(data=True) if d.get("kind") == "elevator"} if g is not None else set()
            self._cabins = [(float(g.nodes[n]["x"]), float(g.nodes[n]["y"])) for n in sorted(nodes)]
        near = [c for c in self._cabins if math.hypot(c[0] - x, c[1] - y) <= CABIN_RADIUS_M]
        return min(near, key=lambda c: math.hypot(c[0] - x, c[1] - y)) if near else None

    def _watch_ride(self, moved_m: float, dt: float) -> None:
        """End the ride on its target once the robot, after standing in a cabin, walks out of it."""
        est = self.localizer.estimate()
        if self._cabin is not None:
            if math.hypot(est.x - self._cabin[0], est.y - self._cabin[1]) > CABIN_RADIUS_M:
                log.info("localization: walked out of the elevator: the ride is over")
                self.localizer.end_level_change(None)
                self._reset_ride()
            return
        cabin = self._cabin_near(float(est.x), float(est.y))
        if cabin is None or dt <= 0 or moved_m / dt >= STILL_MPS:
            self._still_s = 0.0
            return
        self._still_s += dt
        if self._still_s >= RIDE_DWELL_S:
            self._cabin = cabin

    def on_fix(self, msg: m.Fix) -> bool:
        if self.map is None:
            return False
        x, y = self.map.to_local(msg.latitude, msg.longitude)
        ok = bool(self.localizer.update_fix(float(x), float(y), msg.sigma_m, msg.stamp))
        if not ok:
            self.drops.drop("fix", self._rejected("fix", msg.seq))
        return ok

    def _rejected(self, what: str, seq: int) -> str:
        """The drop detail of an input the localizer rejected: its reason when the localizer gives one."""
        why = getattr(self.localizer, "last_rejection", None)
        return f"localizer rejected {what} seq {seq}" + (f": {why}" if why else "")

    def _node_level(self, node: int) -> float | None:
        if self.map is None or node < 0 or node not in self.map.graph.nodes:
            return None
        return float(self.map.graph.nodes[node].get("level", math.nan))

    def _ride_target(self, node: int, current: float, hops: int = 3) -> float | None:
        """The level a ride that begins near `node` goes to: the node's own level when it differs from
        `current`, else the one other level reached by the elevator edges of the nodes within `hops`
        same-level edges of it (the mode switches a few metres before the elevator's node); None when
        there is none or several."""
        level = self._node_level(node)
        if level is not None and math.isfinite(level) and level != current:
            return level
        g = self.map.graph if self.map is not None else None
        if g is None or node < 0 or node not in g.nodes:
            return None
        others: set[float] = set()
        frontier, seen = {node}, {node}
        for _ in range(hops + 1):
            nxt = set()
            for u in frontier:
                for _, v, d in g.out_edges(u, data=True):
                    lv = self._node_level(v)
                    if d.get("kind") == "elevator" and lv is not None and lv != current:
                        others.add(lv)
                    elif lv == current and v not in seen:
                        seen.add(v)
                        nxt.add(v)
            frontier = nxt
        return others.pop() if len(others) == 1 else None

    def _is_stairs(self, u: int, v: int) -> bool:
        g = self.map.graph if self.map is not None else None
        if g is None or u < 0 or v < 0 or not g.has_edge(u, v):
            return False
        data = g.get_edge_data(u, v)
        items = data.values() if g.is_multigraph() else (data,)
        return any(d.get("kind") == "stairs" for d in items)

    def _near_flight_end(self, u: int, v: int) -> bool:
        """The estimate is within STAIRS_END_M of node v along the edge u -> v (and within 3 m of it)."""
        nodes = self.map.graph.nodes
        ux, uy, vx, vy = nodes[u]["x"], nodes[u]["y"], nodes[v]["x"], nodes[v]["y"]
        est = self.localizer.estimate()
        dx, dy, length = vx - ux, vy - uy, math.hypot(vx - ux, vy - uy)
        if length < 1e-6:
            return True
        along = ((est.x - ux) * dx + (est.y - uy) * dy) / length
        lateral = abs((est.y - uy) * dx - (est.x - ux) * dy) / length
        return along >= length - STAIRS_END_M and lateral <= 3.0

    def _on_stairs(self, msg: m.Intention) -> None:
        u, v = int(msg.edge[0]), int(msg.edge[1])
        if self._climb is not None:
            cu, cv, target = self._climb
            if (u, v) == (cu, cv) and not msg.replanned:
                if self._near_flight_end(cu, cv):
                    self.localizer.end_level_change(target)
                    self._climb, self._z_rest = None, self._z
                return
            level = self._node_level(msg.last_node)  # left the flight first: where the tracker puts us
            self.localizer.end_level_change(level if level is not None and math.isfinite(level) else None)
            self._climb, self._z_rest = None, self._z
        if self._is_stairs(u, v):
            current = float(self.localizer.estimate().level)
            target = self._node_level(v)
            if target is not None and math.isfinite(target) and target != current:
                self.localizer.begin_level_change(target)
                self._climb = (u, v, target)

    def on_intention(self, msg: m.Intention) -> None:
        mode, before = msg.mode, self._mode
        self._mode = mode
        if mode != Mode.TAKE_ELEVATOR and self._riding_from is None:
            self._on_stairs(msg)
        if mode == Mode.TAKE_ELEVATOR and before != Mode.TAKE_ELEVATOR:
            current = float(self.localizer.estimate().level)
            target = self._ride_target(msg.next_node, current)
            if target is not None and math.isfinite(target) and target != current:
                self.localizer.begin_level_change(target)
                self._reset_ride()
                self._riding_from, self._z0 = current, self._z
                self._ride_dir = 1.0 if target > current else -1.0
        elif before == Mode.TAKE_ELEVATOR and mode != Mode.TAKE_ELEVATOR and self._riding_from is not None:
            if self._z0 is not None:  # with an altimeter, and the height did not change: no ride
                log.warning("localization: take-elevator ended without a ride (height unchanged): "
                            "staying on level %s", self._riding_from)
                self.localizer.end_level_change(self._riding_from)
                self._reset_ride()
                return
            level = self._node_level(msg.last_node)
            if level == self._riding_from and not msg.replanned:
                level = None  # the tracker still places us before the ride (it follows our estimate): the target
            self.localizer.end_level_change(level if level is not None and math.isfinite(level) else None)
            self._reset_ride()

    def estimate(self, stamp: float) -> m.PoseEstimate:
        est = self.localizer.estimate()
        cov = tuple(float(c) for c in (est.cov.reshape(-1) if hasattr(est.cov, "reshape") else est.cov))
        edge = tuple(int(e) for e in est.edge[:3]) if est.edge is not None else (-1, -1, 0)
        if len(edge) == 2:
            edge = (*edge, 0)
        conf = min(max(float(est.confidence), 0.0), 1.0) if math.isfinite(est.confidence) else 0.0
        return m.PoseEstimate(stamp, 0, float(est.x), float(est.y), float(est.yaw), float(est.level),
                              cov[:9] if len(cov) >= 9 else (0.0,) * 9, edge, float(est.along_m), conf,
                              bool(est.lost))


class LocalizationNode(NodeAdapter):
    """Subscribes odom, fix and intention; publishes pose at `rate_hz`."""

    name = "localization"

    def __init__(self, bus: Bus, core: LocalizationCore, rate_hz: float = 10.0) -> None:
        super().__init__(bus)
        self.core, self.rate_hz = core, rate_hz
        self.core.drops = self.drops

    def start(self) -> LocalizationNode:
        self.pub = self.bus.publisher(self.keys.pose)
        self.bus.subscribe(self.keys.odom, m.Odometry, self._locked(self.core.on_odom), drops=self.drops)
        self.bus.subscribe(self.keys.fix, m.Fix, self._locked(self.core.on_fix), drops=self.drops, max_age_s=5.0)
        self.bus.subscribe(self.keys.intention, m.Intention, self._locked(self.core.on_intention), drops=self.drops)
        self.every(1.0 / self.rate_hz, self._tick)
        return self

    def _locked(self, fn):
        def call(msg):
            with self.lock:
                fn(msg)
        return call

    def _tick(self, _now: float) -> None:
        with self.lock:
            msg = self.core.estimate(time.time())
        self.pub.put(msg)
