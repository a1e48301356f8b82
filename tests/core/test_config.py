"""core.config: the one check, dataclasses from dicts, overrides; every error one ConfigError line."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from core.config import ConfigError, apply_overrides, check, from_dict, load_yaml
from core.errors import UserError


@dataclass(frozen=True)
class Inner:
    speed: float = 1.0
    names: tuple[str, ...] = ("a",)

    def __post_init__(self) -> None:
        check(self.speed > 0, "Inner", "speed", self.speed, "expected a number > 0")


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    label: str | None = None
    count: int = 0


def test_check_is_one_user_error_line():
    with pytest.raises(ConfigError, match=r"^Inner.speed = -1: expected a number > 0$") as err:
        check(False, "Inner", "speed", -1, "expected a number > 0")
    assert isinstance(err.value, UserError) and isinstance(err.value, ValueError)
    check(True, "Inner", "speed", 1, "unused")


def test_from_dict_nested_and_tuples():
    got = from_dict(Outer, {"inner": {"speed": 2, "names": ["x", "y"]}, "label": "l"}, "f.yaml")
    assert got == Outer(Inner(2.0, ("x", "y")), "l") and isinstance(got.inner.speed, float)
    assert from_dict(Outer, {}, "f.yaml") == Outer()


@pytest.mark.parametrize("data, pattern", [
    ({"inner": {"sped": 1}}, r"^f.yaml: unknown key inner.sped; valid keys of inner: speed, names$"),
    ({"lable": 1}, r"^f.yaml: unknown key lable; valid keys: inner, label, count$"),
    ({"count": "3"}, r"^f.yaml: count = '3': expected int$"),
    ({"count": True}, r"^f.yaml: count = True: expected int$"),
    ({"inner": {"names": "ab"}}, r"^f.yaml: inner.names = 'ab': expected tuple"),
    ({"inner": {"names": [1]}}, r"^f.yaml: inner.names\[0\] = 1: expected str$"),
    ({"inner": {"speed": -2}}, r"^f.yaml: inner.speed = -2: expected a number > 0$"),
    ({"inner": 3}, r"^f.yaml: inner = 3: expected a mapping of Inner fields$"),
])
def test_from_dict_errors_are_one_line(data, pattern):
    with pytest.raises(ConfigError, match=pattern) as err:
        from_dict(Outer, data, "f.yaml")
    assert "\n" not in str(err.value)


def test_apply_overrides():
    data = {"inner": {"speed": 1.0, "names": ["a"]}, "label": None}
    got = apply_overrides(data, ["inner.speed=2.5", "inner.names=[b, c]", "label=hi"])
    assert got == {"inner": {"speed": 2.5, "names": ["b", "c"]}, "label": "hi"} and data["inner"]["speed"] == 1.0
    with pytest.raises(ConfigError, match=r"unknown key inner.sped; valid keys of inner: speed, names"):
        apply_overrides(data, ["inner.sped=1"])
    with pytest.raises(ConfigError, match=r"unknown key label.x"):
        apply_overrides(data, ["label.x=1"])
    with pytest.raises(ConfigError, match=r"expected KEY.PATH=VALUE"):
        apply_overrides(data, ["inner.speed"])


def test_load_yaml(tmp_path: Path):
    (tmp_path / "a.yaml").write_text("inner: {speed: 3}\n")
    assert load_yaml(tmp_path / "a.yaml") == {"inner": {"speed": 3}}
    (tmp_path / "b.yaml").write_text("inner: [\n")
    (tmp_path / "c.yaml").write_text("- 1\n")
    for name, pattern in (("b.yaml", "not a YAML file"), ("c.yaml", "expected a mapping"), ("d.yaml", "cannot read")):
        with pytest.raises(ConfigError, match=pattern) as err:
            load_yaml(tmp_path / name)
        assert "\n" not in str(err.value)
