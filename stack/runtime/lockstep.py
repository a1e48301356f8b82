"""The whole stack in lockstep with the simulator: the same node cores, no threads, simulated time.

`LockstepStack` runs the five cores (camera, localization, planner, controller,
supervisor) synchronously at the control rate and steps the `sim` backend by
one period each time, so a run is deterministic and as fast as the model and
the renderer allow. Every message can also be published on a bus (and so be
recorded by a `Recorder`) with `bus=`. Time: the cores see the simulated clock
as both their wall and monotonic clock (stamps and `now` are the same seconds).
The controller core gets the pose estimates, the odometry and the supervisor's state too (its
behaviours: turn in place, recovery; `stack.runtime.arbiter`); `run` ends at arrival, a give-up (`stuck`) or the timeout.

Its parts come from the composition root (`stack.runtime.compose.compose`), as `decision-nav run`'s do:
`from_map(campus_map, start, policy, components=...)` builds them on the map's simulated world,
`LockstepStack.of(parts, cfg)` on parts composed elsewhere (the demo's world). This is what `decision-nav
demo` and tests use for whole routes; `decision-nav run` is the real-time, threaded form of the same
cores over zenoh.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from stack.runtime import messages as m
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.nodes.camera import CameraCore
from stack.runtime.nodes.controller import ControllerCore, ControllerNodeConfig
from stack.runtime.nodes.localization import LocalizationCore
from stack.runtime.nodes.planner import PlannerCore
from stack.runtime.nodes.supervisor import SupervisorCore

if TYPE_CHECKING:
    from stack.runtime.compose import Components
    from stack.runtime.runconfig import RunConfig

log = logging.getLogger(__name__)


@dataclass
class LockstepResult:
    """Summary of a lockstep run."""

    reached: bool
    time_s: float
    distance_m: float
    collisions: int
    interventions: int
    intentions: list[str]
    steps: int
    stop_reasons: dict[str, int] = field(default_factory=dict)
    path: list[tuple[float, float, float]] = field(default_factory=list)
    behaviors: list[dict] = field(default_factory=list)
    """Every turn in place, recovery and give-up: {"t_s", "kind", "reason"} (simulated time)."""
    behavior: str = ""
    """The behaviours' state at the end (`stuck: ...` when the stack gave up)."""

    def to_dict(self) -> dict:
        return {"reached": self.reached, "time_s": self.time_s, "distance_m": self.distance_m,
                "collisions": self.collisions, "interventions": self.interventions, "intentions": self.intentions,
                "steps": self.steps, "stop_reasons": self.stop_reasons, "behaviors": self.behaviors,
                "behavior": self.behavior}


