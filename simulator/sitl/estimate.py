"""What the SITL autopilot reads from the simulated world, in one place.

The autopilot never looks at the swarm's arrays itself: :func:`read_estimate`
turns one vehicle of a :class:`~simulator.PelicanSwarm` into the
:class:`~simulator.sitl.control.NavEstimate` the flight controller flies on, in the
vehicle's own local frame (origin at its start point, as an EKF origin), and
:class:`SensorBoot` models the time a real autopilot needs after power-on before
its GPS has a 3D fix and its EKF has converged, the state that gates arming.

This is the seam to the world's sensors: the autopilot flies on the swarm's
estimated state (:meth:`~simulator.PelicanSwarm.sensed`), and its GPS is ready
only when both the boot delay has passed and the swarm has delivered a fix.

Imports only the simulator.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from simulator.config import BatteryConfig
from simulator.dynamics import PelicanSwarm
from simulator.frames import yaw_enu_to_ned
from simulator.sitl.control import NavEstimate, Vec3
from simulator.vehicle import SensedState

__all__ = [
    "BatteryReading",
    "BootConfig",
    "GpsFix",
    "SensorBoot",
    "battery_reading",
    "estimate_from_sensed",
    "read_estimate",
]


class GpsFix(enum.IntEnum):
    """GPS_FIX_TYPE values (MAVLink common.xml) the SITL reports."""

    NO_GPS = 0
    NO_FIX = 1
    FIX_3D = 3


@dataclass(frozen=True)
class BootConfig:
    """How long the simulated autopilot takes to be ready after boot (sim time)."""

    gps_detect_s: float = 0.5
    """Until the GPS receiver is detected (before: fix type NO_GPS) [s]."""
    gps_fix_s: float = 3.0
    """Until the GPS has a 3D fix [s since boot]."""
    ekf_settle_s: float = 2.0
    """How long the EKF needs with a good GPS before it reports an absolute
    position (ArduPilot's EKF3 needs ~10 s of good GPS; shorter keeps tests quick)."""
    satellites: int = 12
    """Satellites reported once the fix is there (the spec's 10-13)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gps_detect_s <= self.gps_fix_s:
            raise ValueError("need 0 <= gps_detect_s <= gps_fix_s")
        if self.ekf_settle_s < 0.0:
            raise ValueError("ekf_settle_s must be >= 0")


class SensorBoot:
    """Readiness of the GPS and the estimator as a function of sim time."""

    def __init__(self, config: BootConfig, boot_time_s: float) -> None:
        self._cfg = config
        self._boot_s = boot_time_s

    def uptime_s(self, now_s: float) -> float:
        """Seconds since boot."""
        return now_s - self._boot_s

    def gps_fix(self, now_s: float) -> GpsFix:
        """The GPS fix type at ``now_s``."""
        up = self.uptime_s(now_s)
        if up < self._cfg.gps_detect_s:
            return GpsFix.NO_GPS
        if up < self._cfg.gps_fix_s:
            return GpsFix.NO_FIX
        return GpsFix.FIX_3D

    def satellites(self, now_s: float) -> int:
        """Satellites used (0 without a fix)."""
        return self._cfg.satellites if self.gps_fix(now_s) == GpsFix.FIX_3D else 0

    def ekf_ready(self, now_s: float) -> bool:
        """The EKF reports an absolute horizontal position."""
        return self.uptime_s(now_s) >= self._cfg.gps_fix_s + self._cfg.ekf_settle_s


@dataclass(frozen=True)
class BatteryReading:
    """What the battery monitor reports."""

    voltage_v: float
    """Terminal voltage [V]."""
    current_a: float
    """Current drawn [A], or NaN if not measured."""
    remaining: float
    """Remaining charge, 0..1."""
    consumed_mah: float
    """Charge used since boot [mAh], or NaN if not measured."""


def read_estimate(swarm: PelicanSwarm, index: int, origin_enu_m: Vec3) -> NavEstimate:
    """The navigation state of vehicle ``index``, relative to ``origin_enu_m``.

    This is the swarm's *sensed* state (its GPS-aided estimator; the truth only in
    the noise-free world), never the truth itself, as on a real autopilot.

    Args:
        swarm: the simulated world.
        index: vehicle index.
        origin_enu_m: the vehicle's local origin in the world's ENU frame [m].
    """
    return estimate_from_sensed(swarm.sensed(index), origin_enu_m)


def estimate_from_sensed(sensed: SensedState, origin_enu_m: Vec3) -> NavEstimate:
    """:func:`read_estimate` of an already read :class:`~simulator.SensedState`."""
    pos = sensed.position_enu_m
    vel = sensed.velocity_enu_mps
    rates = sensed.body_rates_radps
    return NavEstimate(
        position_enu_m=(
            float(pos[0]) - origin_enu_m[0],
            float(pos[1]) - origin_enu_m[1],
            float(pos[2]) - origin_enu_m[2],
        ),
        velocity_enu_mps=(float(vel[0]), float(vel[1]), float(vel[2])),
        roll_rad=sensed.roll_rad,
        pitch_rad=sensed.pitch_rad,
        yaw_ned_rad=yaw_enu_to_ned(sensed.yaw_enu_rad),
        body_rates_radps=(float(rates[0]), float(rates[1]), float(rates[2])),
        on_ground=sensed.on_ground,
        position_valid=sensed.position_valid,
        crashed=sensed.crashed,
    )


def battery_reading(
    sensed: SensedState, current_a: float, config: BatteryConfig
) -> BatteryReading:
    """The battery monitor's reading from a sensed state and the pack's current.

    Args:
        sensed: the vehicle's sensed state (voltage and charge).
        current_a: its battery current [A].
        config: the world's battery settings (capacity).
    """
    capacity_mah = config.capacity_c / 3.6
    used = max(0.0, config.initial_fraction - sensed.battery_fraction)
    return BatteryReading(
        voltage_v=sensed.battery_voltage_v,
        current_a=current_a if config.enabled else math.nan,
        remaining=sensed.battery_fraction,
        consumed_mah=used * capacity_mah if config.enabled else math.nan,
    )
