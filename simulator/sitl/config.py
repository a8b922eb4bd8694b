"""Settings of a SITL run: the process, and each simulated ArduCopter's parameters.

Kept apart from :mod:`simulator.sitl.server` so that the command line can build
and validate a configuration without loading pymavlink. ArduPilot names refer to
ArduCopter's parameter reference (https://ardupilot.org/copter/docs/parameters.html).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

from simulator.config import BatteryConfig, SimConfig
from simulator.sitl.control import ControllerGains, FlightLimits
from simulator.sitl.estimate import BootConfig
from simulator.sitl.geodetic import GeodeticPoint

__all__ = [
    "DEFAULT_HOME",
    "GUIDED_THRUST_AS_THRUST",
    "AutopilotConfig",
    "GcsFailsafeAction",
    "SitlConfig",
]

GUIDED_THRUST_AS_THRUST = 8
"""``GUID_OPTIONS`` bit 3, "SetAttitudeTarget interprets Thrust As Thrust": the
thrust of SET_ATTITUDE_TARGET is collective thrust 0..1, not a climb rate."""
GUIDED_OPTIONS_MAX = 255
"""``GUID_OPTIONS`` takes bits 0..7 (ArduCopter 4.5's bitmask)."""


class GcsFailsafeAction(enum.IntEnum):
    """The ``FS_GCS_ENABLE`` values whose action the SITL flies."""

    RTL = 1
    """"RTL" (LAND when RTL cannot be entered, as ArduCopter falls back)."""
    LAND = 5
    """"Land"."""


@dataclass(frozen=True)
class AutopilotConfig:
    """Parameters of the simulated ArduCopter (ArduPilot names in the docs)."""

    guided_velocity_timeout_s: float = 3.0
    """Velocity targets older than this stop the vehicle (``GUID_TIMEOUT``) [s]."""
    guided_attitude_timeout_s: float = 3.0
    """Attitude targets older than this level it (``GUID_TIMEOUT`` too; ArduCopter
    before 4.1 used a fixed 1 s) [s]."""
    gcs_failsafe: bool = True
    """Ground-station failsafe on (``FS_GCS_ENABLE`` not 0)."""
    gcs_failsafe_action: GcsFailsafeAction = GcsFailsafeAction.LAND
    """What it does in flight (``FS_GCS_ENABLE``'s value when on)."""
    gcs_timeout_s: float = 5.0
    """GCS heartbeat silence that triggers it (``FS_GCS_TIMEOUT``, 2..120) [s]."""
    gcs_sysid: int = 255
    """System id whose heartbeats are "the GCS" (``SYSID_MYGCS``, 1..255; renamed
    ``MAV_GCS_SYSID`` in 4.7): heartbeats of any type from it count, others never."""
    guided_options: int = 0
    """``GUID_OPTIONS`` bitmask; the SITL acts on :data:`GUIDED_THRUST_AS_THRUST`."""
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
    fence_enabled: bool = False
    """The autopilot's own geofence (``FENCE_ENABLE``)."""
    fence_type: int = 3
    """``FENCE_TYPE`` bits: 1 a ceiling (``FENCE_ALT_MAX``), 2 a circle around home
    (``FENCE_RADIUS``); others are not imitated."""
    fence_radius_m: float = 300.0
    """``FENCE_RADIUS``, around home [m]."""
    fence_alt_max_m: float = 100.0
    """``FENCE_ALT_MAX``, above home [m]."""
    fence_action: int = 1
    """``FENCE_ACTION``: 0 report only, 1 RTL (else land), 2 land."""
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
        if not 1 <= self.gcs_sysid <= 255:
            raise ValueError(f"gcs_sysid must be 1..255, got {self.gcs_sysid}")
        if not 0 <= self.guided_options <= GUIDED_OPTIONS_MAX:
            raise ValueError(f"guided_options must be 0..255: {self.guided_options}")
        GcsFailsafeAction(self.gcs_failsafe_action)

    @property
    def thrust_as_thrust(self) -> bool:
        """SET_ATTITUDE_TARGET's thrust is collective thrust (``GUID_OPTIONS`` 8)."""
        return bool(self.guided_options & GUIDED_THRUST_AS_THRUST)


SERIAL_OFFSETS = (0, 2, 3)
"""ArduCopter SITL's SERIAL0, SERIAL1 and SERIAL2 ports, from the instance's
first (5760, 5762, 5763 for instance 0)."""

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
    battery_initial: float = 1.0
    """Charge of every vehicle's pack at start, 0..1 (``BatteryConfig.
    initial_fraction``); below 1 the ideal world gets a draining pack too."""
    boot: BootConfig = field(default_factory=BootConfig)
    """GPS and EKF start-up times."""
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    """ArduCopter parameters."""
    serial_ports: int = 1
    """MAVLink ports per vehicle, ArduCopter SITL's SERIAL0..2: ``port(i)``, then
    ``port(i) + 2`` and ``port(i) + 3`` (``serial_port``). Only SERIAL0 takes
    unsigned messages once signing is on (:mod:`simulator.sitl.signing`)."""
    signing_key: bytes | None = field(default=None, repr=False)
    """Every vehicle's MAVLink 2 signing key from the start (32 bytes), as if
    installed with SETUP_SIGNING; None: none until one is."""

    def __post_init__(self) -> None:
        if self.vehicles < 1:
            raise ValueError(f"vehicles must be >= 1, got {self.vehicles}")
        if not 1 <= self.serial_ports <= len(SERIAL_OFFSETS):
            raise ValueError(f"serial_ports must be 1..{len(SERIAL_OFFSETS)}")
        if self.serial_ports > 1 and self.port_step <= SERIAL_OFFSETS[-1]:
            raise ValueError("port_step too small for the serial ports")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("a signing key is 32 bytes")
        last = self.base_port + self.port_step * (self.vehicles - 1)
        if not (self.base_port >= 0 and last <= 65535 and self.port_step >= 1):
            raise ValueError("ports out of range")
        for name in ("rate_hz", "control_rate_hz", "speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.rate_hz < self.control_rate_hz:
            raise ValueError("rate_hz must be >= control_rate_hz")
        if not 0.0 <= self.battery_initial <= 1.0:
            raise ValueError(f"battery_initial must be 0..1: {self.battery_initial}")

    def world(self) -> SimConfig:
        """The simulated world: the spec's (``realistic``) or the ideal one, with
        the packs charged to ``battery_initial``.

        The ideal world's pack is endless (always full); asking for less than a
        full one there switches its battery model on, so the charge is reported
        and runs down.
        """
        if self.realistic:
            world = SimConfig()
        elif self.battery_initial < 1.0:
            world = replace(SimConfig.ideal(), battery=BatteryConfig())
        else:
            return SimConfig.ideal()
        pack = replace(world.battery, initial_fraction=self.battery_initial)
        return replace(world, battery=pack)

    def port(self, index: int) -> int:
        """TCP port of vehicle ``index``."""
        return self.base_port + self.port_step * index

    def serial_port(self, index: int, serial: int) -> int:
        """TCP port of vehicle ``index``'s SERIAL ``serial`` (0: ``port``)."""
        return self.port(index) + SERIAL_OFFSETS[serial]
