"""`decision-nav demo`: the whole stack drives the simulated Spot across the campus map to a destination.

The default route (COM1 -> Vision Lab, about 50 m, planned without stairs) turns right, turns left,
rides the COM1 elevator to level 2 and turns left again, past clutter and a walking pedestrian
(`stack.apps.demo_scene`). The five node cores (camera, localization, planner, controller, supervisor)
run on the simulated Spot with the controller checkpoint (the shipped one by default).

Two ways to run (`DemoConfig.realtime`):
- fast (default): `stack.runtime.lockstep.LockstepStack`, the cores in lockstep with the simulator (one
  control period per step, simulated time; frames, intentions and commands strictly in order, as
  fast as the renderer and the model allow). Every message is published on a local zenoh bus and
  recorded.
- real time: the node adapters on a local zenoh bus in this process (`stack.runtime.launch.start_nodes`),
  the simulator advancing in wall-clock time (as `decision-nav run --robot sim`).

It stops on arrival, when the controller's behaviours give up (`stuck`: no progress after the last
recovery), after `timeout_s`, or on SIGINT (the robot is stopped first), prints a summary
and writes into `out`. The stack's arrival is its own belief (the planner on the localization
estimate); the summary's `reached` also asks the simulator's truth: the robot on the goal's level
within `GOAL_TOLERANCE_M` of it (a robot that left the elevator cabin before the ride, while the
estimate took the ride, "arrives" on the wrong floor). Files in `out`: `summary.json`, `map.png`
(route, true path, localization estimate, clutter, pedestrian), `frames.png` (camera strip with the
intention) and `bag/` (the recording).
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import shutil
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from core.errors import UserError
from core.outputs import shown_path
from stack.apps.demo_drive import drive_lockstep, drive_realtime
from stack.apps.demo_errors import DemoError
from stack.apps.demo_scene import SceneConfig
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.robots import StairFreePlanner

if TYPE_CHECKING:
    from stack.runtime.compose import Components
    from stack.runtime.runconfig import RunConfig

log = logging.getLogger(__name__)
DEFAULT_START = "COM1"
DEFAULT_GOAL = "Vision Lab"
GOAL_TOLERANCE_M = 3.0
"""The true position must be this close to the goal (on its level) for `reached`."""
TEXTURES = ("fixed", "random")


@dataclass(frozen=True)
class DemoConfig:
    """Options of `decision-nav demo` (see the module docstring). `strip_frames`: frames in frames.png;
    `keep_frame_s`: how often a camera frame is kept for the strip; `textures`: the world's materials,
    "fixed" (the simulator's default ones, which no training task draws) or "random" (one draw, from
    `seed`, of the families the training tasks draw from); `behaviors`: the controller's turn in place
    and recovery (`stack.runtime.behaviors`; `BehaviorConfig.off()`: the policy alone); `components`: the
    components' configs (`stack.runtime.components.ComponentConfigs`, e.g. `StackConfig.components()` of
    `--config FILE` / `--set`; None: their defaults), which the composition root builds the parts from
    (`run_config`)."""

    start: str = DEFAULT_START
    goal: str = DEFAULT_GOAL
    checkpoint: str | None = None
    timeout_s: float = 300.0
    seed: int = 0
    out: str = "runs/demo"
    realtime: bool = False
    map_path: str | None = None
    rate_hz: float = 15.0
    scene: SceneConfig = field(default_factory=SceneConfig)
    strip_frames: int = 10
    keep_frame_s: float = 0.5
    record: bool = True
    textures: str = "fixed"
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)
    components: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.behaviors, BehaviorConfig):
            raise DemoError(f"DemoConfig.behaviors must be a BehaviorConfig, got {self.behaviors!r}")
        if self.components is not None:
            from stack.runtime.components import ComponentConfigs  # here: it loads the map and planner layers

            if not isinstance(self.components, ComponentConfigs):
                raise DemoError(f"DemoConfig.components must be a ComponentConfigs, got {self.components!r}")
        if self.textures not in TEXTURES:
            raise DemoError(f"DemoConfig.textures must be one of {', '.join(TEXTURES)}, got {self.textures!r}")
        if not (isinstance(self.timeout_s, int | float) and math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise DemoError(f"DemoConfig.timeout_s must be > 0, got {self.timeout_s!r}")
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 50.0):
            raise DemoError(f"DemoConfig.rate_hz must be in [1, 50], got {self.rate_hz!r}")
        if not (isinstance(self.strip_frames, int) and 1 <= self.strip_frames <= 40):
            raise DemoError(f"DemoConfig.strip_frames must be in [1, 40], got {self.strip_frames!r}")
        if not (math.isfinite(self.keep_frame_s) and self.keep_frame_s > 0):
            raise DemoError(f"DemoConfig.keep_frame_s must be > 0, got {self.keep_frame_s!r}")
        for name in ("start", "goal"):
            if not (isinstance(getattr(self, name), str) and getattr(self, name).strip()):
                raise DemoError(f"DemoConfig.{name} must be a place name, got {getattr(self, name)!r}")

    def run_config(self) -> RunConfig:
        """The run the composition root (`stack.runtime.compose.compose`) builds the demo's parts from: the
        simulated Spot on `map_path` at `start`, `seed`, `rate_hz`, `checkpoint`, `behaviors`, `components`
        (its bus, unauthenticated and local, is the one `run_demo` opens)."""
        from stack.runtime.bus import BusConfig
        from stack.runtime.runconfig import RunConfig

        return RunConfig(robot="sim", map_path=self.map_path, start=self.start, seed=self.seed, rate_hz=self.rate_hz,
                         checkpoint=self.checkpoint, behaviors=self.behaviors, components=self.components,
                         bus=BusConfig())


@dataclass
class Trace:
    """What a run collected: true poses (t, x, y, yaw, level), estimates (t, x, y, level), kept frames
    (t, image, mode label), the intention changes (t, label), supervisor interventions (t, reason)."""

    truth: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    estimates: list[tuple[float, float, float, float]] = field(default_factory=list)
    frames: list[tuple[float, Any, str]] = field(default_factory=list)
    intentions: list[tuple[float, str]] = field(default_factory=list)
    interventions: list[tuple[float, str]] = field(default_factory=list)
    collisions: list[tuple[float, str]] = field(default_factory=list)


@dataclass
class DemoResult:
    """The summary of one demo run (`to_dict` is the `--json` output)."""

    reached: bool
    """The stack arrived and the true pose is on the goal's level within GOAL_TOLERANCE_M of it."""
    time_s: float
    distance_m: float
    collisions: int
    interventions: int
    intentions: list[dict]
    route_length_m: float
    start: str
    goal: str
    mode: str
    controller: str
    stopped_by: str
    wall_s: float
    out_files: list[str] = field(default_factory=list)
    intervention_reasons: dict[str, int] = field(default_factory=dict)
    elevator_rides: int = 0
    recorded_messages: int = 0
    scene: dict = field(default_factory=dict)
    stack_arrived: bool = False
    """The planner declared arrival (on the localization estimate)."""
    goal_error_m: float | None = None
    """True horizontal distance to the goal at the end (None without a true pose)."""
    goal_level_ok: bool | None = None
    """Whether the true level at the end is the goal's."""
    collision_events: list[dict] = field(default_factory=list)
    """Each collision's start: {"t_s", "with"} ("wall", or the object's name)."""
    behaviors: list[dict] = field(default_factory=list)
    """Every behaviour that took over from the controller: {"t_s", "kind" (turn, recovery, stuck), "reason"}."""
    behavior: str = ""
    """The behaviours' state at the end (`stuck: <reason>` when the stack gave up)."""

    def to_dict(self) -> dict:
        return asdict(self)

    def shortfall(self) -> str | None:
        """Where the robot is when the stack believed it arrived but it did not (None otherwise)."""
        if not self.stack_arrived or self.reached or self.goal_error_m is None:
            return None
        return "on another level" if not self.goal_level_ok else f"{self.goal_error_m:.1f} m from the goal"


