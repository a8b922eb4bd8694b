"""Settings of the simulated world: wind, sensors, battery, obstacles and collisions.

Each bundle is a frozen dataclass with units and the spec's defaults
(``pelican-model.md``, QRSim's values). :class:`SimConfig` gathers them and is what
:class:`simulator.PelicanSwarm` takes; :meth:`SimConfig.ideal` switches every
realism feature off (calm air, perfect sensors, a battery that never runs down, no
collisions), the world of the model's own tests.

:meth:`SimConfig.pack` turns the settings into the float vector the kernels read
(``simulator.kernels.layout.C_*``), once, at construction.

Leaf module: numpy only, nothing of the project.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from simulator import frames
from simulator.kernels import layout as lay

__all__ = [
    "BatteryConfig",
    "Box",
    "SensorConfig",
    "SimConfig",
    "WindConfig",
    "WorldConfig",
]

FloatArray = npt.NDArray[np.float64]


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class WindConfig:
    """Mean wind with MIL-F-8785C shear, plus turbulence (spec, "Wind")."""

    enabled: bool = True
    """Mean wind and turbulence on."""
    speed_at_6m_mps: float = 2.0
    """``W20``, mean wind speed at 20 ft (6 m) [m/s]; QRSim's default is 2 m/s."""
    direction_enu_rad: float | None = None
    """Direction the wind blows *towards*, ENU, counter-clockwise from east [rad];
    None draws it uniformly from the simulation's seed."""
    turbulence: bool = True
    """Dryden-type turbulence on top of the mean wind."""
    roughness_length_ft: float = 0.15
    """``z0`` of the log shear profile [ft] (MIL-F-8785C, spec)."""
    turbulence_min_height_m: float = 3.048
    """Heights below this (10 ft, the lower bound of MIL-F-8785C's low-altitude
    model) use it in the turbulence formulas, so that ``L = h`` stays positive."""
    turbulence_max_height_m: float = 304.8
    """Upper bound (1000 ft) of the low-altitude model [m]."""
    airspeed_offset_mps: float = 0.5
    """Added to the vehicle's speed to get the filter's ``V`` [m/s] (spec)."""

    def __post_init__(self) -> None:
        _check(self.speed_at_6m_mps >= 0.0, "wind speed must be >= 0")
        _check(self.roughness_length_ft > 0.0, "roughness length must be > 0")
        _check(
            0.0 < self.turbulence_min_height_m <= self.turbulence_max_height_m,
            "turbulence height bounds must be positive and ordered",
        )
        _check(self.airspeed_offset_mps > 0.0, "airspeed offset must be > 0")
        if self.direction_enu_rad is not None:
            _check(math.isfinite(self.direction_enu_rad), "direction must be finite")


