"""A swarm of simulated Pelican quadrotors, stepped together at a fixed rate.

:class:`PelicanSwarm` is the simulator's public face: it owns every array of the
model (NED, SI) and steps all vehicles at once through the compiled kernel
:func:`simulator.kernels.swarm.step_swarm`, so one process can fly a hundred
vehicles many times faster than real time. Commands go in and truth comes out in the
project's conventions: commands in the model's own (see :class:`AttitudeCommand`),
states in ENU through :mod:`simulator.frames`.

Decisions are made at construction (rate, noise, seeds, the :class:`SimConfig`
packed once into the kernels' float vector) and every buffer is allocated there:
:meth:`PelicanSwarm.step` allocates nothing per step. Events (crashes, empty
batteries) become dataclasses only when they happen.

Must not import anything of the project outside ``simulator`` (import-linter).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from simulator import frames
from simulator.config import Box, SimConfig
from simulator.events import SimEvent, decode_events
from simulator.kernels import layout as lay
from simulator.kernels.sensors import reset_estimator
from simulator.kernels.swarm import step_swarm
from simulator.kernels.wind import turbulence_initial
from simulator.params import PelicanParams
from simulator.vehicle import AttitudeCommand, SensedState, SensorReadings, VehicleTruth

__all__ = ["PelicanSwarm"]

_log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

_GRID_SPACING_M = 2.0
_GRID_COLUMNS = 10
_WORLD_SPAWN_KEY = 2**32
"""Spawn key of the world's random stream, apart from the vehicles' (0..N-1)."""


def _body_to_ned(phi: FloatArray, theta: FloatArray, psi: FloatArray) -> FloatArray:
    """Rotation matrices body-to-NED for ZYX Euler angles, shape (..., 3, 3)."""
    sphi, cphi = np.sin(phi), np.cos(phi)
    sth, cth = np.sin(theta), np.cos(theta)
    spsi, cpsi = np.sin(psi), np.cos(psi)
    rot = np.empty((*np.shape(phi), 3, 3))
    rot[..., 0, 0] = cth * cpsi
    rot[..., 0, 1] = sphi * sth * cpsi - cphi * spsi
    rot[..., 0, 2] = cphi * sth * cpsi + sphi * spsi
    rot[..., 1, 0] = cth * spsi
    rot[..., 1, 1] = sphi * sth * spsi + cphi * cpsi
    rot[..., 1, 2] = cphi * sth * spsi - sphi * cpsi
    rot[..., 2, 0] = -sth
    rot[..., 2, 1] = sphi * cth
    rot[..., 2, 2] = cphi * cth
    return rot


class PelicanSwarm:
    """``num_vehicles`` Pelican quadrotors stepped together (spec model, RK4).

    Every vehicle starts at rest on the ground, on a grid 2 m apart (ten per row
    along east, rows along north); place them with :meth:`reset_vehicle`. Each
    internal step of ``1 / rate_hz`` seconds updates the battery and the thrust,
    the air velocity (wind shear and turbulence), integrates the other twelve states
    with one RK4 step, applies ground contact and obstacles, updates the sensors and
    the estimator, then checks vehicle-vehicle collisions (see
    :mod:`simulator.kernels.swarm`).

    Args:
        num_vehicles: number of vehicles, at least 1.
        params: the airframe; the identified Pelican by default.
        rate_hz: internal step rate [Hz]; 200 Hz by default.
        seed: seed of every random stream; the same seed gives the same flight.
        process_noise: add the spec's process noise (std 0.2 at QRSim's 50 Hz).
        config: wind, sensors, battery and world. ``SimConfig()`` is the spec's
            world, every realism feature on. ``None`` (the default) means
            ``SimConfig.ideal()``: calm air, perfect sensors, an endless battery and
            no collisions, the behaviour of the first simulator API, which callers
            written against it keep until they pass a config.
        vehicle_keys: one key per vehicle naming its own random stream (default
            ``0 .. n-1``). The world's streams (wind direction, GPS common-mode
            error) depend on ``seed`` only, so separate processes that share a
            seed but use distinct keys fly distinct vehicles in the same world.

    Raises:
        ValueError: for a non-positive vehicle count or rate, or vehicle keys
            that are not ``num_vehicles`` distinct non-negative integers.
    """

    def __init__(
        self,
        num_vehicles: int,
        params: PelicanParams | None = None,
        rate_hz: float = 200.0,
        seed: int = 0,
        process_noise: bool = True,
        config: SimConfig | None = None,
        vehicle_keys: Sequence[int] | None = None,
    ) -> None:
        if num_vehicles < 1:
            raise ValueError(f"num_vehicles must be >= 1, got {num_vehicles}")
        if not math.isfinite(rate_hz) or rate_hz <= 0.0:
            raise ValueError(f"rate_hz must be positive and finite, got {rate_hz}")
        self._params = params if params is not None else PelicanParams()
        self._config = config if config is not None else SimConfig.ideal()
        self._n = int(num_vehicles)
        self._rate_hz = float(rate_hz)
        self._dt_s = 1.0 / self._rate_hz
        self._seed = int(seed)
        self._process_noise = bool(process_noise)
        p = self._params
        self._prm = p.pack()
        rate_ratio = self._rate_hz / p.process_noise_reference_rate_hz
        self._noise_std = (
            p.process_noise_std * math.sqrt(rate_ratio) if self._process_noise else 0.0
        )
        self._steps = 0

        world_rng = np.random.default_rng(
            np.random.SeedSequence(self._seed, spawn_key=(_WORLD_SPAWN_KEY,))
        )
        wind = self._config.wind
        self._wind_direction_enu_rad = (
            float(wind.direction_enu_rad)
            if wind.direction_enu_rad is not None
            else float(world_rng.uniform(-math.pi, math.pi))
        )
        self._cfg = self._config.pack(
            self._rate_hz, p.weight_n, self._wind_direction_enu_rad
        )
        sensors = self._config.sensors
        self._gps_common_ned = world_rng.standard_normal(3) * np.array(
            [
                sensors.gps_common_sigma_m,
                sensors.gps_common_sigma_m,
                sensors.gps_common_sigma_vertical_m,
            ]
        )
        self.set_obstacles(self._config.world.obstacles)

        n = self._n
        self._state = np.zeros((n, lay.STATE_SIZE))
        self._cmd = np.zeros((n, lay.CMD_SIZE))
        self._air_external_ned = np.zeros((n, 3))
        self._air_ned = np.zeros((n, 3))
        self._gust = np.zeros((n, 3))
        self._bat = np.zeros((n, lay.BAT_SIZE))
        self._sens = np.zeros((n, lay.SENS_SIZE))
        self._on_ground = np.ones(n, dtype=np.bool_)
        self._crashed = np.zeros(n, dtype=np.bool_)
        self._depleted = np.zeros(n, dtype=np.bool_)
        self._specific_force = np.zeros((n, 3))
        self._specific_force[:, 2] = -p.gravity_mps2
        keys = (
            list(range(n)) if vehicle_keys is None else [int(k) for k in vehicle_keys]
        )
        if (
            len(keys) != n
            or len(set(keys)) != n
            or not all(0 <= k < _WORLD_SPAWN_KEY for k in keys)
        ):
            raise ValueError("vehicle_keys: one distinct key in [0, 2**32) per vehicle")
        seeds = [np.random.SeedSequence(self._seed, spawn_key=(k,)) for k in keys]
        seeds.append(
            np.random.SeedSequence(self._seed, spawn_key=(_WORLD_SPAWN_KEY + 1,))
        )
        self._streams = np.array(
            [sq.generate_state(1, dtype=np.uint64)[0] for sq in seeds], dtype=np.uint64
        )
        self._spares = np.full(n + 1, np.nan)
        self._work = np.zeros((6, lay.ODE_SIZE))
        self._scratch = np.zeros(16)
        capacity = 2 * n + 8
        self._ev_int = np.zeros((capacity, lay.EVI_SIZE), dtype=np.int64)
        self._ev_float = np.zeros((capacity, lay.EVF_SIZE))
        self._ev_count = np.zeros(2, dtype=np.int64)
        self._order = np.arange(n, dtype=np.int64)
        self._events: list[SimEvent] = []
        for i in range(n):
            east = _GRID_SPACING_M * (i % _GRID_COLUMNS)
            north = _GRID_SPACING_M * (i // _GRID_COLUMNS)
            self.reset_vehicle(i, position_enu_m=(east, north, 0.0))

    # ------------------------------------------------------------------ properties
    @property
    def num_vehicles(self) -> int:
        """Number of vehicles."""
        return self._n

    @property
    def params(self) -> PelicanParams:
        """The airframe parameters."""
        return self._params

    @property
    def rate_hz(self) -> float:
        """Internal step rate [Hz]."""
        return self._rate_hz

    @property
    def dt_s(self) -> float:
        """Internal step [s]."""
        return self._dt_s

    @property
    def time_s(self) -> float:
        """Simulated time since construction [s] (steps taken times ``dt_s``)."""
        return self._steps * self._dt_s

    @property
    def step_count(self) -> int:
        """Internal steps taken since construction."""
        return self._steps

    # ------------------------------------------------------------------- commands
    def _check_index(self, index: int) -> int:
        i = int(index)
        if not 0 <= i < self._n:
            raise IndexError(f"vehicle index {index} out of range 0..{self._n - 1}")
        return i

    def reset_vehicle(
        self,
        index: int,
        position_enu_m: tuple[float, float, float] | npt.ArrayLike = (0.0, 0.0, 0.0),
        yaw_enu_rad: float = 0.0,
    ) -> None:
        """Place vehicle ``index`` at rest, level, heading ``yaw_enu_rad``.

        At zero height it rests on the ground with idle thrust and a zero command.
        Above the ground it hovers: thrust equal to the weight and a hover-throttle
        command, so it stays (nearly) put until commanded otherwise. A reset also
        clears a crash, recharges the battery to ``BatteryConfig.initial_fraction``,
        draws a stationary gust, and restarts the sensors as after a calibration
        (the estimate starts at the GPS position; no fix delivered yet).

        Args:
            index: vehicle index, 0..num_vehicles-1.
            position_enu_m: (3,) ENU position [m]; a negative height is raised to 0.
            yaw_enu_rad: heading, counter-clockwise from east [rad].

        Raises:
            IndexError: for an index out of range.
            ValueError: for a non-finite position or yaw.
        """
        i = self._check_index(index)
        pos_enu = np.asarray(position_enu_m, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(pos_enu)) and math.isfinite(yaw_enu_rad)):
            raise ValueError("reset_vehicle: position and yaw must be finite")
        pos_ned = frames.enu_to_ned(pos_enu)
        pos_ned[2] = min(pos_ned[2], 0.0)
        x = self._state[i]
        x[:] = 0.0
        x[lay.PX : lay.PZ + 1] = pos_ned
        x[lay.PSI] = frames.yaw_enu_to_ned(yaw_enu_rad)
        on_ground = pos_ned[2] >= 0.0
        self._on_ground[i] = on_ground
        self._crashed[i] = False
        if on_ground:
            x[lay.F] = 0.0
            self._cmd[i] = 0.0
        else:
            x[lay.F] = self._params.weight_n
            self._cmd[i] = 0.0
            self._cmd[i, lay.CMD_THROTTLE] = self._params.hover_throttle
        self._specific_force[i] = (0.0, 0.0, -self._params.gravity_mps2)
        self._gust[i] = 0.0
        if self._cfg[lay.C_WIND_ON] > 0.0 and self._cfg[lay.C_TURB_ON] > 0.0:
            turbulence_initial(
                self._gust[i],
                -pos_ned[2],
                self._cfg[lay.C_W20],
                self._cfg[lay.C_TURB_MIN_H_FT],
                self._cfg[lay.C_TURB_MAX_H_FT],
                self._streams,
                self._spares,
                i,
                self._scratch[9:15],
            )
        self._air_ned[i] = self._air_external_ned[i]
        battery = self._config.battery
        bat = self._bat[i]
        if battery.enabled:
            bat[lay.B_SOC] = battery.initial_fraction
            bat[lay.B_I] = battery.idle_current_a
            bat[lay.B_V] = (
                battery.empty_voltage_v
                + (battery.full_voltage_v - battery.empty_voltage_v)
                * battery.initial_fraction
                - battery.internal_resistance_ohm * battery.idle_current_a
            )
            self._depleted[i] = battery.initial_fraction <= 0.0
        else:
            bat[lay.B_SOC] = 1.0
            bat[lay.B_I] = 0.0
            bat[lay.B_V] = self._params.battery_max_v
            self._depleted[i] = False
        reset_estimator(
            self._sens[i], x, self._gps_common_ned, self.time_s, self._specific_force[i]
        )

    def set_obstacles(self, obstacles: tuple[Box, ...] | list[Box]) -> None:
        """Replace the world's box obstacles (a scenario change).

        Args:
            obstacles: the boxes, ENU; crash events name them by index and name.
        """
        boxes = tuple(obstacles)
        self._obstacles = boxes
        if boxes:
            self._boxes_ned = np.stack([b.ned_bounds() for b in boxes])
        else:
            self._boxes_ned = np.zeros((0, 6))

    @property
    def obstacles(self) -> tuple[Box, ...]:
        """The world's box obstacles."""
        return self._obstacles

    def set_command(self, index: int, command: AttitudeCommand) -> None:
        """Set the attitude command vehicle ``index`` flies until the next one.

        Values are clamped to the model's ranges (see :class:`AttitudeCommand`).

        Raises:
            IndexError: for an index out of range.
            ValueError: for a NaN or infinite value.
        """
        i = self._check_index(index)
        values = np.array(command.as_tuple(), dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"non-finite attitude command for vehicle {i}: {command}")
        self._cmd[i] = self._clamp(values)

    def set_commands(self, commands: npt.ArrayLike) -> None:
        """Set every vehicle's command at once.

        Args:
            commands: (num_vehicles, 4) columns ``pitch_rad, roll_rad, throttle,
                yaw_rate_rad_s`` in the convention of :class:`AttitudeCommand`;
                clamped to the model's ranges.

        Raises:
            ValueError: for a wrong shape or any NaN or infinite value.
        """
        values = np.asarray(commands, dtype=np.float64)
        if values.shape != (self._n, lay.CMD_SIZE):
            raise ValueError(
                f"commands must have shape ({self._n}, 4), got {values.shape}"
            )
        if not np.all(np.isfinite(values)):
            raise ValueError("non-finite attitude command")
        self._cmd[:] = self._clamp(values)

    def _clamp(self, values: FloatArray) -> FloatArray:
        p = self._params
        lo = np.array(
            [-p.pitch_limit_rad, -p.roll_limit_rad, 0.0, -p.yaw_rate_limit_radps]
        )
        hi = np.array(
            [p.pitch_limit_rad, p.roll_limit_rad, 1.0, p.yaw_rate_limit_radps]
        )
        return np.clip(values, lo, hi)

    def command(self, index: int) -> AttitudeCommand:
        """The (clamped) command vehicle ``index`` is flying."""
        c = self._cmd[self._check_index(index)]
        return AttitudeCommand(
            pitch_rad=float(c[0]),
            roll_rad=float(c[1]),
            throttle=float(c[2]),
            yaw_rate_rad_s=float(c[3]),
        )

    def set_air_velocity(self, index: int, air_velocity_enu_mps: npt.ArrayLike) -> None:
        """Set an external air velocity for vehicle ``index`` [m/s, ENU].

        A seam for other wind models (a gust front, a downwash): it is added to the
        configured mean wind and turbulence and held until changed.

        Raises:
            IndexError: for an index out of range.
            ValueError: for a non-finite velocity.
        """
        i = self._check_index(index)
        air = np.asarray(air_velocity_enu_mps, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(air)):
            raise ValueError("air velocity must be finite")
        self._air_external_ned[i] = frames.enu_to_ned(air)

    def air_velocity_enu_mps(self, index: int) -> FloatArray:
        """Total air velocity vehicle ``index`` flew in during the last step [m/s].

        Mean wind plus turbulence plus the external air velocity, ENU; zero while
        resting on the ground.
        """
        return frames.ned_to_enu(self._air_ned[self._check_index(index)])

    @property
    def config(self) -> SimConfig:
        """The world's settings."""
        return self._config

    @property
    def wind_direction_enu_rad(self) -> float:
        """Direction the mean wind blows towards, ENU [rad] (drawn if not set)."""
        return self._wind_direction_enu_rad

    def gps_common_error_enu_m(self) -> FloatArray:
        """(3,) the GPS error every receiver shares right now, ENU [m]."""
        return frames.ned_to_enu(self._gps_common_ned)

    # ---------------------------------------------------------------------- step
    def step(self, duration_s: float) -> int:
        """Advance every vehicle by ``round(duration_s * rate_hz)`` internal steps.

        Args:
            duration_s: simulated time to advance [s], >= 0.

        Returns:
            The number of internal steps taken.

        Raises:
            ValueError: for a negative or non-finite duration.
        """
        if not math.isfinite(duration_s) or duration_s < 0.0:
            raise ValueError(f"duration_s must be finite and >= 0, got {duration_s}")
        n_steps = round(duration_s * self._rate_hz)
        if n_steps == 0:
            return 0
        step_swarm(*self._kernel_args(n_steps))
        self._steps += n_steps
        if self._ev_count[0] or self._ev_count[1]:
            self._collect_events()
        return n_steps

    def _kernel_args(self, n_steps: int) -> tuple[Any, ...]:
        """The arguments of ``step_swarm`` for ``n_steps`` steps (tests reuse it)."""
        return (
            n_steps,
            self._steps,
            self._dt_s,
            self._prm,
            self._cfg,
            self._state,
            self._cmd,
            self._air_external_ned,
            self._air_ned,
            self._gust,
            self._bat,
            self._sens,
            self._gps_common_ned,
            self._on_ground,
            self._crashed,
            self._depleted,
            self._boxes_ned,
            self._noise_std,
            self._streams,
            self._spares,
            self._work,
            self._scratch,
            self._specific_force,
            self._ev_int,
            self._ev_float,
            self._ev_count,
            self._order,
        )

    # -------------------------------------------------------------------- events
    def _collect_events(self) -> None:
        count = int(self._ev_count[0])
        events = decode_events(
            self._ev_int[:count], self._ev_float[:count], self._obstacles
        )
        for event in events:
            _log.info(
                "simulator event %s vehicle=%d t=%.3f",
                type(event).__name__,
                event.vehicle_index,
                event.time_s,
            )
        self._events.extend(events)
        if self._ev_count[1]:
            _log.warning("simulator dropped %d events", int(self._ev_count[1]))
        self._ev_count[:] = 0

    def drain_events(self) -> list[SimEvent]:
        """Events since the last call (crashes, empty batteries), oldest first."""
        events = self._events
        self._events = []
        return events

    # --------------------------------------------------------------------- truth
    def truth(self, index: int) -> VehicleTruth:
        """The true state of vehicle ``index``, ENU (see :class:`VehicleTruth`)."""
        i = self._check_index(index)
        x = self._state[i]
        rot = _body_to_ned(x[lay.PHI], x[lay.THETA], x[lay.PSI])
        vel_ned = rot @ x[lay.U : lay.W + 1]
        return VehicleTruth.build(
            position_enu_m=frames.ned_to_enu(x[lay.PX : lay.PZ + 1]),
            velocity_enu_mps=frames.ned_to_enu(vel_ned),
            roll_rad=x[lay.PHI],
            pitch_rad=x[lay.THETA],
            yaw_enu_rad=frames.yaw_ned_to_enu(float(x[lay.PSI])),
            body_rates_radps=x[lay.P : lay.R + 1],
            thrust_n=x[lay.F],
            on_ground=bool(self._on_ground[i]),
            crashed=bool(self._crashed[i]),
        )

    def truths(self) -> list[VehicleTruth]:
        """The true state of every vehicle, in index order."""
        return [self.truth(i) for i in range(self._n)]

    def positions_enu_m(self) -> FloatArray:
        """(N, 3) true positions, ENU [m] (a copy)."""
        return frames.ned_to_enu(self._state[:, lay.PX : lay.PZ + 1])

    def velocities_enu_mps(self) -> FloatArray:
        """(N, 3) true ground velocities, ENU [m/s] (a copy)."""
        s = self._state
        rot = _body_to_ned(s[:, lay.PHI], s[:, lay.THETA], s[:, lay.PSI])
        vel_ned = np.einsum("nij,nj->ni", rot, s[:, lay.U : lay.W + 1])
        return frames.ned_to_enu(vel_ned)

    def yaws_enu_rad(self) -> FloatArray:
        """(N,) true headings, ENU, counter-clockwise from east, in [-pi, pi) [rad]."""
        return frames.yaws_ned_to_enu(self._state[:, lay.PSI])

    def thrusts_n(self) -> FloatArray:
        """(N,) rotor thrusts [N] (a copy)."""
        return self._state[:, lay.F].copy()

    def on_ground(self) -> npt.NDArray[np.bool_]:
        """(N,) resting-on-ground flags (a copy)."""
        return self._on_ground.copy()

    def crashed(self) -> npt.NDArray[np.bool_]:
        """(N,) crashed flags (a copy)."""
        return self._crashed.copy()

    def specific_force_body_mps2(self, index: int) -> FloatArray:
        """True accelerometer reading ``(u', v', w') - g_b`` of the last step [m/s²].

        Forward-right-down body frame; at rest it reads ``(0, 0, -g)``.
        """
        return np.array(self._specific_force[self._check_index(index)])

    def state_ned(self) -> FloatArray:
        """(N, 13) raw model state in NED (a copy; see ``kernels.layout``)."""
        return self._state.copy()

    # -------------------------------------------------------------------- sensed
    @property
    def sensors_enabled(self) -> bool:
        """False in noise-free mode, where the sensed state is the truth."""
        return self._config.sensors.enabled

    def sensed(self, index: int) -> SensedState:
        """What vehicle ``index``'s autopilot believes (see :class:`SensedState`)."""
        i = self._check_index(index)
        bat = self._bat[i]
        if not self.sensors_enabled:
            t = self.truth(i)
            return SensedState(
                position_enu_m=t.position_enu_m,
                velocity_enu_mps=t.velocity_enu_mps,
                roll_rad=t.roll_rad,
                pitch_rad=t.pitch_rad,
                yaw_enu_rad=t.yaw_enu_rad,
                body_rates_radps=t.body_rates_radps,
                thrust_n=t.thrust_n,
                on_ground=t.on_ground,
                crashed=t.crashed,
                battery_fraction=float(bat[lay.B_SOC]),
                battery_voltage_v=float(bat[lay.B_V]),
                position_valid=True,
            )
        sens = self._sens[i]
        position = frames.ned_to_enu(
            sens[lay.S_EST_BASE : lay.S_EST_BASE + 3]
            + sens[lay.S_EST_CORR : lay.S_EST_CORR + 3]
        )
        velocity = frames.ned_to_enu(sens[lay.S_EST_VEL : lay.S_EST_VEL + 3])
        rates = np.array(sens[lay.S_GYR : lay.S_GYR + 3])
        for v in (position, velocity, rates):
            v.setflags(write=False)
        return SensedState(
            position_enu_m=position,
            velocity_enu_mps=velocity,
            roll_rad=float(sens[lay.S_ATT_EST]),
            pitch_rad=float(sens[lay.S_ATT_EST + 1]),
            yaw_enu_rad=frames.yaw_ned_to_enu(float(sens[lay.S_ATT_EST + 2])),
            body_rates_radps=rates,
            thrust_n=float(self._state[i, lay.F]),
            on_ground=bool(self._on_ground[i]),
            crashed=bool(self._crashed[i]),
            battery_fraction=float(bat[lay.B_SOC]),
            battery_voltage_v=float(bat[lay.B_V]),
            position_valid=bool(sens[lay.S_GPS_COUNT] >= 1.0),
        )

    def sensed_all(self) -> list[SensedState]:
        """:meth:`sensed` for every vehicle, in index order."""
        return [self.sensed(i) for i in range(self._n)]

    def sensed_positions_enu_m(self) -> FloatArray:
        """(N, 3) estimated positions, ENU [m] (truth in noise-free mode)."""
        if not self.sensors_enabled:
            return self.positions_enu_m()
        s = self._sens
        return frames.ned_to_enu(
            s[:, lay.S_EST_BASE : lay.S_EST_BASE + 3]
            + s[:, lay.S_EST_CORR : lay.S_EST_CORR + 3]
        )

    def sensed_velocities_enu_mps(self) -> FloatArray:
        """(N, 3) estimated velocities, ENU [m/s] (truth in noise-free mode)."""
        if not self.sensors_enabled:
            return self.velocities_enu_mps()
        return frames.ned_to_enu(self._sens[:, lay.S_EST_VEL : lay.S_EST_VEL + 3])

    def sensed_yaws_enu_rad(self) -> FloatArray:
        """(N,) estimated headings, ENU [rad] (truth in noise-free mode)."""
        if not self.sensors_enabled:
            return self.yaws_enu_rad()
        return frames.yaws_ned_to_enu(self._sens[:, lay.S_ATT_EST + 2])

    def sensed_attitudes_rad(self) -> FloatArray:
        """(N, 2) estimated roll and pitch [rad] (the truth in noise-free mode)."""
        if not self.sensors_enabled:
            return self._state[:, lay.PHI : lay.THETA + 1].copy()
        return self._sens[:, lay.S_ATT_EST : lay.S_ATT_EST + 2].copy()

    def positions_valid(self) -> npt.NDArray[np.bool_]:
        """(N,) the estimate has had its first GPS fix (always in noise-free mode)."""
        if not self.sensors_enabled:
            return np.ones(self._n, dtype=np.bool_)
        return self._sens[:, lay.S_GPS_COUNT] >= 1.0

    def sensor_readings(self, index: int) -> SensorReadings:
        """The raw sensor outputs of vehicle ``index`` (see :class:`SensorReadings`).

        In noise-free mode they are the truth: GPS the true position, accelerometer
        the true specific force.
        """
        i = self._check_index(index)
        if not self.sensors_enabled:
            t = self.truth(i)
            return SensorReadings(
                gps_position_enu_m=t.position_enu_m,
                gps_measured_at_s=self.time_s,
                gps_fix_count=0,
                baro_height_m=t.height_m,
                accel_body_mps2=self.specific_force_body_mps2(i),
                gyro_body_radps=t.body_rates_radps,
                roll_rad=t.roll_rad,
                pitch_rad=t.pitch_rad,
                yaw_enu_rad=t.yaw_enu_rad,
            )
        sens = self._sens[i]
        return SensorReadings(
            gps_position_enu_m=frames.ned_to_enu(
                sens[lay.S_GPS_OUT : lay.S_GPS_OUT + 3]
            ),
            gps_measured_at_s=float(sens[lay.S_GPS_OUT_T]),
            gps_fix_count=int(sens[lay.S_GPS_COUNT]),
            baro_height_m=float(sens[lay.S_BARO_H]),
            accel_body_mps2=np.array(sens[lay.S_ACC : lay.S_ACC + 3]),
            gyro_body_radps=np.array(sens[lay.S_GYR : lay.S_GYR + 3]),
            roll_rad=float(sens[lay.S_ATT_EST]),
            pitch_rad=float(sens[lay.S_ATT_EST + 1]),
            yaw_enu_rad=frames.yaw_ned_to_enu(float(sens[lay.S_ATT_EST + 2])),
        )

    # ------------------------------------------------------------------- battery
    def battery_fractions(self) -> FloatArray:
        """(N,) remaining battery charge, 0..1."""
        return self._bat[:, lay.B_SOC].copy()

    def battery_voltages_v(self) -> FloatArray:
        """(N,) battery terminal voltages under load [V]."""
        return self._bat[:, lay.B_V].copy()

    def battery_currents_a(self) -> FloatArray:
        """(N,) battery currents [A]."""
        return self._bat[:, lay.B_I].copy()
