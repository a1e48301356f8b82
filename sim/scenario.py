"""Scenario files: YAML that fixes a task's world and trial conditions (schema in docs/sim.md).

```yaml
task: blindspot            # required: a task name
name: blindspot-night      # optional, defaults to the file name
description: free text     # optional
params:                    # optional: the task's parameters (unknown keys are errors)
  lighting: night
  n_baskets: 5
session:                   # optional: SessionConfig fields (dt_s, camera, spot, odometry, fix)
  camera: {width: 64, height: 64}
```
Each task declares its parameters as `Param`s (type, range, default). A `range` parameter takes a
number or `[lo, hi]` (sampled uniformly per episode); a `choice` one takes a name or a list of names
(one drawn per episode).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from sim.config import CameraConfig, FixConfig, OdometryConfig, SessionConfig, SpotBodyConfig
from sim.errors import ScenarioError, SimError

SCENARIO_DIR = Path(__file__).parent / "scenarios"


@dataclass(frozen=True)
class Param:
    """One scenario parameter: kind float | int | range | choice | bool, bounds, default, help."""

    kind: str
    default: object
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    help: str = ""

    def validate(self, key: str, value: object) -> object:
        where = f"params.{key}"
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ScenarioError(f"{where} = {value!r}: must be true or false")
            return value
        if self.kind == "choice":
            values = [value] if isinstance(value, str) else value
            if not isinstance(values, list) or not values or not all(isinstance(v, str) for v in values):
                raise ScenarioError(f"{where} = {value!r}: must be a name or a list of names of {list(self.choices)}")
            bad = [v for v in values if v not in self.choices]
            if bad:
                raise ScenarioError(f"{where} = {value!r}: unknown {bad}; valid: {', '.join(self.choices)}")
            return value
        if self.kind == "range":
            pair = value if isinstance(value, list) else [value, value]
            if len(pair) != 2 or not all(_is_num(v) for v in pair) or pair[0] > pair[1]:
                raise ScenarioError(f"{where} = {value!r}: must be a number or [lo, hi] with lo <= hi")
            for v in pair:
                self._bounds(where, value, v)
            return [float(pair[0]), float(pair[1])]
        if self.kind == "int":
            if not isinstance(value, int) or isinstance(value, bool):
                raise ScenarioError(f"{where} = {value!r}: must be an integer")
            self._bounds(where, value, value)
            return value
        if not _is_num(value):
            raise ScenarioError(f"{where} = {value!r}: must be a number")
        self._bounds(where, value, value)
        return float(value)

    def _bounds(self, where: str, shown: object, v: float) -> None:
        if (self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi):
            raise ScenarioError(f"{where} = {shown!r}: out of range [{self.lo}, {self.hi}]")


def _is_num(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass
class Scenario:
    """A validated scenario: task name, full parameter dict (defaults filled), session config."""

    task: str
    name: str
    params: dict
    session: SessionConfig = field(default_factory=SessionConfig)
    description: str = ""

    def sample(self, key: str, rng: np.random.Generator):
        """Draw a per-episode value of a range or choice parameter (plain values are returned as is)."""
        v = self.params[key]
        if isinstance(v, list) and v and isinstance(v[0], str):
            return v[int(rng.integers(len(v)))]
        if isinstance(v, list):
            return float(v[0]) if v[0] == v[1] else float(rng.uniform(v[0], v[1]))
        return v


_TOP_KEYS = ("task", "name", "description", "params", "session")
_SESSION_SUB = {"spot": SpotBodyConfig, "camera": CameraConfig, "odometry": OdometryConfig, "fix": FixConfig}


def session_from_dict(d: dict | None, base: SessionConfig | None = None) -> SessionConfig:
    """A SessionConfig from a (partial) dict, on top of `base`; errors name the key."""
    base = base or SessionConfig()
    if not d:
        return base
    if not isinstance(d, dict):
        raise ScenarioError(f"session = {d!r}: must be a mapping")
    names = [f.name for f in dataclasses.fields(SessionConfig)]
    kw = {}
    for key, value in d.items():
        if key not in names:
            raise ScenarioError(f"session.{key}: unknown key; valid: {', '.join(names)}")
        if key in _SESSION_SUB:
            cls = _SESSION_SUB[key]
            sub_names = [f.name for f in dataclasses.fields(cls)]
            if not isinstance(value, dict):
                raise ScenarioError(f"session.{key} = {value!r}: must be a mapping")
            for k in value:
                if k not in sub_names:
                    raise ScenarioError(f"session.{key}.{k}: unknown key; valid: {', '.join(sub_names)}")
            kw[key] = dataclasses.replace(getattr(base, key), **value)
        else:
            kw[key] = value
    try:
        return dataclasses.replace(base, **kw)
    except SimError as err:
        raise ScenarioError(f"session: {err}") from err
    except TypeError as err:
        raise ScenarioError(f"session: {err}") from err


def validate(raw: dict, schema: dict[str, Param], task: str, name: str = "") -> Scenario:
    """Check a raw scenario dict against a task's parameter schema; fill in defaults."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario {name or ''}: must be a mapping, got {type(raw).__name__}")
    for key in raw:
        if key not in _TOP_KEYS:
            raise ScenarioError(f"scenario {name}: unknown key {key!r}; valid: {', '.join(_TOP_KEYS)}")
    params_raw = raw.get("params") or {}
    if not isinstance(params_raw, dict):
        raise ScenarioError(f"scenario {name}: params must be a mapping")
    params = {}
    for key, value in params_raw.items():
        if key not in schema:
            raise ScenarioError(
                f"scenario {name}: unknown parameter params.{key} for task {task}; valid: {', '.join(sorted(schema))}"
            )
        params[key] = schema[key].validate(key, value)
    for key, p in schema.items():
        if key not in params:
            params[key] = p.validate(key, p.default)
    session = session_from_dict(raw.get("session"))
    return Scenario(task, str(raw.get("name") or name or task), params, session, str(raw.get("description", "")))


def load_raw(source: str | Path | dict) -> tuple[dict, str]:
    """A raw scenario dict and its name from a dict, a YAML path, or a bundled scenario name."""
    if isinstance(source, dict):
        return source, str(source.get("name", ""))
    path = Path(source)
    if not path.suffix and not path.exists():
        bundled = SCENARIO_DIR / f"{source}.yaml"
        if not bundled.exists():
            names = ", ".join(bundled_scenarios())
            raise ScenarioError(f"scenario {source!r}: no such file or bundled scenario; bundled: {names}")
        path = bundled
    if not path.exists():
        raise ScenarioError(f"scenario file {path}: not found")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ScenarioError(f"scenario file {path}: not valid YAML: {err}") from err
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario file {path}: must hold a mapping")
    return raw, path.stem


def bundled_scenarios() -> list[str]:
    """Names of the scenario files shipped in sim/scenarios/."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
