"""The ArduCopter mode table and HEARTBEAT flags."""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from simulator.sitl.modes import (
    MODE_TRAITS,
    CopterMode,
    base_mode_flags,
    mode_from_number,
)

MAV = mavutil.mavlink


def test_numbers_are_arducopters() -> None:
    table = mavutil.mode_mapping_acm
    for mode in CopterMode:
        assert table[int(mode)] == mode.name


@pytest.mark.parametrize(
    ("number", "mode"),
    [(0, CopterMode.STABILIZE), (4.0, CopterMode.GUIDED), (9, CopterMode.LAND)],
)
def test_mode_from_number(number: float, mode: CopterMode) -> None:
    assert mode_from_number(number) is mode


@pytest.mark.parametrize("number", [2, 3, 7, 99, -1, 4.5, 1e9])
def test_modes_not_flown_here_are_none(number: float) -> None:
    assert mode_from_number(number) is None


def test_only_guided_takes_targets_and_take_off() -> None:
    takers = {
        m for m, t in MODE_TRAITS.items() if t.accepts_targets or t.allows_takeoff
    }
    assert takers == {CopterMode.GUIDED}


def test_rtl_and_land_cannot_be_armed_in() -> None:
    assert not MODE_TRAITS[CopterMode.RTL].allows_arming
    assert not MODE_TRAITS[CopterMode.LAND].allows_arming
    assert MODE_TRAITS[CopterMode.GUIDED].allows_arming


def test_position_modes_need_a_position() -> None:
    needing = {m for m, t in MODE_TRAITS.items() if t.requires_position}
    assert needing == {CopterMode.GUIDED, CopterMode.LOITER, CopterMode.RTL}


def test_base_mode_flags() -> None:
    disarmed = base_mode_flags(CopterMode.STABILIZE, armed=False)
    assert disarmed & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not disarmed & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    assert not disarmed & MAV.MAV_MODE_FLAG_GUIDED_ENABLED
    guided = base_mode_flags(CopterMode.GUIDED, armed=True)
    assert guided & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    assert guided & MAV.MAV_MODE_FLAG_GUIDED_ENABLED


def test_mirrored_mavlink_values_match_pymavlink() -> None:
    from simulator.sitl.wire import MavResult, Severity, SystemStatus

    for result in MavResult:
        assert getattr(MAV, f"MAV_RESULT_{result.name}") == result
    for severity in Severity:
        assert getattr(MAV, f"MAV_SEVERITY_{severity.name}") == severity
    for state in SystemStatus:
        assert getattr(MAV, f"MAV_STATE_{state.name}") == state
