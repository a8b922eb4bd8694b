"""PARAM_SET as the SITL applies it: ArduCopter's names, ranges and integer rules."""

from __future__ import annotations

import math

import pytest

from simulator.sitl.config import AutopilotConfig, GcsFailsafeAction
from simulator.sitl.parameters import WRITABLE, apply_parameter, parameters_for


def _values(config: AutopilotConfig) -> dict[str, float]:
    return {p.name: p.value for p in parameters_for(1, config)}


def test_published_values_follow_the_configuration() -> None:
    config = AutopilotConfig(
        gcs_sysid=245,
        guided_options=8,
        gcs_failsafe_action=GcsFailsafeAction.RTL,
    )
    values = _values(config)
    assert values["MAV_GCS_SYSID"] == 245
    assert values["GUID_OPTIONS"] == 8
    assert values["FS_GCS_ENABLE"] == 1
    assert _values(AutopilotConfig(gcs_failsafe=False))["FS_GCS_ENABLE"] == 0


def test_every_writable_parameter_is_published() -> None:
    assert set(WRITABLE) <= set(_values(AutopilotConfig()))


@pytest.mark.parametrize(
    ("name", "value", "field", "expected"),
    [
        ("MAV_GCS_SYSID", 245.0, "gcs_sysid", 245),
        ("MAV_GCS_SYSID", 244.999, "gcs_sysid", 245),  # AP_Param's nudge
        ("MAV_GCS_SYSID", 1.0, "gcs_sysid", 1),
        ("GUID_OPTIONS", 8.0, "guided_options", 8),
        ("GUID_OPTIONS", 8.7, "guided_options", 8),  # truncated
        ("FS_GCS_TIMEOUT", 2.0, "gcs_timeout_s", 2.0),
        ("FS_GCS_TIMEOUT", 120.0, "gcs_timeout_s", 120.0),
        ("GUID_TIMEOUT", 0.1, "guided_velocity_timeout_s", 0.1),
        ("GUID_TIMEOUT", 5.0, "guided_attitude_timeout_s", 5.0),
        ("FS_GCS_ENABLE", 0.0, "gcs_failsafe", False),
        ("FS_GCS_ENABLE", 1.0, "gcs_failsafe_action", GcsFailsafeAction.RTL),
    ],
)
def test_writable_values(name: str, value: float, field: str, expected: object) -> None:
    config = apply_parameter(AutopilotConfig(), name, value)
    assert config is not None
    assert getattr(config, field) == expected
    assert _values(config)[name] == pytest.approx(float(expected))  # type: ignore[arg-type]


def test_land_action_switches_the_failsafe_back_on() -> None:
    off = AutopilotConfig(gcs_failsafe=False, gcs_failsafe_action=GcsFailsafeAction.RTL)
    config = apply_parameter(off, "FS_GCS_ENABLE", 5.0)
    assert config is not None
    assert config.gcs_failsafe
    assert config.gcs_failsafe_action == GcsFailsafeAction.LAND


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("MAV_GCS_SYSID", 0.0),
        ("MAV_GCS_SYSID", 256.0),
        ("GUID_OPTIONS", -1.0),
        ("GUID_OPTIONS", 256.0),
        ("FS_GCS_TIMEOUT", 1.9),
        ("FS_GCS_TIMEOUT", 121.0),
        ("GUID_TIMEOUT", 0.05),
        ("GUID_TIMEOUT", 5.5),
        ("FS_GCS_ENABLE", 2.0),
        ("FS_GCS_ENABLE", 7.0),
        ("FS_GCS_ENABLE", -1.0),
        ("GUID_TIMEOUT", math.nan),
        ("FS_GCS_TIMEOUT", math.inf),
        ("MAV_GCS_SYSID", -math.inf),
        ("RTL_ALT", 3000.0),  # read-only here
        ("SYSID_THISMAV", 7.0),
        ("NO_SUCH_PARAM", 1.0),
    ],
)
def test_refused_values(name: str, value: float) -> None:
    assert apply_parameter(AutopilotConfig(), name, value) is None


def test_the_names_are_arducopter_4_7s():
    """As the reference ArduCopter (4.7): the old names are unknown parameters."""
    values = set(_values(AutopilotConfig()))
    assert {"MAV_SYSID", "MAV_GCS_SYSID"} <= values
    assert not {"SYSID_THISMAV", "SYSID_MYGCS"} & values
