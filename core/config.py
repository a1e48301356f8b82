"""Config values a user writes (YAML files, `--set a.b=v`): one error type, one check, dataclasses from dicts.

`check` validates one field; `from_dict` builds a (nested) config dataclass from a mapping and turns
every mistake (unknown key, wrong type, a `__post_init__` error) into one `ConfigError` line naming the
file and the dotted field path; `apply_overrides` applies `a.b=value` strings to a mapping; `load_yaml`
reads a mapping from a file. PyYAML is imported only where YAML is read.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from pathlib import Path
from typing import Any

from core.errors import UserError


class ConfigError(UserError, ValueError):
    """A configuration value a user can fix; the message is one line naming the field and the value.

    Also a ValueError, so callers that caught the bare ValueErrors of the configs still catch it.
    """


def check(ok: bool, owner: str, field: str, value: Any, expect: str) -> None:
    """ConfigError `owner.field = value: expect` unless `ok`."""
    if not ok:
        raise ConfigError(f"{owner}.{field} = {value!r}: {expect}")


def _hints(cls: type) -> dict[str, Any]:
    """The resolved field annotations of `cls` ({} when they cannot be resolved)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # names only imported for type checking: no type checks for this class
        return {}


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _type_name(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def _convert(value: Any, hint: Any, default: Any, path: str, where: str) -> Any:
    """`value` as the field's type: nested dataclasses built, lists as tuples; ConfigError for a wrong type."""
    nested = hint if dataclasses.is_dataclass(hint) else type(default) if dataclasses.is_dataclass(default) else None
    if nested is not None and isinstance(value, dict):
        return _build(nested, value, path, where)
    if nested is not None and not isinstance(value, nested | str):  # a str: a name the class converts itself
        raise ConfigError(f"{where}: {path} = {value!r}: expected a mapping of {nested.__name__} fields")
    if hint is None:  # unresolved annotation: lists become tuples where the default is one
        return tuple(value) if isinstance(value, list) and isinstance(default, tuple) else value
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _convert(value, arg, default, path, where)
            except ConfigError as err:
                errors.append(err)
        raise errors[0] if len(errors) == 1 else _wrong(value, hint, path, where)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise _wrong(value, hint, path, where)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], None, f"{path}[{i}]", where) for i, v in enumerate(value))
        if args and len(args) != len(value):
            raise ConfigError(f"{where}: {path} = {value!r}: expected {len(args)} values")
        return tuple(_convert(v, a, None, f"{path}[{i}]", where) for i, (v, a) in enumerate(zip(args, value)))
    if hint is Any or origin is not None or not isinstance(hint, type):
        return value
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if nested is not None:
        return value  # MapConfig.walk: "spot"
    if not isinstance(value, hint) or (hint is int and isinstance(value, bool)):
        raise _wrong(value, hint, path, where)
    return value


def _wrong(value: Any, hint: Any, path: str, where: str) -> ConfigError:
    return ConfigError(f"{where}: {path} = {value!r}: expected {_type_name(hint)}")


def _build(cls: type, data: Any, path: str, where: str):
    label = path or cls.__name__
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: {label} = {data!r}: expected a mapping of {cls.__name__} fields")
    known = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(str(k) for k in data if k not in known)
    if unknown:
        raise ConfigError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
                          f"{', '.join(f'{path}.{k}' if path else k for k in unknown)}; "
                          f"valid keys{' of ' + path if path else ''}: {', '.join(known)}")
    hints = _hints(cls)
    kwargs = {name: _convert(value, hints.get(name), _default(known[name]), f"{path}.{name}" if path else name, where)
              for name, value in data.items()}
    try:
        return cls(**kwargs)
    except (UserError, ValueError, TypeError) as err:
        raise _located(err, cls, data, path, where) from None


def _located(err: Exception, cls: type, data: dict, path: str, where: str) -> ConfigError:
    """`err` of `cls(**data)` as one line naming `where`, the dotted field and its value where it names one."""
    message = " ".join(str(err).split())
    if message.startswith(f"{where}: "):
        return ConfigError(message)
    m = re.match(r"^\w+\.(\w+) = .*?: (.*)$", message)  # check()'s own form: keep the expectation only
    if m and m.group(1) in data:
        dotted = f"{path}.{m.group(1)}" if path else m.group(1)
        return ConfigError(f"{where}: {dotted} = {data[m.group(1)]!r}: {m.group(2)}")
    m = re.search(rf"\b{re.escape(cls.__name__)}\.(\w+)", message)
    if m and m.group(1) in data:
        dotted = f"{path}.{m.group(1)}" if path else m.group(1)
        return ConfigError(f"{where}: {dotted} = {data[m.group(1)]!r}: {message}")
    return ConfigError(f"{where}: {path or cls.__name__}: {message}")


def from_dict(cls: type, data: Any, where: str):
    """An instance of the dataclass `cls` from the mapping `data` (read from `where`, e.g. a file name).

    Nested dataclass fields are built from nested mappings, lists become tuples; an unknown key (the
    valid ones are listed), a value of the wrong type, or an error of the class's `__post_init__` is one
    ConfigError line naming `where` and the dotted field path.
    """
    return _build(cls, data, "", where)


def apply_overrides(data: dict, overrides: typing.Iterable[str], where: str = "--set") -> dict:
    """A copy of `data` with each `a.b=value` applied (value parsed as YAML: `1`, `true`, `[a, b]`, `null`);
    ConfigError for a malformed override or a path whose keys `data` does not have (the valid ones are listed)."""
    import copy

    import yaml

    out = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = str(item).partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise ConfigError(f"{where} {item!r}: expected KEY.PATH=VALUE, e.g. planner.walk_speed_mps=1.2")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ConfigError(f"{where} {item!r}: the value is not YAML: {' '.join(str(err).split())}") from None
        node = out
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                at = ".".join(parts[:i])
                valid = ", ".join(map(str, node)) if isinstance(node, dict) else "none (not a section)"
                raise ConfigError(f"{where} {item!r}: unknown key {'.'.join(parts[:i + 1])}; "
                                  f"valid keys{' of ' + at if at else ''}: {valid}")
            if i == len(parts) - 1:
                node[part] = value
            else:
                node = node[part]
    return out


def merge(base: dict, extra: dict) -> dict:
    """`base` with `extra` laid over it, mapping into mapping (keys `base` lacks are kept, for the checks)."""
    out = dict(base)
    for key, value in extra.items():
        out[key] = merge(out[key], value) if isinstance(out.get(key), dict) and isinstance(value, dict) else value
    return out


def load_yaml(path: str | Path) -> dict:
    """The mapping in the YAML file `path` (an empty file: {}); ConfigError for a missing or broken file."""
    import yaml

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"{p}: cannot read the config file: {err.strerror or err}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ConfigError(f"{p}: not a YAML file: {' '.join(str(err).split())}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of sections at the top, got {type(data).__name__}")
    return data


__all__ = ["ConfigError", "apply_overrides", "check", "from_dict", "load_yaml", "merge"]
