"""`StackConfig`: the whole configuration of `decision-nav run` as one tree, loadable from YAML with overrides.

Sections: `run` (what RunConfig takes from the command line), `bus` (the launcher's session),
`behaviors` (the controller node's turn in place and recovery), and the components' own configs,
`ComponentConfigs`: `map` (MapConfig, for `load_map`), `planner` (PlannerConfig), `tracker`
(TrackerConfig), `localizer` (LocalizerConfig), `supervisor` (SupervisorConfig, the gate), `controller`
and `camera` (the node settings not derived from `run.rate_hz` and `behaviors`).

    StackConfig.load("configs/stack/default.yaml", ["planner.walk_speed_mps=1.2"]).run_config()

`configs/stack/default.yaml` lists every field with its default. Every mistake in a file or an
override is one `core.config.ConfigError` line naming the file, the dotted field and the value.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from core.config import ConfigError, apply_overrides, check, from_dict, load_yaml, merge
from localization.config import LocalizerConfig
from maps.loader import MapConfig
from planner.planner import PlannerConfig
from planner.tracker import TrackerConfig
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import DEFAULT_ENDPOINT, BusConfig
from stack.runtime.components import CameraSection, ComponentConfigs, ControllerSection, stack_supervisor_config
from stack.runtime.keys import DEFAULT_ROBOT
from stack.runtime.runconfig import ROBOTS, RunConfig
from supervisor.config import SupervisorConfig

DEFAULT_FILE = Path(__file__).resolve().parents[2] / "configs" / "stack" / "default.yaml"


@dataclass(frozen=True)
class RunSection:
    """The run's own settings (`decision-nav run` options of the same names; see RunConfig)."""

    robot: str = "sim"
    name: str = DEFAULT_ROBOT
    map_path: str | None = None
    goal: str | None = None
    start: str | None = None
    split: bool = False
    hostname: str | None = None
    spot_port: int | None = None
    spot_ca: str | None = None
    checkpoint: str | None = None
    record: str | None = None
    duration_s: float | None = None
    seed: int = 0
    rate_hz: float = 15.0
    respawn: bool = True
    take_lease: bool = False
    console_port: int | None = None

    def __post_init__(self) -> None:
        check(self.robot in ROBOTS, "run", "robot", self.robot, f"expected one of {', '.join(ROBOTS)}")
        d = self.duration_s
        check(d is None or (math.isfinite(d) and d > 0), "run", "duration_s", d, "expected null or a number > 0")
        check(math.isfinite(self.rate_hz) and 1 <= self.rate_hz <= 50, "run", "rate_hz", self.rate_hz,
              "expected a number in [1, 50]")
        p = self.console_port
        check(p is None or 0 <= p <= 65535, "run", "console_port", p, "expected null or a port in 0-65535")


@dataclass(frozen=True)
class BusSection:
    """The launcher's zenoh session: endpoints it listens on and connects to, a zenoh config file, and
    its login (`auth: false` is `--no-bus-auth`; `credentials` and `user` as `--credentials`, `--user`)."""

    listen: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    auth: bool = True
    credentials: str | None = None
    user: str | None = None


@dataclass(frozen=True)
class StackConfig:
    """Every setting of `decision-nav run`, one section per part (module docstring)."""

    run: RunSection = field(default_factory=RunSection)
    bus: BusSection = field(default_factory=BusSection)
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)
    map: MapConfig = field(default_factory=MapConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    supervisor: SupervisorConfig = field(default_factory=stack_supervisor_config)
    controller: ControllerSection = field(default_factory=ControllerSection)
    camera: CameraSection = field(default_factory=CameraSection)

    @classmethod
    def load(cls, path: str | Path | None = None, overrides=()) -> StackConfig:
        """The defaults, with the YAML file `path` (None: none) over them and then each `a.b=value` override;
        ConfigError (one line: file, dotted field, value) for anything the sections do not accept."""
        data = asdict(cls())
        where = "--set"
        if path is not None:
            data, where = merge(data, load_yaml(path)), str(path)
        data = apply_overrides(data, overrides)
        return from_dict(cls, data, where if not overrides else f"{where} (with --set)")

    def components(self) -> ComponentConfigs:
        """The component sections, as RunConfig carries them."""
        return ComponentConfigs(**{f.name: getattr(self, f.name) for f in fields(ComponentConfigs)})

    def with_args(self, args: argparse.Namespace) -> StackConfig:
        """This config with what the `decision-nav run` options say (options win over the file)."""
        given = {name: getattr(args, dest, None) for name, dest in _RUN_OPTIONS.items()}
        run = replace(self.run, **{k: v for k, v in given.items() if v is not None})
        run = replace(run, split=run.split or bool(getattr(args, "split", False)),
                      take_lease=run.take_lease or bool(getattr(args, "take_lease", False)),
                      respawn=run.respawn and not getattr(args, "no_respawn", False))
        bus = self.bus
        for name, dest in (("listen", "listen"), ("connect", "connect")):
            if getattr(args, dest, None):
                bus = replace(bus, **{name: tuple(getattr(args, dest))})
        bus = replace(bus, **{k: v for k, v in (("config_file", getattr(args, "zenoh_config", None)),
                                                ("credentials", getattr(args, "credentials", None)),
                                                ("user", getattr(args, "user", None))) if v is not None})
        bus = replace(bus, auth=bus.auth and not getattr(args, "no_bus_auth", False))
        behaviors = self.behaviors.with_enabled(turn=not getattr(args, "no_turn_in_place", False),
                                                recovery=not getattr(args, "no_recovery", False))
        return replace(self, run=run, bus=bus, behaviors=behaviors)

    def run_config(self) -> RunConfig:
        """The RunConfig of this tree (the bus logs in from the credentials file unless `bus.auth` is false)."""
        b = self.bus
        bus = BusConfig(listen=b.listen or (DEFAULT_ENDPOINT,), connect=b.connect, config_file=b.config_file,
                        auth=_auth(b) if b.auth else None)
        return RunConfig(**asdict(self.run), bus=bus, behaviors=self.behaviors, components=self.components())


_RUN_OPTIONS = {"robot": "robot", "name": "name", "map_path": "map", "goal": "goal", "start": "start",
                "hostname": "hostname", "spot_port": "spot_port", "spot_ca": "spot_ca", "checkpoint": "checkpoint",
                "record": "record", "duration_s": "duration", "seed": "seed", "console_port": "console"}
"""RunSection field -> `decision-nav run` option dest (None: not given, the file's value stays)."""


def _auth(b: BusSection):
    """The launcher's BusAuth: the file's `user`, else its robot login; it serves (checks the others' logins)."""
    from stack.runtime.busauth import BusAuth
    from stack.runtime.credentials import load_credentials

    creds = load_credentials(b.credentials)
    return BusAuth(creds, creds.choose(b.user, "robot"), serve=True)


__all__ = ["DEFAULT_FILE", "BusSection", "CameraSection", "ComponentConfigs", "ConfigError", "ControllerSection",
           "RunSection", "StackConfig"]
