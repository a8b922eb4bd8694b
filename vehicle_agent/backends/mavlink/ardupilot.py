"""The MAVLink numbers the agent speaks to ArduCopter, each with its source.

Pure constants (no pymavlink): mode numbers, commands, type masks, flags and ids,
named as in MAVLink's ``common.xml`` and ArduPilot's documentation, so that the
backend's logic reads as the standard does and can be tested without a link.
The link tests check them against pymavlink's dialect.

Sources:

- Copter flight modes: ardupilot.org/copter/docs/parameters.html#fltmode1
  (``FLTMODE1`` values; ``Mode::Number`` in ArduCopter/mode.h).
- Guided mode and its MAVLink targets: ardupilot.org/dev/docs/copter-commands-in-
  guided-mode.html (SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET, the
  ``GUID_TIMEOUT`` of 3 s after which velocity/attitude control stops).
- ``GUID_OPTIONS`` bit 3 "SetAttitudeTarget interprets Thrust As Thrust":
  ardupilot.org/copter/docs/parameters.html#guid-options.
- The GCS failsafe (``FS_GCS_ENABLE``, ``FS_GCS_TIMEOUT``) watches heartbeats from
  the system id in ``SYSID_MYGCS`` (``MAV_GCS_SYSID`` from 4.7):
  ardupilot.org/copter/docs/gcs-failsafe.html.
- Forced arming/disarming with param2 = 21196: ardupilot.org/dev/docs/mavlink-arming-
  and-disarming.html.
- MAV_CMD, MAV_RESULT, MAV_FRAME, POSITION_TARGET_TYPEMASK, ATTITUDE_TARGET_TYPEMASK,
  ESTIMATOR_STATUS_FLAGS, GPS_FIX_TYPE, MAV_LANDED_STATE: mavlink.io/en/messages/
  common.html.
"""

import enum


class CopterMode(enum.IntEnum):
    """ArduCopter's custom_mode numbers (HEARTBEAT.custom_mode, DO_SET_MODE)."""

    STABILIZE = 0
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    BRAKE = 17
    SMART_RTL = 21


def mode_name(custom_mode: int) -> str:
    """ArduCopter's name of a mode number (``MODE_42`` for one we do not know)."""
    try:
        return CopterMode(custom_mode).name
    except ValueError:
        return f"MODE_{custom_mode}"


# MAV_CMD (common.xml)
MAV_CMD_NAV_TAKEOFF = 22
"""param7: altitude [m]; ArduCopter in GUIDED reads it above home."""
MAV_CMD_DO_SET_MODE = 176
"""param1: base mode flags (CUSTOM_MODE_ENABLED), param2: custom mode."""
MAV_CMD_COMPONENT_ARM_DISARM = 400
"""param1: 1 arm, 0 disarm; param2: 21196 forces (skips checks, disarms in air)."""
MAV_CMD_SET_MESSAGE_INTERVAL = 511
"""param1: message id, param2: interval [µs] (-1 stops, 0 default)."""
MAV_CMD_REQUEST_MESSAGE = 512
"""param1: message id: send it once."""

FORCE_ARM_DISARM = 21196.0
"""ArduPilot's magic param2 of MAV_CMD_COMPONENT_ARM_DISARM."""

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128


