"""Decoding of GUIDED-mode targets: the type masks ArduCopter honours.

ArduCopter (``GCS_MAVLINK_Copter::handle_message_set_position_target_local_ned``
and ``..._set_attitude_target``) acts on a target only when its type mask names a
combination it implements; anything else is dropped without an answer. This SITL
implements the velocity-only local target (all three velocity axes used, position
and acceleration ignored, yaw or yaw rate optional) and the attitude-and-thrust
target; every other mask, a frame it does not know or a non-finite value decode to
``None``, and the caller ignores the message, as ArduCopter does.

Leaf module: stdlib only; the values arrive as plain numbers from the link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "AttitudeTarget",
    "VelocityTarget",
    "decode_attitude_target",
    "decode_velocity_target",
    "quaternion_to_euler",
]

# POSITION_TARGET_TYPEMASK (MAVLink common.xml)
POS_X_IGNORE = 1
POS_Y_IGNORE = 2
POS_Z_IGNORE = 4
VEL_X_IGNORE = 8
VEL_Y_IGNORE = 16
VEL_Z_IGNORE = 32
ACC_X_IGNORE = 64
ACC_Y_IGNORE = 128
ACC_Z_IGNORE = 256
FORCE_SET = 512
YAW_IGNORE = 1024
YAW_RATE_IGNORE = 2048

POSITION_IGNORE = POS_X_IGNORE | POS_Y_IGNORE | POS_Z_IGNORE
VELOCITY_IGNORE = VEL_X_IGNORE | VEL_Y_IGNORE | VEL_Z_IGNORE
ACCELERATION_IGNORE = ACC_X_IGNORE | ACC_Y_IGNORE | ACC_Z_IGNORE
VELOCITY_ONLY_MASK = (
    POSITION_IGNORE | ACCELERATION_IGNORE | YAW_IGNORE | YAW_RATE_IGNORE
)
"""0x0DC7 = 3527: the usual "velocity only, keep heading" mask."""

# MAV_FRAME (MAVLink common.xml)
FRAME_LOCAL_NED = 1
FRAME_LOCAL_OFFSET_NED = 7
FRAME_BODY_NED = 8
FRAME_BODY_OFFSET_NED = 9
_WORLD_FRAMES = frozenset({FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED})
_BODY_FRAMES = frozenset({FRAME_BODY_NED, FRAME_BODY_OFFSET_NED})

# ATTITUDE_TARGET_TYPEMASK (MAVLink common.xml)
BODY_ROLL_RATE_IGNORE = 1
BODY_PITCH_RATE_IGNORE = 2
BODY_YAW_RATE_IGNORE = 4
THROTTLE_IGNORE = 64
ATTITUDE_IGNORE = 128
BODY_RATES_IGNORE = (
    BODY_ROLL_RATE_IGNORE | BODY_PITCH_RATE_IGNORE | BODY_YAW_RATE_IGNORE
)


@dataclass(frozen=True)
class VelocityTarget:
    """A velocity target, decoded from SET_POSITION_TARGET_LOCAL_NED."""

    velocity_ned_mps: tuple[float, float, float]
    """Velocity [m/s]: north-east-down, or forward-right-down if ``body_frame``."""
    body_frame: bool
    """The velocity is relative to the vehicle's heading (MAV_FRAME_BODY_*)."""
    yaw_ned_rad: float | None
    """Heading to turn to, clockwise from north [rad], if given."""
    yaw_rate_ned_radps: float | None
    """Yaw rate, positive clockwise from above [rad/s], if given (and no yaw)."""


