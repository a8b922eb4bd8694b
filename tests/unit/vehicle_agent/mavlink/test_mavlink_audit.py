"""The audit of the autopilot's failsafe parameters before the agent flies."""

import pytest

from vehicle_agent.backends.mavlink.audit import PARAMETERS, audit

SAFE = {
    "MAV_GCS_SYSID": 245.0,
    "SYSID_MYGCS": None,
    "FS_GCS_ENABLE": 5.0,
    "FS_GCS_TIMEOUT": 5.0,
    "GUID_TIMEOUT": 3.0,
    "GUID_OPTIONS": 0.0,
    "FS_EKF_ACTION": 1.0,
    "RTL_ALT": 1500.0,
    "BATT_FS_LOW_ACT": 2.0,
    "BATT_FS_CRT_ACT": 1.0,
    "BATT_LOW_VOLT": 10.5,
    "BATT_CRT_VOLT": 10.0,
}


def _audit(attitude: bool = False, **changes: float | None):
    values = {**SAFE, **changes}
    assert set(values) == set(PARAMETERS)
    return audit(values, 245, attitude, 30.0)


def test_arducopters_safe_setup_passes():
    verdict = _audit()
    assert verdict.refusals == []
    assert verdict.warnings == []
    # the older name serves as well
    assert _audit(MAV_GCS_SYSID=None, SYSID_MYGCS=245.0).refusals == []


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({"FS_GCS_ENABLE": 0.0}, "FS_GCS_ENABLE is 0"),
        ({"MAV_GCS_SYSID": 255.0}, "MAV_GCS_SYSID is 255, not this agent's"),
        ({"MAV_GCS_SYSID": None, "SYSID_MYGCS": 1.0}, "SYSID_MYGCS is 1"),
        ({"FS_GCS_TIMEOUT": 30.0}, "FS_GCS_TIMEOUT is 30 s"),
        ({"GUID_TIMEOUT": 10.0}, "GUID_TIMEOUT is 10 s"),
        ({"FS_EKF_ACTION": 0.0}, "FS_EKF_ACTION is 0"),
        ({"RTL_ALT": 5000.0}, "RTL_ALT is 50 m"),
    ],
)
def test_values_that_keep_a_failsafe_from_acting_are_refused(changes, reason):
    refusals = _audit(**changes).refusals
    assert len(refusals) == 1
    assert reason in refusals[0]


def test_the_attitude_interface_needs_thrust_as_thrust():
    assert "GUID_OPTIONS is 0" in _audit(attitude=True).refusals[0]
    assert _audit(attitude=True, GUID_OPTIONS=8.0).refusals == []


def test_what_cannot_be_read_or_only_weakens_a_backstop_is_a_warning():
    verdict = _audit(
        MAV_GCS_SYSID=None,
        FS_GCS_ENABLE=None,
        BATT_FS_LOW_ACT=0.0,
        BATT_FS_CRT_ACT=0.0,
        BATT_LOW_VOLT=0.0,
    )
    assert verdict.refusals == []
    assert len(verdict.warnings) == 4
    assert any("only its voltage" in w for w in verdict.warnings)
    assert any("only the agent's battery failsafe" in w for w in verdict.warnings)
