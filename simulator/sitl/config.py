"""Settings of a SITL run: the process, and each simulated ArduCopter's parameters.

Kept apart from :mod:`simulator.sitl.server` so that the command line can build
and validate a configuration without loading pymavlink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from simulator.sitl.control import ControllerGains, FlightLimits
from simulator.sitl.estimate import BootConfig
from simulator.sitl.geodetic import GeodeticPoint

__all__ = ["DEFAULT_HOME", "AutopilotConfig", "SitlConfig"]


@dataclass(frozen=True)
class AutopilotConfig:
    """Parameters of the simulated ArduCopter (ArduPilot names in the docs)."""

    guided_velocity_timeout_s: float = 3.0
    """Velocity targets older than this stop the vehicle (``GUID_TIMEOUT``) [s]."""
    guided_attitude_timeout_s: float = 3.0
    """Attitude targets older than this level it (``GUID_TIMEOUT`` too; ArduCopter
    before 4.1 used a fixed 1 s) [s]."""
    gcs_failsafe: bool = True
    """Ground-station failsafe on (``FS_GCS_ENABLE``, action: land)."""
    gcs_timeout_s: float = 5.0
    """GCS heartbeat silence that triggers it (``FS_GCS_TIMEOUT``) [s]."""
    disarm_delay_s: float = 10.0
    """Armed on the ground without taking off: disarm after this (``DISARM_DELAY``)."""
    land_speed_mps: float = 0.5
    """Final descent rate (``LAND_SPEED``) [m/s]."""
    land_speed_high_mps: float = 1.5
    """Descent rate above ``land_alt_low_m`` (``LAND_SPEED_HIGH``) [m/s]."""
    land_alt_low_m: float = 10.0
    """Height below which LAND slows to ``land_speed_mps`` (``LAND_ALT_LOW``) [m]."""
    land_detect_s: float = 1.0
    """Time on the ground before the land detector fires [s]."""
    rtl_alt_m: float = 15.0
    """RTL return height above home (``RTL_ALT``) [m]."""
    rtl_speed_mps: float = 5.0
    """RTL horizontal speed (``RTL_SPEED``) [m/s]."""
    takeoff_speed_mps: float = 2.5
    """Take-off climb rate (``PILOT_TKOFF``/``WPNAV_SPEED_UP``) [m/s]."""
    max_altitude_m: float = 120.0
    """Take-off heights above this are refused (a fence ceiling) [m]."""
    limits: FlightLimits = field(default_factory=FlightLimits)
    """Speeds, accelerations and lean of the flight controller."""
    gains: ControllerGains = field(default_factory=ControllerGains)
    """Gains of the flight controller."""

    def __post_init__(self) -> None:
        for name in (
            "guided_velocity_timeout_s",
            "guided_attitude_timeout_s",
            "gcs_timeout_s",
            "land_speed_mps",
            "land_speed_high_mps",
            "land_detect_s",
            "rtl_speed_mps",
            "takeoff_speed_mps",
            "max_altitude_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"AutopilotConfig.{name} must be > 0, got {value}")
        if not self.disarm_delay_s >= 0.0 or not self.rtl_alt_m >= 0.0:
            raise ValueError("disarm_delay_s and rtl_alt_m must be >= 0")


DEFAULT_HOME = GeodeticPoint(-35.363261, 149.165230, 584.0)
"""ArduPilot SITL's default home (CMAC, Canberra)."""


@dataclass(frozen=True)
class SitlConfig:
    """Settings of a SITL run."""

    vehicles: int = 1
    """Number of simulated vehicles."""
    base_port: int = 5760
    """TCP port of vehicle 0; vehicle i listens on ``base_port + port_step i``."""
    port_step: int = 10
    """Port spacing between vehicles (ArduPilot SITL: 10)."""
    host: str = "127.0.0.1"
    """Address the endpoints listen on."""
    home: GeodeticPoint = DEFAULT_HOME
    """WGS84 point of the world's ENU origin, where vehicle 0 starts."""
    spacing_m: float = 5.0
    """Vehicles start on a line towards east, this far apart [m]."""
    heading_deg: float = 0.0
    """Initial heading of every vehicle, clockwise from north [deg]."""
    rate_hz: float = 200.0
    """Physics step rate [Hz]."""
    control_rate_hz: float = 50.0
    """Autopilot loop rate [Hz] (also the finest telemetry interval)."""
    speed: float = 1.0
    """Sim seconds per wall second."""
    seed: int = 0
    """Seed of the simulation."""
    process_noise: bool = True
    """The model's process noise (spec)."""
    realistic: bool = True
    """The spec's world (wind, noisy sensors and estimator, a draining battery,
    collisions: ``SimConfig()``); False flies ``SimConfig.ideal()``."""
    boot: BootConfig = field(default_factory=BootConfig)
    """GPS and EKF start-up times."""
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    """ArduCopter parameters."""

    def __post_init__(self) -> None:
        if self.vehicles < 1:
            raise ValueError(f"vehicles must be >= 1, got {self.vehicles}")
        last = self.base_port + self.port_step * (self.vehicles - 1)
        if not (self.base_port >= 0 and last <= 65535 and self.port_step >= 1):
            raise ValueError("ports out of range")
        for name in ("rate_hz", "control_rate_hz", "speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.rate_hz < self.control_rate_hz:
            raise ValueError("rate_hz must be >= control_rate_hz")

    def port(self, index: int) -> int:
        """TCP port of vehicle ``index``."""
        return self.base_port + self.port_step * index