@dataclass(frozen=True)
class AttitudeTarget:
    """An attitude-and-thrust target, decoded from SET_ATTITUDE_TARGET."""

    roll_rad: float
    """Roll [rad], positive right side down."""
    pitch_rad: float
    """Pitch [rad], positive nose up."""
    yaw_ned_rad: float
    """Heading, clockwise from north [rad]."""
    yaw_rate_ned_radps: float | None
    """Body yaw rate [rad/s] when the mask asks for it instead of the heading."""
    thrust: float
    """Thrust 0..1 (ArduCopter reads it as a climb rate, 0.5 = hold)."""


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def decode_velocity_target(
    type_mask: int,
    frame: int,
    velocity_ned_mps: Sequence[float],
    yaw_rad: float,
    yaw_rate_radps: float,
) -> VelocityTarget | None:
    """Decode a SET_POSITION_TARGET_LOCAL_NED into a velocity target, or None.

    Args:
        type_mask: the POSITION_TARGET_TYPEMASK bits of the message.
        frame: its ``coordinate_frame`` (MAV_FRAME).
        velocity_ned_mps: its ``(vx, vy, vz)`` [m/s].
        yaw_rad: its ``yaw`` [rad].
        yaw_rate_radps: its ``yaw_rate`` [rad/s].

    Returns:
        The target, or None for a mask other than velocity-only (position and
        acceleration ignored, all three velocities used), an unknown frame or a
        non-finite value: ArduCopter drops those without a reply.
    """
    if frame not in _WORLD_FRAMES and frame not in _BODY_FRAMES:
        return None
    if type_mask & POSITION_IGNORE != POSITION_IGNORE:
        return None
    if type_mask & ACCELERATION_IGNORE != ACCELERATION_IGNORE:
        return None
    if type_mask & VELOCITY_IGNORE:
        return None
    if len(velocity_ned_mps) != 3 or not _finite(velocity_ned_mps):
        return None
    use_yaw = not type_mask & YAW_IGNORE
    use_yaw_rate = not type_mask & YAW_RATE_IGNORE and not use_yaw
    if (use_yaw and not math.isfinite(yaw_rad)) or (
        use_yaw_rate and not math.isfinite(yaw_rate_radps)
    ):
        return None
    vx, vy, vz = (float(v) for v in velocity_ned_mps)
    return VelocityTarget(
        velocity_ned_mps=(vx, vy, vz),
        body_frame=frame in _BODY_FRAMES,
        yaw_ned_rad=float(yaw_rad) if use_yaw else None,
        yaw_rate_ned_radps=float(yaw_rate_radps) if use_yaw_rate else None,
    )


def quaternion_to_euler(
    q_wxyz: Sequence[float],
) -> tuple[float, float, float] | None:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of a body-to-NED quaternion.

    Returns:
        The angles, or None for a non-finite or (near) zero quaternion.
    """
    if len(q_wxyz) != 4 or not _finite(q_wxyz):
        return None
    norm = math.sqrt(sum(v * v for v in q_wxyz))
    if norm < 1e-3:
        return None
    w, x, y, z = (v / norm for v in q_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def decode_attitude_target(
    type_mask: int,
    q_wxyz: Sequence[float],
    body_yaw_rate_radps: float,
    thrust: float,
) -> AttitudeTarget | None:
    """Decode a SET_ATTITUDE_TARGET into an attitude target, or None.

    As ArduCopter's ``handle_message_set_attitude_target`` (4.x): the thrust must be
    given, and the three body rates all given or all ignored; a mask that gives
    some rates and ignores others is "ill-defined" to it and dropped (our agent once
    sent 3, roll and pitch rates ignored, yaw rate given, and real ArduCopter never
    flew it). With all three rates given, the body yaw rate replaces the
    quaternion's heading (roll and pitch rates are not imitated); with none, the
    quaternion's yaw is the heading target.

    Returns:
        The target, thrust clamped to 0..1; None (ArduCopter re-initialises GUIDED)
        when the mask ignores the thrust or the attitude (rate-only targets are not
        imitated), gives only some body rates, or for a degenerate quaternion or a
        non-finite value.
    """
    if type_mask & (ATTITUDE_IGNORE | THROTTLE_IGNORE):
        return None
    rates_ignored = type_mask & BODY_RATES_IGNORE
    if rates_ignored not in (0, BODY_RATES_IGNORE):
        return None
    euler = quaternion_to_euler(q_wxyz)
    if euler is None or not math.isfinite(thrust):
        return None
    use_yaw_rate = rates_ignored == 0
    if use_yaw_rate and not math.isfinite(body_yaw_rate_radps):
        return None
    roll, pitch, yaw = euler
    return AttitudeTarget(
        roll_rad=roll,
        pitch_rad=pitch,
        yaw_ned_rad=yaw,
        yaw_rate_ned_radps=float(body_yaw_rate_radps) if use_yaw_rate else None,
        thrust=min(1.0, max(0.0, float(thrust))),
    )
