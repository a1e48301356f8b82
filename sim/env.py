"""`NavEnv`: a Gymnasium-style environment over a task and a `SimSession`; `make_env` builds one.

obs = {"rgb": (H, W, 3) uint8, "mode": int (core.modes.Mode)}; action = [velocity m/s, yaw_rate rad/s].
info: pose (x, y, yaw, level) true, odom (x, y, yaw), fix None | (x, y), collision, n_steps,
steps_done, time_s, events (this step's), success (at the end), privileged (task state for experts).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from sim.config import SessionConfig
from sim.errors import SimError
from sim.scenario import Scenario, load_raw, session_from_dict, validate
from sim.session import SimSession
from sim.tasks import get_task
from sim.tasks.base import Task

log = logging.getLogger(__name__)


class NavEnv:
    """One task in one simulated world per episode (a new world is built at every reset)."""

    metadata = {"render_fps": 15}  # noqa: RUF012

    def __init__(self, scenario: Scenario, *, seed: int | None = None, render: bool = True) -> None:
        self.scenario = scenario
        self.task_cls = get_task(scenario.task)
        self.config: SessionConfig = scenario.session
        self.render_enabled = render
        self._seeds = np.random.default_rng(seed)
        self._renderer = None
        self.session: SimSession | None = None
        self.task: Task | None = None
        self.seed: int | None = None
        self._last_obs = None
        self.done = True

    @property
    def action_space(self):
        """gymnasium Box: [velocity m/s, yaw_rate rad/s] within the Spot limits."""
        from gymnasium import spaces

        c = self.config.spot
        return spaces.Box(
            np.array([c.v_min, -c.yaw_rate_max], np.float32),
            np.array([c.v_max, c.yaw_rate_max], np.float32),
            dtype=np.float32,
        )

    @property
    def observation_space(self):
        """gymnasium Dict: rgb (H, W, 3) uint8 and mode (Discrete over core.modes.Mode)."""
        from gymnasium import spaces

        from core.modes import NUM_MODES

        cam = self.config.camera
        return spaces.Dict(
            {"rgb": spaces.Box(0, 255, (cam.height, cam.width, 3), np.uint8), "mode": spaces.Discrete(NUM_MODES)}
        )

    @property
    def dt(self) -> float:
        return self.config.dt_s

    @property
    def task_name(self) -> str:
        return self.scenario.task

    def _get_renderer(self):
        if self._renderer is None and self.render_enabled:
            from sim.gl import Renderer

            self._renderer = Renderer(self.config.camera.width, self.config.camera.height)
        return self._renderer

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a new episode (a new world drawn from the scenario with `seed`). Returns (obs, info)."""
        if seed is None:
            seed = int(self._seeds.integers(2**31 - 1))
        self.seed = int(seed)
        rng = np.random.default_rng(self.seed)
        self.task = self.task_cls(self.scenario, rng)
        world, start = self.task.build()
        self.session = SimSession(
            world,
            self.config,
            start=start,
            seed=self.seed + 7919,
            render=self.render_enabled,
            renderer=self._get_renderer(),
        )
        self.task.start(self.session)
        self.session._sync()
        self.done = False
        info = self._info([], collided=False, fix=None)
        return self._obs(), info

    def _obs(self) -> dict:
        rgb = self.session.render() if self.render_enabled else None
        return {"rgb": rgb, "mode": int(self.task.mode(self.session))}

    def _info(self, events: list[str], collided: bool, fix) -> dict:
        tr = self.task.tracker
        return {
            "pose": self.session.pose(),
            "odom": self.session.odometry(),
            "fix": fix,
            "collision": bool(collided),
            "n_steps": tr.n_steps,
            "steps_done": tr.done,
            "time_s": self.session.time_s,
            "events": events,
            "privileged": self.task.privileged(),
            "velocity": self.session.velocity(),
        }

    def step(self, action):
        """Apply [velocity, yaw_rate] for one control period. Returns (obs, reward, terminated, truncated, info)."""
        if self.done:
            raise SimError("step() called on a finished episode; call reset() first")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,):
            raise SimError(f"action must have shape (2,) [velocity, yaw_rate], got {a.shape}")
        s = self.session
        s.apply_command(float(a[0]), float(a[1]))
        s.advance(self.config.dt_s)
        collided = s.collision()
        state = self.task.update(s, collided)
        terminated = bool(state.terminated)
        truncated = not terminated and self.task.timeout(s)
        fix = s.poll_fix()
        info = self._info(state.events, collided, fix)
        reward = float(sum(":step_ok:" in e for e in state.events) - sum(":step_fail:" in e for e in state.events))
        if terminated or truncated:
            self.done = True
            if truncated:
                info["events"] = [*info["events"], self.task.tracker.event(s.time_s, "timeout")]
            res = self.task.result(self.seed)
            info["success"] = res.success
            info["result"] = res
            info["n_steps"] = res.n_steps
        return self._obs(), reward, terminated, truncated, info

    def result(self):
        """The current trial's TrialResult (unresolved steps count as not done)."""
        return self.task.result(self.seed)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def load_scenario(task: str | None = None, scenario: str | Path | dict | None = None, **overrides) -> Scenario:
    """A validated Scenario for `task` from a scenario (name, path, dict; default: the task's bundled one).

    overrides: task parameters (`lighting="night"`), or `session={...}` / SessionConfig field dicts
    (`camera={"width": 64}`, `dt_s=0.1`).
    """
    if scenario is None:
        if task is None:
            raise SimError("make_env needs a task or a scenario")
        get_task(task)
        scenario = task
    raw, name = load_raw(scenario)
    raw = dict(raw)
    task = task or raw.get("task")
    if task is None:
        raise SimError(f"scenario {name}: no task given")
    if raw.get("task") not in (None, task):
        raise SimError(f"scenario {name} is for task {raw.get('task')!r}, not {task!r}")
    raw["task"] = task
    cls = get_task(task)
    session_keys = {"dt_s", "collision_distance_m", "wall_collision_distance_m", "spot", "camera", "odometry", "fix"}
    sess = dict(raw.get("session") or {})
    params = dict(raw.get("params") or {})
    for k, v in overrides.items():
        if k == "session":
            sess.update(v)
        elif k in session_keys:
            sess[k] = {**sess.get(k, {}), **v} if isinstance(v, dict) else v
        else:
            params[k] = v
    raw["params"] = params
    raw["session"] = sess
    sc = validate(raw, cls.schema(), task, name)
    sc.session = session_from_dict(sess)
    return sc


def make_env(
    task: str, *, scenario: str | Path | dict | None = None, seed: int | None = None, render: bool = True, **overrides
) -> NavEnv:
    """A NavEnv for a registered task (see `sim.task_names()`); overrides as in `load_scenario`."""
    return NavEnv(load_scenario(task, scenario, **overrides), seed=seed, render=render)
