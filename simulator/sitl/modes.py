"""ArduCopter's flight modes as this SITL knows them, and the HEARTBEAT flags.

ArduCopter reports its flight mode as the HEARTBEAT's ``custom_mode`` number
(``Copter::Mode::Number``); ground stations such as pymavlink's ``mavutil`` map the
number to a name with the ArduCopter table (``mode_mapping_acm``). The SITL flies
five of them; any other number is refused the way ArduCopter refuses a mode it was
built without (``MAV_RESULT_FAILED``).

Leaf module: stdlib only.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = [
    "MODE_TRAITS",
    "CopterMode",
    "ModeTraits",
    "base_mode_flags",
    "mode_from_number",
]

# MAV_MODE_FLAG bits (MAVLink common.xml), kept here so this module stays a leaf.
FLAG_CUSTOM_MODE_ENABLED = 1
FLAG_GUIDED_ENABLED = 8
FLAG_STABILIZE_ENABLED = 16
FLAG_MANUAL_INPUT_ENABLED = 64
FLAG_SAFETY_ARMED = 128


class CopterMode(enum.IntEnum):
    """ArduCopter ``custom_mode`` numbers of the modes the SITL flies."""

    STABILIZE = 0
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9


@dataclass(frozen=True)
class ModeTraits:
    """What a mode allows, as ArduCopter's ``Mode`` subclasses declare it."""

    requires_position: bool
    """``requires_GPS()``: entering needs a position estimate (EKF ready)."""
    allows_arming: bool
    """``allows_arming()``: the vehicle may be armed in this mode."""
    is_guided: bool
    """Sets ``MAV_MODE_FLAG_GUIDED_ENABLED`` in the HEARTBEAT (``in_guided_mode``)."""
    accepts_targets: bool
    """Honours SET_POSITION_TARGET_LOCAL_NED and SET_ATTITUDE_TARGET."""
    allows_takeoff: bool
    """Honours MAV_CMD_NAV_TAKEOFF (only GUIDED here: the SITL has no pilot)."""


MODE_TRAITS: dict[CopterMode, ModeTraits] = {
    CopterMode.STABILIZE: ModeTraits(
        requires_position=False,
        allows_arming=True,
        is_guided=False,
        accepts_targets=False,
        allows_takeoff=False,
    ),
    CopterMode.GUIDED: ModeTraits(
        requires_position=True,
        allows_arming=True,
        is_guided=True,
        accepts_targets=True,
        allows_takeoff=True,
    ),
    CopterMode.LOITER: ModeTraits(
        requires_position=True,
        allows_arming=True,
        is_guided=False,
        accepts_targets=False,
        allows_takeoff=False,
    ),
    CopterMode.RTL: ModeTraits(
        requires_position=True,
        allows_arming=False,
        is_guided=False,
        accepts_targets=False,
        allows_takeoff=False,
    ),
    CopterMode.LAND: ModeTraits(
        requires_position=False,
        allows_arming=False,
        is_guided=False,
        accepts_targets=False,
        allows_takeoff=False,
    ),
}
"""The mode table (ArduCopter 4.x ``mode_*.h``; LAND may fly without a position)."""


def mode_from_number(number: int | float) -> CopterMode | None:
    """The mode of an ArduCopter ``custom_mode`` number, or None if not flown here.

    Args:
        number: the custom mode, as sent in SET_MODE or ``param2`` of
            MAV_CMD_DO_SET_MODE (a float there; a non-integer value is no mode).
    """
    if isinstance(number, float):
        if not number.is_integer():
            return None
        number = int(number)
    try:
        return CopterMode(number)
    except ValueError:
        return None


def base_mode_flags(mode: CopterMode, armed: bool) -> int:
    """The HEARTBEAT ``base_mode`` ArduCopter reports for ``mode``.

    ArduCopter always sets custom-mode, stabilize and manual-input, adds guided in
    the guided modes and the safety-armed bit while the motors are armed
    (``GCS_MAVLINK_Copter::base_mode``).
    """
    flags = FLAG_CUSTOM_MODE_ENABLED | FLAG_STABILIZE_ENABLED
    flags |= FLAG_MANUAL_INPUT_ENABLED
    if MODE_TRAITS[mode].is_guided:
        flags |= FLAG_GUIDED_ENABLED
    if armed:
        flags |= FLAG_SAFETY_ARMED
    return flags
