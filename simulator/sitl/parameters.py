"""The ArduCopter parameters a ground station can read, and the few it can set.

Ground stations fetch the parameter list on connection (MAVProxy, QGroundControl)
and some read single values (``FS_GCS_TIMEOUT``, ``MAV_SYSID``) to adapt to the
vehicle. The SITL publishes the ones that describe how it behaves, derived from its
:class:`~simulator.sitl.config.AutopilotConfig` in ArduPilot's names and units
(https://ardupilot.org/copter/docs/parameters.html).

:func:`apply_parameter` is PARAM_SET: the parameters in :data:`WRITABLE` take a
new value within ArduCopter's documented range and return the new configuration;
every other parameter, a value out of range or one that is not finite leaves the
configuration as it was (None), and the caller answers with the unchanged value.
An integer parameter truncates a fractional value as ``AP_Param::set_float`` does.

Leaf module apart from the SITL's own configuration types.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from simulator.params import PelicanParams
from simulator.sitl.config import (
    GUIDED_OPTIONS_MAX,
    AutopilotConfig,
    GcsFailsafeAction,
)

__all__ = [
    "PARAM_INT32",
    "PARAM_REAL32",
    "WRITABLE",
    "Parameter",
    "apply_parameter",
    "parameters_for",
]

PARAM_INT32 = 6
"""MAV_PARAM_TYPE_INT32."""
PARAM_REAL32 = 9
"""MAV_PARAM_TYPE_REAL32."""

FS_GCS_TIMEOUT_RANGE_S = (2.0, 120.0)
"""``FS_GCS_TIMEOUT``'s documented range [s]."""
GUID_TIMEOUT_RANGE_S = (0.1, 5.0)
"""``GUID_TIMEOUT``'s documented range [s]."""
SYSID_MYGCS_RANGE = (1, 255)
"""``MAV_GCS_SYSID``'s documented range."""


@dataclass(frozen=True)
class Parameter:
    """One parameter as PARAM_VALUE carries it."""

    name: str
    """ArduPilot's name (at most 16 characters)."""
    value: float
    """Its value, in ArduPilot's units."""
    param_type: int
    """MAV_PARAM_TYPE."""


def _fs_gcs_enable(config: AutopilotConfig) -> int:
    return int(config.gcs_failsafe_action) if config.gcs_failsafe else 0


def parameters_for(system_id: int, config: AutopilotConfig) -> list[Parameter]:
    """The parameter list of the vehicle with ``system_id``, sorted by name."""
    lim = config.limits

    def i(name: str, value: float) -> Parameter:
        return Parameter(name, float(round(value)), PARAM_INT32)

    def f(name: str, value: float) -> Parameter:
        return Parameter(name, float(value), PARAM_REAL32)

    params = [
        # ArduPilot 4.7's names (SYSID_THISMAV and SYSID_MYGCS before): the old
        # names, like any other unknown parameter, get no answer
        i("MAV_SYSID", system_id),
        i("MAV_GCS_SYSID", config.gcs_sysid),
        i("FRAME_CLASS", 1),
        i("FRAME_TYPE", 1),
        i("FS_GCS_ENABLE", _fs_gcs_enable(config)),
        # read-only, ArduCopter's defaults: an EKF failsafe lands; the battery
        # failsafe's actions are off (the agent's own acts)
        i("FS_EKF_ACTION", 1),
        i("BATT_FS_LOW_ACT", 0),
        i("BATT_FS_CRT_ACT", 0),
        f("BATT_LOW_VOLT", 10.5),
        f("BATT_CRT_VOLT", 0.0),
        i("FENCE_ENABLE", 1 if config.fence_enabled else 0),
        i("FENCE_TYPE", config.fence_type),
        f("FENCE_RADIUS", config.fence_radius_m),
        f("FENCE_ALT_MAX", config.fence_alt_max_m),
        i("FENCE_ACTION", config.fence_action),
        # the hover throttle ArduCopter learns; here the Pelican's, exactly
        f("MOT_THST_HOVER", PelicanParams().hover_throttle),
        f("FS_GCS_TIMEOUT", config.gcs_timeout_s),
        f("GUID_TIMEOUT", config.guided_velocity_timeout_s),
        i("GUID_OPTIONS", config.guided_options),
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


def _as_int(value: float) -> int:
    """``AP_Param::set_float`` for an integer parameter: nudge, then truncate."""
    return int(value + math.copysign(0.01, value))


def _set_sysid_mygcs(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    sysid = _as_int(value)
    low, high = SYSID_MYGCS_RANGE
    return replace(config, gcs_sysid=sysid) if low <= sysid <= high else None


def _set_fs_gcs_enable(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    number = _as_int(value)
    if number == 0:
        return replace(config, gcs_failsafe=False)
    if number in {a.value for a in GcsFailsafeAction}:
        action = GcsFailsafeAction(number)
        return replace(config, gcs_failsafe=True, gcs_failsafe_action=action)
    return None  # an action the SITL does not fly (SmartRTL, Brake, ...)


def _set_fs_gcs_timeout(
    config: AutopilotConfig, value: float
) -> AutopilotConfig | None:
    low, high = FS_GCS_TIMEOUT_RANGE_S
    return replace(config, gcs_timeout_s=value) if low <= value <= high else None


def _set_guid_timeout(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    low, high = GUID_TIMEOUT_RANGE_S
    if not low <= value <= high:
        return None
    return replace(
        config, guided_velocity_timeout_s=value, guided_attitude_timeout_s=value
    )


def _set_guid_options(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    options = _as_int(value)
    if not 0 <= options <= GUIDED_OPTIONS_MAX:
        return None
    return replace(config, guided_options=options)


def _set_fence_enable(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    number = _as_int(value)
    return replace(config, fence_enabled=number == 1) if number in (0, 1) else None


def _set_fence_type(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    number = _as_int(value)
    return replace(config, fence_type=number) if 0 <= number <= 15 else None


def _set_fence_radius(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    return replace(config, fence_radius_m=value) if 30.0 <= value <= 10000.0 else None


def _set_fence_alt_max(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    return replace(config, fence_alt_max_m=value) if 10.0 <= value <= 1000.0 else None


def _set_fence_action(config: AutopilotConfig, value: float) -> AutopilotConfig | None:
    number = _as_int(value)
    return replace(config, fence_action=number) if number in (0, 1, 2) else None


WRITABLE: dict[str, Callable[[AutopilotConfig, float], AutopilotConfig | None]] = {
    "MAV_GCS_SYSID": _set_sysid_mygcs,
    "FS_GCS_ENABLE": _set_fs_gcs_enable,
    "FS_GCS_TIMEOUT": _set_fs_gcs_timeout,
    "GUID_TIMEOUT": _set_guid_timeout,
    "GUID_OPTIONS": _set_guid_options,
    "FENCE_ENABLE": _set_fence_enable,
    "FENCE_TYPE": _set_fence_type,
    "FENCE_RADIUS": _set_fence_radius,
    "FENCE_ALT_MAX": _set_fence_alt_max,
    "FENCE_ACTION": _set_fence_action,
}
"""Parameters PARAM_SET can change at run time, and how each changes the
configuration (None: the value is out of range or not flown here)."""


def apply_parameter(
    config: AutopilotConfig, name: str, value: float
) -> AutopilotConfig | None:
    """PARAM_SET of ``name`` to ``value``: the new configuration, or None when the
    parameter is read-only here or the value is not finite or out of range."""
    setter = WRITABLE.get(name)
    if setter is None or not math.isfinite(value):
        return None
    return setter(config, float(value))