@dataclass
class Setup:
    """The built parts of one demo: the stack's parts (`parts`, from the composition root, with the demo's
    world as their backend and `session`), the run they were built from (`run`), the planned route
    (preview), the scene and the controller's name."""

    parts: Components
    run: RunConfig
    route: Any
    scene: Any
    controller_name: str


def load_policy(checkpoint: str | None):
    """The controller policy of `checkpoint` (default: the shipped one); (policy, description)."""
    from stack.runtime.compose import load_policy as open_policy
    from stack.runtime.compose import shipped_checkpoint

    path = checkpoint or shipped_checkpoint()
    if path is None:
        raise DemoError("no controller checkpoint is shipped yet (controller/checkpoints/<name>/); pass "
                        "--checkpoint DIR (a directory with model.pt and config.json, as `decision-nav train` "
                        "writes)")
    if not (Path(path) / "config.json").is_file():
        raise DemoError(f"--checkpoint {path}: no config.json there (expected a `decision-nav train` output)")
    return open_policy(path), f"checkpoint {shown_path(Path(path).resolve())}"


def setup(cfg: DemoConfig, policy: Any = None) -> Setup:
    """The stack's parts from the composition root (map, start, gate, localizer, planner), the route preview,
    the policy, the scene, and the simulator session and backend (not connected) as the parts' robot."""
    import planner as pl
    from maps import MapError
    from sim.mapworld import map_session
    from stack.apps.demo_scene import DemoWorld, place_scene
    from stack.runtime.compose import SIMULATED_START, compose
    from supervisor.backends import create_backend
    from supervisor.backends.sim import SimBackendConfig

    run = cfg.run_config()
    try:  # no backend: the demo's world needs the planned route (its scene), so the demo brings it
        parts = compose(run, ("supervisor", "localization", "planner"), localizer_start=SIMULATED_START,
                        t0=None if cfg.realtime else 0.0)
    except UserError as err:
        raise DemoError(str(err)) from None
    pose = parts.start_pose
    try:
        route = parts.planner.plan((pose[0], pose[1], pose[3]), cfg.goal, heading=pose[2])
    except (pl.PlanError, MapError) as err:
        raise DemoError(f"cannot plan {cfg.start!r} -> {cfg.goal!r}: {err}") from None
    name = "given policy"
    if policy is None:
        policy, name = load_policy(cfg.checkpoint)
    parts.policy = policy
    campus_map = parts.campus_map
    scene = place_scene(campus_map, route.polyline, cfg.scene, seed=cfg.seed)
    session = map_session(campus_map, parts.start_node, heading=pose[2], seed=cfg.seed, obstacles=scene.obstacles,
                          appearance=_appearance(cfg))
    world = DemoWorld(session, scene, release_gl=cfg.realtime)
    parts.session = session
    parts.backend = create_backend("sim", world=world, config=SimBackendConfig(realtime=cfg.realtime,
                                                                                camera_rate_hz=cfg.rate_hz))
    return Setup(parts, run, route, scene, name)


