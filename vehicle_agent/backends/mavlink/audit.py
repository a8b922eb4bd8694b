"""The autopilot's parameters that the agent's safety relies on, audited before it
flies (pure: the values are read by the backend and passed in).

The agent is one layer of the failsafes; the autopilot's own are the layer that
acts when the agent cannot (docs/mavlink.md, "What fails, who acts"). An autopilot
set up so that they cannot act is refused, with every reason, unless the operator
says ``--accept-autopilot-params``; a value that only weakens a backstop the agent
also covers is a warning.
"""

from collections.abc import Mapping
from dataclasses import dataclass, field

from vehicle_agent.backends.mavlink import ardupilot as ap

GCS_TIMEOUT_MAX_S = 10.0
"""A GCS failsafe slower than this leaves a vehicle without its agent too long [s]."""
GUID_TIMEOUT_MAX_S = 5.0
"""GUIDED holding a velocity target longer than this after the agent stopped [s]."""

PARAMETERS = (
    *ap.GCS_SYSID_PARAMS,
    "FS_GCS_ENABLE",
    "FS_GCS_TIMEOUT",
    "GUID_TIMEOUT",
    "GUID_OPTIONS",
    "FS_EKF_ACTION",
    "RTL_ALT",
    "BATT_FS_LOW_ACT",
    "BATT_FS_CRT_ACT",
    "BATT_LOW_VOLT",
    "BATT_CRT_VOLT",
)
"""What the audit reads (a name the autopilot does not answer is None)."""


@dataclass(frozen=True)
class Audit:
    refusals: list[str] = field(default_factory=list)
    """Values that keep a failsafe from acting: the agent will not fly."""
    warnings: list[str] = field(default_factory=list)
    """Values that weaken a backstop the agent also covers, or could not be read."""


def audit(
    values: Mapping[str, float | None],
    agent_system_id: int,
    attitude_interface: bool,
    max_height_m: float,
) -> Audit:
    """Judge the autopilot's parameters (``PARAMETERS``) for this agent."""
    result = Audit()
    refuse, warn = result.refusals.append, result.warnings.append
    gcs_name = next((n for n in ap.GCS_SYSID_PARAMS if values.get(n) is not None), None)
    enabled = values.get("FS_GCS_ENABLE")
    if enabled is None:
        warn("FS_GCS_ENABLE could not be read: the GCS failsafe is not confirmed")
    elif int(enabled) == 0:
        refuse(
            "FS_GCS_ENABLE is 0: the autopilot would not land if this agent stopped "
            "(set 5, land, or 1, RTL)"
        )
    if gcs_name is None:
        warn(
            f"neither {' nor '.join(ap.GCS_SYSID_PARAMS)} could be read: the GCS "
            "failsafe may not watch this agent"
        )
    elif int(values[gcs_name] or 0) != agent_system_id:
        refuse(
            f"{gcs_name} is {int(values[gcs_name] or 0)}, not this agent's system id "
            f"{agent_system_id}: the GCS failsafe would not watch this agent"
        )
    timeout = values.get("FS_GCS_TIMEOUT")
    if timeout is not None and timeout > GCS_TIMEOUT_MAX_S:
        refuse(
            f"FS_GCS_TIMEOUT is {timeout:g} s: over {GCS_TIMEOUT_MAX_S:g} s without "
            "the agent before the autopilot acts"
        )
    guided = values.get("GUID_TIMEOUT")
    if guided is not None and guided > GUID_TIMEOUT_MAX_S:
        refuse(
            f"GUID_TIMEOUT is {guided:g} s: a stale velocity target flown for over "
            f"{GUID_TIMEOUT_MAX_S:g} s"
        )
    if attitude_interface:
        options = values.get("GUID_OPTIONS")
        if options is None:
            refuse("GUID_OPTIONS could not be read from the autopilot")
        elif not int(options) & ap.GUID_OPTIONS_THRUST_AS_THRUST:
            refuse(
                f"GUID_OPTIONS is {int(options)}: --mavlink-control attitude needs "
                f"bit 3 ({ap.GUID_OPTIONS_THRUST_AS_THRUST}, SetAttitudeTarget "
                "interprets thrust as thrust) set on the autopilot"
            )
    ekf = values.get("FS_EKF_ACTION")
    if ekf is not None and int(ekf) == 0:
        refuse("FS_EKF_ACTION is 0: a failing position estimate would only be reported")
    rtl_cm = values.get("RTL_ALT")
    if rtl_cm is not None and rtl_cm / 100.0 > max_height_m:
        refuse(
            f"RTL_ALT is {rtl_cm / 100.0:g} m: a return would climb above the "
            f"agent's ceiling of {max_height_m:g} m"
        )
    low, critical = values.get("BATT_FS_LOW_ACT"), values.get("BATT_FS_CRT_ACT")
    if low is not None and critical is not None and int(low) == 0 == int(critical):
        warn(
            "BATT_FS_LOW_ACT and BATT_FS_CRT_ACT are 0: only the agent's battery "
            "failsafe acts on a low battery"
        )
    if voltage_thresholds(values) is None:
        warn(
            "BATT_LOW_VOLT and BATT_CRT_VOLT unset: a battery monitor that reports "
            "only its voltage leaves the agent's battery failsafe without a level"
        )
    return result


def voltage_thresholds(
    values: Mapping[str, float | None],
) -> tuple[float, float] | None:
    """(critical V, low V) from the autopilot's battery failsafe, if both set."""
    critical, low = values.get("BATT_CRT_VOLT"), values.get("BATT_LOW_VOLT")
    if critical is None or low is None or not 0.0 < critical < low:
        return None
    return critical, low