class LockstepStack:
    """Cores + a lockstep backend (`step(dt)`, `latest_frame()`, `odometry()`, `send_velocity`, `stop`).

    `truth()` (optional) returns the true (x, y, yaw, level) for the summary; `collision()` (optional)
    whether the robot is colliding now; `fix()` (optional) a local (x, y[, sigma]) fix or None.
    `controller`: the controller core's settings (default: `rate_hz` and `behaviors`, the rest its defaults).
    `LockstepStack.of(parts, cfg)` builds one on the parts of the composition root (`stack.runtime.compose`).
    """

    @classmethod
    def of(cls, parts: Components, cfg: RunConfig, *, bus: Any = None, fixes: bool = True) -> LockstepStack:
        """The lockstep stack of `parts` (`stack.runtime.compose.compose`, with a lockstep simulator session
        as `parts.session` behind `parts.backend`) with the node settings of `cfg` (a `RunConfig`: the control
        rate, the controller's settings, the fix rate `components.camera.fix_hz`, 0: no fixes; `fixes=False`:
        none either)."""
        from stack.runtime.compose import camera_config, controller_config

        session, fix_hz = parts.session, camera_config(cfg).fix_hz
        stack = cls(parts.backend, parts.gate, parts.localizer, parts.campus_map, parts.planner, parts.make_tracker,
                    parts.make_pose, parts.policy, rate_hz=cfg.rate_hz, fix_every_s=1.0 / fix_hz if fix_hz > 0 else 1.0,
                    truth=session.pose, collision=session.collision,
                    fix=session.poll_fix if fixes and fix_hz > 0 else None, bus=bus, controller=controller_config(cfg))
        stack.session = session
        return stack

    def __init__(self, backend: Any, gate: Any, localizer: Any, campus_map: Any, planner: Any, make_tracker: Any,
                 make_pose: Any, policy: Any, *, rate_hz: float = 15.0, pose_every: int = 1, fix_every_s: float = 1.0,
                 truth=None, collision=None, fix=None, bus: Any = None,
                 behaviors: BehaviorConfig | None = None, controller: ControllerNodeConfig | None = None) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self.backend, self.dt = backend, 1.0 / rate_hz
        self.camera = CameraCore(backend.latest_frame, backend.odometry)
        self.localization = LocalizationCore(localizer, campus_map)
        self.planner = PlannerCore(planner, make_tracker, make_pose)
        self.controller = ControllerCore(policy, controller or ControllerNodeConfig(
            frame_hz=rate_hz, behaviors=behaviors or BehaviorConfig()))
        self.supervisor = SupervisorCore(gate, backend, monotonic=False)  # simulated time
        self.map = campus_map
        self.pose_every, self.fix_every_s = max(1, int(pose_every)), fix_every_s
        self.truth, self.collision, self.fix = truth, collision, fix
        self.t = 0.0
        self.steps = 0
        self._next_fix = 0.0
        self._behavior_sent: tuple[float, str, str, int] | None = None
        self.last_intention: m.Intention | None = None
        self.last_state: m.SupervisorState | None = None
        self._pubs = None
        if bus is not None:
            k = bus.keys
            self._pubs = {name: bus.publisher(key) for name, key in (
                ("frame", k.camera_rgb), ("odom", k.odom), ("fix", k.fix), ("pose", k.pose),
                ("intention", k.intention), ("cmd", k.cmd("controller")), ("safe", k.cmd_safe),
                ("state", k.supervisor_state), ("behavior", k.controller_state))}

    def _pub(self, name: str, msg) -> None:
        if self._pubs is not None and msg is not None:
            self._pubs[name].put(msg)

    def set_goal(self, place: str) -> dict:
        """Set the destination (planned at the next pose if none is known yet)."""
        return self.planner.set_goal(place)

    def flush_warnings(self) -> None:
        """Log the cores' repeated warnings not summarized yet (call when a run ends)."""
        for core in (self.camera, self.localization, self.planner, self.controller, self.supervisor):
            core.drops.flush()

    def step(self) -> tuple[m.SafeCommand, m.SupervisorState]:
        """One control period: sense, estimate, plan, decide, gate, act, then advance the world."""
        t = self.t
        odo = self.camera.odometry(t)
        frame = self.camera.frame(t)
        self._pub("odom", odo)
        self._pub("frame", frame)
        if odo is not None:
            self.localization.on_odom(odo)
            self.controller.on_odom(odo, now_wall=t)
        if self.fix is not None and t >= self._next_fix:
            self._next_fix = t + self.fix_every_s
            value = self.fix()
            if value is not None:
                lat, lon = self.map.to_geo(value[0], value[1])
                fx = m.Fix(t, 0, lat, lon, float(value[2]) if len(value) > 2 else 3.0)
                self.localization.on_fix(fx)
                self._pub("fix", fx)
        if self.steps % self.pose_every == 0:
            pose = self.localization.estimate(t)
            self._pub("pose", pose)
            self.supervisor.on_pose(pose, t, t)
            self.controller.on_pose(pose, now_wall=t)
            intention = self.planner.on_pose(pose)
            if intention is not None:
                self.last_intention = intention
                self._pub("intention", intention)
                self.localization.on_intention(intention)
                self.controller.on_intention(intention, now_wall=t)
        if frame is not None:
            self.supervisor.on_frame(frame, t, t)
            cmd = self.controller.on_frame(frame, now_wall=t)
            if cmd is not None:
                self._pub("cmd", cmd)
                self.supervisor.on_command("controller", cmd, t, t)
        safe, state = self.supervisor.tick(t, t)
        self._pub("safe", safe)
        self._pub("state", state)
        self.last_state = state
        self.controller.on_supervisor(state, now_wall=t)
        self._publish_behavior(t)
        self.backend.step(self.dt)
        self.t += self.dt
        self.steps += 1
        return safe, state

    def _publish_behavior(self, t: float) -> None:
        """The behaviours' state on the bus when it changed, else once a second."""
        if self._pubs is None:
            return
        snap = self.controller.behaviors.snapshot()
        key = (snap.state, snap.reason, len(snap.events))
        last = self._behavior_sent
        if last is None or last[1:] != key or t - last[0] >= 1.0:
            self._behavior_sent = (t, *key)
            self._pub("behavior", self.controller.behavior_state(t, t))

    def behavior_summary(self) -> tuple[list[dict], str]:
        """([{"t_s", "kind", "reason"}] of every behaviour that took over, the state at the end)."""
        arb = self.controller.behaviors
        snap = arb.snapshot()
        events = [{"t_s": round(e.t, 2), "kind": e.kind, "reason": e.reason} for e in arb.history]
        return events, snap.state + (f": {snap.reason}" if snap.state == "stuck" else "")

    def run(self, place: str, timeout_s: float) -> LockstepResult:
        """Drive to `place` until arrival, a give-up (`stuck`) or `timeout_s` of simulated time."""
        self.set_goal(place)
        distance, collisions, interventions, colliding, was_active = 0.0, 0, 0, False, False
        reasons: dict[str, int] = {}
        path: list[tuple[float, float, float]] = []
        last = self.truth() if self.truth else None
        while self.t < timeout_s:
            _, state = self.step()
            active = state.state == "active"
            if was_active and not active:
                interventions += 1
                key = state.reason.split(" (")[0]
                reasons[key] = reasons.get(key, 0) + 1
            was_active = active
            if self.truth is not None:
                cur = self.truth()
                distance += math.hypot(cur[0] - last[0], cur[1] - last[1])
                last = cur
                path.append((cur[0], cur[1], cur[3]))
            if self.collision is not None:
                now = bool(self.collision())
                collisions += int(now and not colliding)
                colliding = now
            if self.planner.arrived or self.controller.behaviors.state == "stuck":
                break
        self.flush_warnings()
        events, end = self.behavior_summary()
        return LockstepResult(self.planner.arrived, self.t, distance, collisions, interventions,
                              [label for _, label in self.planner.mode_changes], self.steps, reasons, path,
                              events, end)