@dataclass(frozen=True)
class SensorConfig:
    """What the autopilot measures and how it estimates (spec, "Sensors").

    Disabled, :meth:`PelicanSwarm.sensed` returns the truth (noise-free mode).
    """

    enabled: bool = True
    """Noisy sensors and the estimator on; off, the sensed state is the truth."""
    orientation_beta_per_s: float = 1.0 / 100.0
    """``beta`` of the orientation error's Gauss-Markov process [1/s] (spec)."""
    orientation_sigma_rad: float = 0.0005
    """Per-sample drive of the orientation error [rad] (spec)."""
    orientation_rate_hz: float = 50.0
    """Orientation estimate rate [Hz] (spec)."""
    baro_tau_s: float = 300.0
    """Time constant of the barometric altitude error [s] (spec)."""
    baro_sigma_m: float = 0.03
    """Per-sample drive of the barometric error [m] (spec)."""
    baro_rate_hz: float = 50.0
    """Barometer rate [Hz] (spec)."""
    accel_sigma_mps2: float = 0.0025
    """Accelerometer white noise std [m/s²] (spec)."""
    gyro_sigma_radps: float = 0.0002
    """Gyroscope white noise std [rad/s] (spec)."""
    gps_rate_hz: float = 5.0
    """GPS fix rate [Hz] (spec)."""
    gps_delay_samples: int = 1
    """Fixes arrive this many samples late: 0 or 1 (spec: one sample)."""
    gps_common_tau_s: float = 120.0
    """Time constant of the common-mode GPS error shared by every vehicle [s]
    (spec: "a time constant of minutes")."""
    gps_common_sigma_m: float = 1.0
    """Stationary std of the common-mode horizontal error, per axis [m] (spec)."""
    gps_common_sigma_vertical_m: float = 1.5
    """Stationary std of the common-mode vertical error [m]."""
    gps_receiver_sigma_m: float = 0.002
    """Per-receiver white noise std, per axis [m] (spec's receiver noise)."""
    estimator_time_constant_xy_s: float = 2.5
    """Horizontal complementary-filter time constant [s] (ArduPilot
    ``AP_InertialNav`` default, ``INAV_TC_XY``)."""
    estimator_time_constant_z_s: float = 5.0
    """Vertical complementary-filter time constant [s] (``INAV_TC_Z``)."""

    def __post_init__(self) -> None:
        for name in (
            "orientation_rate_hz",
            "baro_rate_hz",
            "gps_rate_hz",
            "baro_tau_s",
            "gps_common_tau_s",
            "estimator_time_constant_xy_s",
            "estimator_time_constant_z_s",
        ):
            _check(getattr(self, name) > 0.0, f"{name} must be > 0")
        for name in (
            "orientation_beta_per_s",
            "orientation_sigma_rad",
            "baro_sigma_m",
            "accel_sigma_mps2",
            "gyro_sigma_radps",
            "gps_common_sigma_m",
            "gps_common_sigma_vertical_m",
            "gps_receiver_sigma_m",
        ):
            _check(getattr(self, name) >= 0.0, f"{name} must be >= 0")
        _check(self.gps_delay_samples in (0, 1), "gps_delay_samples must be 0 or 1")


