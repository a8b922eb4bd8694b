"""The ArduCopter parameters a ground station can read from the SITL.

Ground stations fetch the parameter list on connection (MAVProxy, QGroundControl)
and some read single values (``FS_GCS_TIMEOUT``, ``SYSID_THISMAV``) to adapt to the
vehicle. The SITL publishes the few that describe how it behaves, derived from its
configuration and in ArduPilot's names and units; they are read-only here (a
PARAM_SET is answered with the unchanged value, so the client sees it did not
take), since the configuration is fixed when the process starts.

Leaf module apart from the SITL's own configuration types.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.sitl.config import AutopilotConfig

__all__ = ["PARAM_INT32", "PARAM_REAL32", "Parameter", "parameters_for"]

PARAM_INT32 = 6
"""MAV_PARAM_TYPE_INT32."""
PARAM_REAL32 = 9
"""MAV_PARAM_TYPE_REAL32."""

_FS_GCS_LAND = 5
"""``FS_GCS_ENABLE`` value "Enabled always Land"."""


@dataclass(frozen=True)
class Parameter:
    """One parameter as PARAM_VALUE carries it."""

    name: str
    """ArduPilot's name (at most 16 characters)."""
    value: float
    """Its value, in ArduPilot's units."""
    param_type: int
    """MAV_PARAM_TYPE."""


def parameters_for(system_id: int, config: AutopilotConfig) -> list[Parameter]:
    """The parameter list of the vehicle with ``system_id``, sorted by name."""
    lim = config.limits

    def i(name: str, value: float) -> Parameter:
        return Parameter(name, float(round(value)), PARAM_INT32)

    def f(name: str, value: float) -> Parameter:
        return Parameter(name, float(value), PARAM_REAL32)

    params = [
        i("SYSID_THISMAV", system_id),
        i("SYSID_MYGCS", 255),
        i("FRAME_CLASS", 1),
        i("FRAME_TYPE", 1),
        i("FS_GCS_ENABLE", _FS_GCS_LAND if config.gcs_failsafe else 0),
        f("FS_GCS_TIMEOUT", config.gcs_timeout_s),
        f("GUID_TIMEOUT", config.guided_velocity_timeout_s),
        i("GUID_OPTIONS", 0),
        i("DISARM_DELAY", config.disarm_delay_s),
        i("LAND_SPEED", config.land_speed_mps * 100.0),
        i("LAND_SPEED_HIGH", config.land_speed_high_mps * 100.0),
        i("LAND_ALT_LOW", config.land_alt_low_m * 100.0),
        i("RTL_ALT", config.rtl_alt_m * 100.0),
        i("RTL_SPEED", config.rtl_speed_mps * 100.0),
        f("WPNAV_SPEED", lim.speed_xy_mps * 100.0),
        f("WPNAV_SPEED_UP", lim.climb_mps * 100.0),
        f("WPNAV_SPEED_DN", lim.descent_mps * 100.0),
        f("WPNAV_ACCEL", lim.accel_xy_mps2 * 100.0),
        i("ANGLE_MAX", math.degrees(lim.lean_max_rad) * 100.0),
        i("PILOT_SPEED_UP", lim.climb_mps * 100.0),
        i("PILOT_SPEED_DN", lim.descent_mps * 100.0),
    ]
    return sorted(params, key=lambda p: p.name)
