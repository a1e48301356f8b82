"""The localization node: odometry and fixes in, `PoseEstimate` out (wraps `localization.Localizer`).

Odometry arrives as poses in the robot's odom frame; the core turns two
consecutive ones into the robot-frame delta the localizer expects. A sequence
number lower than the last is a new odometry source (a restarted robot group,
whose sim world starts a new odom frame): no delta is taken across it. Fixes arrive
in WGS84 and are projected with the map. Level changes (elevator rides, stairs,
rides nobody began) are `localization.levels.LevelTracker`'s: the core hands it
each odometry height and step and each intention as plain values.
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

from core.modes import Mode
from core.protocols import Localizer
from localization.levels import LevelTracker
from stack.runtime import messages as m
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.nodes.common import NodeAdapter

if TYPE_CHECKING:
    from maps import CampusMap

log = logging.getLogger(__name__)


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
        self.levels = LevelTracker(localizer, campus_map)
        self.drops = drops or DropCounter("localization")
        self._prev: m.Odometry | None = None

    def on_odom(self, msg: m.Odometry) -> bool:
        prev, self._prev = self._prev, msg
        self.levels.record_height(msg.z)
        if prev is None:
            return False
        if msg.seq < prev.seq:
            log.info("localization: odometry restarted (seq %d after %d): no step across it", msg.seq, prev.seq)
            return False
        dx, dy, dyaw = odom_delta(prev, msg)
        ok = bool(self.localizer.predict(dx, dy, dyaw, msg.stamp))
        if not ok:
            self.drops.drop("odom", self._rejected("odometry", msg.seq))
        else:
            self.levels.on_step(math.hypot(dx, dy), msg.stamp - prev.stamp, msg.stamp)
        return ok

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

    def on_intention(self, msg: m.Intention) -> None:
        self.levels.on_intention(msg.mode == Mode.TAKE_ELEVATOR, int(msg.last_node), int(msg.next_node),
                                 (int(msg.edge[0]), int(msg.edge[1])), bool(msg.replanned))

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