@dataclass(frozen=True)
class BatteryConfig:
    """A LiPo pack that runs down with use and sags under load.

    The open-circuit voltage falls linearly with the charge used, the terminal
    voltage sags by ``internal_resistance_ohm`` times the current, and the current
    grows as ``thrust^1.5`` (ideal rotor power). The voltage caps the thrust through
    the spec's ``F <= Cvb0 + Cvb1 vb``; an empty pack cuts the motors. Disabled,
    the pack stays full at 12 V.
    """

    enabled: bool = True
    """Drain and sag on; off, a constant 12 V (the model's maximum)."""
    hover_endurance_s: float = 900.0
    """Time a full pack hovers the vehicle [s] (Pelican with a 3S pack: ~15 min)."""
    hover_current_a: float = 18.0
    """Current drawn at hover thrust [A] (about 200 W at 11.1 V)."""
    idle_current_a: float = 0.5
    """Current of the electronics with the motors idle [A]."""
    full_voltage_v: float = 12.4
    """Open-circuit voltage of a full pack [V]."""
    empty_voltage_v: float = 10.2
    """Open-circuit voltage of an empty pack (3.4 V per cell) [V]."""
    internal_resistance_ohm: float = 0.02
    """Internal resistance of the pack [ohm]."""
    initial_fraction: float = 1.0
    """Charge fraction at construction and at each reset, 0..1."""

    def __post_init__(self) -> None:
        _check(self.hover_endurance_s > 0.0, "hover_endurance_s must be > 0")
        _check(self.hover_current_a > 0.0, "hover_current_a must be > 0")
        _check(self.idle_current_a >= 0.0, "idle_current_a must be >= 0")
        _check(self.internal_resistance_ohm >= 0.0, "resistance must be >= 0")
        _check(
            self.full_voltage_v > self.empty_voltage_v > 0.0,
            "voltages must satisfy full > empty > 0",
        )
        _check(0.0 <= self.initial_fraction <= 1.0, "initial_fraction must be 0..1")

    @property
    def capacity_c(self) -> float:
        """Charge of a full pack [C = A s], from the hover endurance."""
        return self.hover_current_a * self.hover_endurance_s


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle in the local ENU frame [m]."""

    min_enu_m: tuple[float, float, float]
    """Corner with the smallest east, north and up coordinates [m]."""
    max_enu_m: tuple[float, float, float]
    """Corner with the largest east, north and up coordinates [m]."""
    name: str = ""
    """Label reported in crash events."""

    def __post_init__(self) -> None:
        lo = np.asarray(self.min_enu_m, dtype=np.float64)
        hi = np.asarray(self.max_enu_m, dtype=np.float64)
        _check(lo.shape == (3,) and hi.shape == (3,), "box corners must be 3-vectors")
        _check(bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))), "finite box")
        _check(bool(np.all(lo <= hi)), "box min corner must not exceed max corner")

    def ned_bounds(self) -> FloatArray:
        """(6,) ``min_n, min_e, min_d, max_n, max_e, max_d`` [m]."""
        a = frames.enu_to_ned(self.min_enu_m)
        b = frames.enu_to_ned(self.max_enu_m)
        return np.concatenate([np.minimum(a, b), np.maximum(a, b)])


@dataclass(frozen=True)
class WorldConfig:
    """Obstacles and collisions. A collision is a crash: motors off, fall, stop."""

    obstacles: tuple[Box, ...] = ()
    """Box obstacles of the scenario."""
    collisions: bool = True
    """Vehicle-vehicle, obstacle and hard-landing crashes on."""
    vehicle_collision_distance_m: float = 1.0
    """Two vehicles whose centres come closer than this collide [m]."""
    vehicle_radius_m: float = 0.35
    """A vehicle touches a box when its centre is this close [m] (Pelican: 0.21 m
    arms plus 10-inch propellers)."""
    max_touchdown_speed_mps: float = 3.0
    """Meeting the ground faster than this is a crash [m/s]."""

    def __post_init__(self) -> None:
        _check(self.vehicle_collision_distance_m >= 0.0, "collision distance >= 0")
        _check(self.vehicle_radius_m >= 0.0, "vehicle radius must be >= 0")
        _check(self.max_touchdown_speed_mps > 0.0, "touchdown speed must be > 0")

    def boxes_ned(self) -> FloatArray:
        """(B, 6) NED bounds of the obstacles (see :meth:`Box.ned_bounds`)."""
        if not self.obstacles:
            return np.zeros((0, 6))
        return np.stack([b.ned_bounds() for b in self.obstacles])


@dataclass(frozen=True)
class SimConfig:
    """Every realism setting of a simulated world; all on by default."""

    wind: WindConfig = field(default_factory=WindConfig)
    """Mean wind and turbulence."""
    sensors: SensorConfig = field(default_factory=SensorConfig)
    """Sensors and estimator."""
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    """Battery drain, sag and thrust cap."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """Obstacles and collisions."""

    @classmethod
    def ideal(cls, world: WorldConfig | None = None) -> SimConfig:
        """Calm air, perfect sensors, an endless battery and, unless a ``world`` is
        given, no collisions: only the model's own dynamics (and process noise)."""
        return cls(
            wind=WindConfig(enabled=False),
            sensors=SensorConfig(enabled=False),
            battery=BatteryConfig(enabled=False),
            world=world if world is not None else WorldConfig(collisions=False),
        )

    def pack(
        self, rate_hz: float, hover_thrust_n: float, wind_direction_enu_rad: float
    ) -> FloatArray:
        """The settings as the kernels' float vector (``layout.C_*``).

        Args:
            rate_hz: the swarm's internal step rate [Hz], for sensor schedules.
            hover_thrust_n: the airframe's weight [N], for the battery current.
            wind_direction_enu_rad: the wind direction actually used (drawn by the
                swarm when ``wind.direction_enu_rad`` is None).
        """
        w, s, b, o = self.wind, self.sensors, self.battery, self.world
        dt_s = 1.0 / rate_hz
        cfg = np.zeros(lay.CFG_SIZE)
        chi = frames.yaw_enu_to_ned(wind_direction_enu_rad)
        cfg[lay.C_WIND_ON] = float(w.enabled and w.speed_at_6m_mps > 0.0)
        cfg[lay.C_W20] = w.speed_at_6m_mps
        cfg[lay.C_WIND_COS] = math.cos(chi)
        cfg[lay.C_WIND_SIN] = math.sin(chi)
        cfg[lay.C_Z0_FT] = w.roughness_length_ft
        cfg[lay.C_TURB_ON] = float(w.turbulence)
        cfg[lay.C_TURB_MIN_H_FT] = w.turbulence_min_height_m / 0.3048
        cfg[lay.C_TURB_MAX_H_FT] = w.turbulence_max_height_m / 0.3048
        cfg[lay.C_AIRSPEED_OFFSET] = w.airspeed_offset_mps

        att_decim = max(round(rate_hz / s.orientation_rate_hz), 1)
        baro_decim = max(round(rate_hz / s.baro_rate_hz), 1)
        gps_decim = max(round(rate_hz / s.gps_rate_hz), 1)
        gps_dt_s = gps_decim * dt_s
        cm_decay = math.exp(-gps_dt_s / s.gps_common_tau_s)
        drive = math.sqrt(1.0 - cm_decay * cm_decay)
        cfg[lay.C_SENS_ON] = float(s.enabled)
        cfg[lay.C_ATT_DECIM] = att_decim
        cfg[lay.C_ATT_DECAY] = math.exp(-s.orientation_beta_per_s * att_decim * dt_s)
        cfg[lay.C_ATT_SIGMA] = s.orientation_sigma_rad
        cfg[lay.C_BARO_DECIM] = baro_decim
        cfg[lay.C_BARO_DECAY] = math.exp(-baro_decim * dt_s / s.baro_tau_s)
        cfg[lay.C_BARO_SIGMA] = s.baro_sigma_m
        cfg[lay.C_ACC_SIGMA] = s.accel_sigma_mps2
        cfg[lay.C_GYR_SIGMA] = s.gyro_sigma_radps
        cfg[lay.C_GPS_DECIM] = gps_decim
        cfg[lay.C_GPS_DELAY] = s.gps_delay_samples
        cfg[lay.C_GPS_CM_DECAY] = cm_decay
        cfg[lay.C_GPS_CM_DRIVE_H] = drive * s.gps_common_sigma_m
        cfg[lay.C_GPS_CM_DRIVE_V] = drive * s.gps_common_sigma_vertical_m
        cfg[lay.C_GPS_RX_SIGMA] = s.gps_receiver_sigma_m
        # AP_InertialNav::update_gains: k1 = 3/tc, k2 = 3/tc^2, k3 = 1/tc^3.
        tc_xy = s.estimator_time_constant_xy_s
        tc_z = s.estimator_time_constant_z_s
        cfg[lay.C_K1_XY] = 3.0 / tc_xy
        cfg[lay.C_K2_XY] = 3.0 / tc_xy**2
        cfg[lay.C_K3_XY] = 1.0 / tc_xy**3
        cfg[lay.C_K1_Z] = 3.0 / tc_z
        cfg[lay.C_K2_Z] = 3.0 / tc_z**2
        cfg[lay.C_K3_Z] = 1.0 / tc_z**3

        cfg[lay.C_BAT_ON] = float(b.enabled)
        cfg[lay.C_BAT_CAPACITY_AS] = b.capacity_c
        cfg[lay.C_BAT_FULL_V] = b.full_voltage_v
        cfg[lay.C_BAT_EMPTY_V] = b.empty_voltage_v
        cfg[lay.C_BAT_R] = b.internal_resistance_ohm
        cfg[lay.C_BAT_HOVER_I] = b.hover_current_a
        cfg[lay.C_BAT_HOVER_F] = hover_thrust_n
        cfg[lay.C_BAT_IDLE_I] = b.idle_current_a

        cfg[lay.C_COLL_ON] = float(o.collisions)
        cfg[lay.C_COLL_DIST] = o.vehicle_collision_distance_m
        cfg[lay.C_VEH_RADIUS] = o.vehicle_radius_m
        cfg[lay.C_TOUCHDOWN_MAX_SPEED] = o.max_touchdown_speed_mps
        return cfg