def from_map(campus_map, start: str, policy: Any, *, seed: int = 0, rate_hz: float = 15.0, bus: Any = None,
             fixes: bool = True, gate_overrides: dict | None = None, behaviors: BehaviorConfig | None = None,
             components: Any = None, **session_kw) -> LockstepStack:
    """A LockstepStack on the map's simulated world, the robot at place `start`, its parts from the composition
    root (`stack.runtime.compose.compose`): `components` (`stack.runtime.components.ComponentConfigs`, e.g.
    `StackConfig.components()`; None: the defaults), `gate_overrides` (fields of its `supervisor` section),
    `behaviors` (the controller's turn in place and recovery; default on); `session_kw`: `map_session` options."""
    from dataclasses import replace

    from stack.runtime.compose import NODES, SIMULATED_START, compose
    from stack.runtime.runconfig import RunConfig

    cfg = RunConfig(robot="sim", start=start, seed=seed, rate_hz=rate_hz, behaviors=behaviors or BehaviorConfig(),
                    components=components)
    if gate_overrides:
        parts = cfg.parts()
        cfg = replace(cfg, components=replace(parts, supervisor=replace(parts.supervisor, **gate_overrides)))
    parts = compose(cfg, NODES, backend=lockstep_world(**session_kw), campus_map=campus_map, policy=policy,
                    localizer_start=SIMULATED_START, t0=0.0)
    return LockstepStack.of(parts, cfg, bus=bus, fixes=fixes)


def lockstep_world(**session_kw):
    """The robot of a lockstep run (a `stack.runtime.compose.Backend`): the campus map's simulated world
    (`sim.mapworld.map_session`, seeded by `cfg.seed`, `session_kw` its options) with the robot at the start
    pose, behind a sim backend the caller steps (not in real time; frames at `cfg.rate_hz`)."""
    def make(cfg, c):
        from sim.mapworld import map_session
        from stack.runtime.robots import MapWorld
        from supervisor.backends import create_backend
        from supervisor.backends.sim import SimBackendConfig

        session = map_session(c.campus_map, c.start_node, heading=c.start_pose[2], seed=cfg.seed, **session_kw)
        backend = create_backend("sim", world=MapWorld(session, release_gl=False),
                                 config=SimBackendConfig(realtime=False, camera_rate_hz=cfg.rate_hz))
        backend.connect()
        c.session, c.truth_source, c.fix_source = session, session.pose, session.poll_fix
        return backend
    return make