def _clear_out(out: Path) -> None:
    """Remove the previous run's bag from `out` (only a rosbag2 directory: metadata.yaml and .mcap files;
    an interrupted recording may lack the metadata)."""
    bag = out / "bag"
    if bag.exists():
        if not bag.is_dir() or any(f.name != "metadata.yaml" and f.suffix != ".mcap" for f in bag.iterdir()):
            raise DemoError(f"{bag} exists and is not a recording of an earlier demo; pick another --out")
        shutil.rmtree(bag)


def run_demo(cfg: DemoConfig, policy: Any = None, stop: threading.Event | None = None) -> DemoResult:
    """Run the demo (see the module docstring). `policy`: use this one instead of a checkpoint (anything
    with `reset()` and `step(frame, mode)`; one with `attach(run)` is given the running demo, e.g. a
    privileged test oracle). `stop`: set it to end the run early (as SIGINT does)."""
    from stack.apps.demo_report import write_pictures
    from stack.runtime.bus import Bus, BusConfig
    from stack.runtime.record import Recorder

    out = Path(cfg.out)
    stop = stop or threading.Event()
    su = setup(cfg, policy)  # places, map, checkpoint: checked before anything is written
    out.mkdir(parents=True, exist_ok=True)
    _clear_out(out)
    trace = Trace()
    wall0 = time.monotonic()
    with Bus.open(BusConfig(), "spot", "demo") as bus:
        recorder = Recorder(bus, out / "bag").start() if cfg.record else None
        try:
            summary = (drive_realtime if cfg.realtime else drive_lockstep)(cfg, su, bus, trace, stop)
        finally:
            with contextlib.suppress(Exception):
                su.parts.backend.stop()
            su.parts.backend.close()
            with contextlib.suppress(Exception):
                su.parts.session.close()
            if recorder is not None:
                time.sleep(0.2)  # let the last samples reach the recorder
                recorder.close()
    arrived = bool(summary["reached"])
    reached, error_m, level_ok = _goal_check(su.route, trace, arrived)
    result = DemoResult(
        reached=reached, stack_arrived=arrived, goal_error_m=None if error_m is None else round(error_m, 2),
        goal_level_ok=level_ok, time_s=round(summary["time_s"], 2), distance_m=round(_distance(trace), 2),
        collisions=len(trace.collisions), interventions=len(trace.interventions),
        intentions=[{"t_s": round(t, 2), "mode": label} for t, label in trace.intentions],
        route_length_m=round(float(su.route.length_m), 2), start=cfg.start, goal=cfg.goal,
        mode="realtime" if cfg.realtime else "fast", controller=su.controller_name, stopped_by=summary["stopped_by"],
        wall_s=round(time.monotonic() - wall0, 1), elevator_rides=_rides(trace),
        recorded_messages=recorder.count if recorder is not None else 0,
        scene={"clutter": len(su.scene.clutter()), "pedestrians": len(su.scene.walkers)},
        collision_events=[{"t_s": round(t, 2), "with": name} for t, name in trace.collisions],
        behaviors=summary.get("behaviors", []), behavior=summary.get("behavior", ""),
    )
    for _, reason in trace.interventions:
        key = reason.split(" (")[0] or "stopped"
        result.intervention_reasons[key] = result.intervention_reasons.get(key, 0) + 1
    files = write_pictures(out, su, trace, result, cfg.strip_frames)
    summary_path = out / "summary.json"
    result.out_files = [str(p) for p in (*files, summary_path)] + ([str(out / "bag")] if recorder else [])
    summary_path.write_text(json.dumps(result.to_dict(), indent=1))
    return result


