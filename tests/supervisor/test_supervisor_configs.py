"""The supervisor's config dataclasses refuse bad values with one ConfigError line naming field and value."""

from __future__ import annotations

import math

import pytest

from core.config import ConfigError, from_dict
from supervisor.backends.sim import SimBackendConfig
from supervisor.backends.spot import SpotConfig
from supervisor.emulator.config import EmulatorConfig


@pytest.mark.parametrize(("cls", "field", "value"), [
    (SpotConfig, "hostname", ""),
    (SpotConfig, "port", 70000),
    (SpotConfig, "port", 0),
    (SpotConfig, "max_duration_s", 5.0),
    (SpotConfig, "rpc_timeout_s", math.nan),
    (SpotConfig, "camera", "kinect"),
    (EmulatorConfig, "port", -1),
    (EmulatorConfig, "physics_rate_hz", 0.5),
    (EmulatorConfig, "camera_rate_hz", math.inf),
    (EmulatorConfig, "image_sources", ()),
    (EmulatorConfig, "username", ""),
    (SimBackendConfig, "max_duration_s", 0),
    (SimBackendConfig, "camera_rate_hz", True),
])
def test_bad_values_name_the_field(cls, field, value):
    with pytest.raises(ConfigError, match=rf"^{cls.__name__}\.{field} = ") as err:
        cls(**{field: value})
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match=rf"^robot\.yaml: {field} = "):  # from a file: the file and the field
        from_dict(cls, {field: value}, "robot.yaml")


def test_defaults_are_valid():
    assert SpotConfig().port is None and EmulatorConfig().port == 0 and SimBackendConfig().max_duration_s == 0.6