class MavResult(enum.IntEnum):
    """MAV_RESULT (COMMAND_ACK.result)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6


# Who we are and who the autopilot is.
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_COMP_ID_AUTOPILOT1 = 1
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_STATE_ACTIVE = 4
DEFAULT_AGENT_SYSTEM_ID = 245
"""The agent's own system id unless told otherwise; set ``MAV_GCS_SYSID`` to it for
ArduCopter's GCS failsafe to watch the agent's heartbeat."""
GCS_SYSID_PARAMS = ("MAV_GCS_SYSID", "SYSID_MYGCS")
"""The GCS failsafe's system id parameter: ArduPilot 4.7's name, then the older."""

# SET_POSITION_TARGET_LOCAL_NED
MAV_FRAME_LOCAL_NED = 1
VELOCITY_ONLY_MASK = 3527
"""0b0000110111000111: position, acceleration, yaw and yaw rate ignored."""
VELOCITY_YAW_RATE_MASK = 1479
"""0b0000010111000111: position, acceleration and yaw ignored; yaw rate used."""

MAV_PARAM_TYPE_REAL32 = 9
"""PARAM_SET's type: ArduPilot converts a float to the parameter's own type."""
FENCE_TYPE_ALT_MAX_CIRCLE = 3
"""FENCE_TYPE bits: a ceiling (FENCE_ALT_MAX) and a circle around home."""
FENCE_ACTION_LAND = 2
"""FENCE_ACTION: always land on a breach."""
FENCE_RADIUS_MIN_M = 30.0
"""ArduCopter's smallest FENCE_RADIUS [m]."""
FENCE_ALT_MAX_MIN_M = 10.0
"""ArduCopter's smallest FENCE_ALT_MAX [m]."""
SYS_STATUS_PREARM_CHECK = 1 << 28
"""SYS_STATUS sensor bit MAV_SYS_STATUS_PREARM_CHECK: healthy while the autopilot's
pre-arm checks pass."""

# SET_ATTITUDE_TARGET
ATTITUDE_BODY_RATES_IGNORE = 7
"""All three body rates ignored: the attitude quaternion (its yaw the heading) and
the thrust. ArduCopter takes the rates all or none; 3 (yaw rate alone) it drops."""

GUID_OPTIONS_THRUST_AS_THRUST = 8
"""GUID_OPTIONS bit 3: SET_ATTITUDE_TARGET's thrust is thrust, not a climb rate."""

# ESTIMATOR_STATUS_FLAGS (EKF_STATUS_REPORT.flags)
EKF_ATTITUDE = 1
EKF_VELOCITY_HORIZ = 2
EKF_VELOCITY_VERT = 4
EKF_POS_HORIZ_REL = 8
EKF_POS_HORIZ_ABS = 16
EKF_POS_VERT_ABS = 32
EKF_CONST_POS_MODE = 128
EKF_UNINITIALIZED = 1024
EKF_GPS_GLITCH = 32768
EKF_POSITION_NEEDED = EKF_ATTITUDE | EKF_VELOCITY_HORIZ | EKF_POS_HORIZ_ABS
"""What GUIDED needs of the EKF: attitude, horizontal velocity, absolute position."""
EKF_POSITION_BAD = EKF_CONST_POS_MODE | EKF_UNINITIALIZED | EKF_GPS_GLITCH

GPS_FIX_TYPE_3D = 3

# MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)
MAV_LANDED_STATE_UNDEFINED = 0
MAV_LANDED_STATE_ON_GROUND = 1

# MAV_SEVERITY (STATUSTEXT.severity): up to WARNING explains a refusal.
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
"""STATUSTEXT severities up to this one reach the operator as events."""

# Message ids the agent streams with MAV_CMD_SET_MESSAGE_INTERVAL, at [Hz].
MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_GPS_GLOBAL_ORIGIN = 49
MSG_BATTERY_STATUS = 147
MSG_EKF_STATUS_REPORT = 193
MSG_HOME_POSITION = 242
MSG_EXTENDED_SYS_STATE = 245

TELEMETRY_RATES_HZ: dict[int, float] = {
    MSG_HEARTBEAT: 1.0,
    MSG_LOCAL_POSITION_NED: 25.0,
    MSG_ATTITUDE: 25.0,
    MSG_GLOBAL_POSITION_INT: 5.0,
    MSG_SYS_STATUS: 2.0,
    MSG_BATTERY_STATUS: 1.0,
    MSG_EKF_STATUS_REPORT: 2.0,
    MSG_GPS_RAW_INT: 2.0,
    MSG_EXTENDED_SYS_STATE: 2.0,
}
"""The streams the agent asks for: its 50 Hz loop reads position and attitude at
half its rate (ArduCopter's fastest useful stream on a serial link), the health
messages at 1-5 Hz. STATUSTEXT is not a stream: ArduCopter sends it on events."""