def _goal_check(route, trace: Trace, arrived: bool) -> tuple[bool, float | None, bool | None]:
    """(reached, true horizontal distance to the route's goal, whether the true level is the goal's) at
    the end; reached: `arrived` (the stack's belief) and the truth on the goal's level within
    GOAL_TOLERANCE_M. Without a true pose: (False, None, None)."""
    if not trace.truth:
        return False, None, None
    gx, gy, glevel = route.polyline[-1]
    _, x, y, _, level = trace.truth[-1]
    error_m, level_ok = math.hypot(x - gx, y - gy), abs(level - glevel) < 0.5
    return arrived and level_ok and error_m <= GOAL_TOLERANCE_M, error_m, level_ok


def _distance(trace: Trace) -> float:
    return sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(trace.truth, trace.truth[1:], strict=False)
               if a[4] == b[4])


def _rides(trace: Trace) -> int:
    return sum(a[4] != b[4] for a, b in zip(trace.truth, trace.truth[1:], strict=False))


def format_summary(r: DemoResult) -> str:
    """The human-readable summary printed by `decision-nav demo`."""
    lines = [
        f"demo {r.start} -> {r.goal} ({r.mode}, {r.controller})",
        f"  reached:       {'yes' if r.reached else 'NO'} ({r.stopped_by}{_truth_note(r)})",
        f"  time:          {r.time_s:.1f} s {'simulated' if r.mode == 'fast' else 'in real time'} ({r.wall_s:.1f} s wall)",
        f"  distance:      {r.distance_m:.1f} m driven (route {r.route_length_m:.1f} m), "
        f"{r.elevator_rides} level change(s)",
        f"  collisions:    {r.collisions}"
        + (f" ({_collision_list(r.collision_events)})" if r.collision_events else ""),
        f"  interventions: {r.interventions}"
        + (f" ({', '.join(f'{k}: {v}' for k, v in r.intervention_reasons.items())})" if r.interventions else ""),
        f"  behaviours:    {len(r.behaviors)}" + (f" ({_behavior_list(r.behaviors)})" if r.behaviors else "")
        + (f"; {r.behavior}" if r.behavior.startswith("stuck") else ""),
        f"  scene:         {r.scene.get('clutter', 0)} clutter object(s), {r.scene.get('pedestrians', 0)} pedestrian(s)",
        "  intentions:    " + " -> ".join(f"{i['mode']}@{i['t_s']:.1f}s" for i in r.intentions),
        f"  recorded:      {r.recorded_messages} messages",
        "  wrote:         " + ", ".join(r.out_files),
    ]
    return "\n".join(lines)


def _collision_list(events: list[dict]) -> str:
    return ", ".join(f"{c['with']}@{c['t_s']:.1f}s" for c in events)


def _behavior_list(events: list[dict]) -> str:
    return ", ".join(f"{e['kind']}@{e['t_s']:.1f}s" for e in events)


def _truth_note(r: DemoResult) -> str:
    """Why a run the stack thinks arrived is not reached (empty otherwise)."""
    where = r.shortfall()
    return f"; the stack believed it arrived, but the robot is {where}" if where else ""


def _appearance(cfg: DemoConfig):
    """The world's materials for `cfg.textures` (None: the simulator's default)."""
    if cfg.textures == "fixed":
        return None
    import numpy as np

    from sim.tasks.base import random_appearance

    return random_appearance(np.random.default_rng([cfg.seed, 7]))


__all__ = ["DemoConfig", "DemoError", "DemoResult", "StairFreePlanner", "format_summary", "load_policy", "run_demo",
           "setup"]
