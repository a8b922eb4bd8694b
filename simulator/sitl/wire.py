"""MAVLink values the SITL's pure modules speak, mirrored from common.xml.

The autopilot answers with MAV_RESULT codes and STATUSTEXT severities without
importing pymavlink; these are the few values it needs, with the names and
numbers of the MAVLink standard (the link tests check them against pymavlink).

Leaf module: stdlib only.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = [
    "FORCE_ARM_MAGIC",
    "FORCE_MAGIC",
    "MavResult",
    "Severity",
    "StatusText",
    "SystemStatus",
]

FORCE_MAGIC = 21196.0
"""ArduPilot's "force" value for param2 of MAV_CMD_COMPONENT_ARM_DISARM: arming
without the checks, or disarming in flight (``GCS.h``
``magic_force_arm_disarm_value``)."""
FORCE_ARM_MAGIC = 2989.0
"""ArduPilot's other force value, for arming only (``GCS.h``
``magic_force_arm_value``)."""


class MavResult(enum.IntEnum):
    """MAV_RESULT values (MAVLink common.xml)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Severity(enum.IntEnum):
    """MAV_SEVERITY values (MAVLink common.xml)."""

    CRITICAL = 2
    WARNING = 4
    NOTICE = 5
    INFO = 6


class SystemStatus(enum.IntEnum):
    """MAV_STATE values reported in the HEARTBEAT."""

    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT to broadcast."""

    severity: Severity
    text: str
