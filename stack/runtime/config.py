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
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from core.config import ConfigError, apply_overrides, from_dict, load_yaml, merge
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import DEFAULT_ENDPOINT, BusConfig
from stack.runtime.components import CameraSection, ComponentConfigs, ControllerSection
from stack.runtime.runconfig import RunConfig, RunSection

DEFAULT_FILE = Path(__file__).resolve().parents[2] / "configs" / "stack" / "default.yaml"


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
class StackSections:
    """The sections of the tree that are the run's own, not a component's: `run`, `bus`, `behaviors`."""

    run: RunSection = field(default_factory=RunSection)
    bus: BusSection = field(default_factory=BusSection)
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)


@dataclass(frozen=True)
class StackConfig(ComponentConfigs, StackSections):
    """Every setting of `decision-nav run`, one section per part (module docstring): `StackSections`' then
    `ComponentConfigs`' (map, planner, tracker, localizer, supervisor, controller, camera), each declared once.

    A dataclass takes its bases' fields in reverse method resolution order, so the fields (the YAML layout
    and the order in which a "valid keys" error lists them) are run, bus, behaviors, map, ..., camera."""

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

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> StackConfig:
        """`load` of a command's `--config FILE` and `--set a.b=v` options (`decision-nav run`, `demo`, `replay`;
        `stack.apps.commands.add_config_args`), absent ones read as not given."""
        return cls.load(getattr(args, "config", None), getattr(args, "set", None) or ())

    def components(self) -> ComponentConfigs:
        """The component sections, as RunConfig carries them (a plain ComponentConfigs)."""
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

    def run_config(self, bus: BusConfig | None = None) -> RunConfig:
        """The RunConfig of this tree (the bus logs in from the credentials file unless `bus.auth` is false);
        `bus`: this session instead of the `bus` section's (a command that opens no launcher's session)."""
        if bus is None:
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
           "RunSection", "StackConfig", "StackSections"]
