"""A swarm of simulated Pelican quadrotors, stepped together at a fixed rate.

:class:`PelicanSwarm` is the simulator's public face: it owns every array of the
model (NED, SI) and steps all vehicles at once through the compiled kernel
:func:`simulator.kernels.swarm.step_swarm`, so one process can fly a hundred
vehicles many times faster than real time. Commands go in and truth comes out in the
project's conventions: commands in the model's own (see :class:`AttitudeCommand`),
states in ENU through :mod:`simulator.frames`.

Decisions are made at construction (rate, noise, seeds) and every buffer is
allocated there: :meth:`PelicanSwarm.step` allocates nothing per step.

Must not import anything of the project outside ``simulator`` (import-linter).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import numpy.typing as npt

from simulator import frames
from simulator.kernels import layout as lay
from simulator.kernels.swarm import step_swarm
from simulator.params import PelicanParams
from simulator.vehicle import AttitudeCommand, VehicleTruth

__all__ = ["PelicanSwarm"]

_log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

_GRID_SPACING_M = 2.0
_GRID_COLUMNS = 10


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
    internal step of ``1 / rate_hz`` seconds updates the thrust (slew limit or
    relaxation, battery cap), integrates the other twelve states with one RK4 step,
    and applies ground contact.

    Args:
        num_vehicles: number of vehicles, at least 1.
        params: the airframe; the identified Pelican by default.
        rate_hz: internal step rate [Hz]; 200 Hz by default.
        seed: seed of every random stream; the same seed gives the same flight.
        process_noise: add the spec's process noise (std 0.2 at QRSim's 50 Hz).

    Raises:
        ValueError: for a non-positive vehicle count or rate.
    """

    def __init__(
        self,
        num_vehicles: int,
        params: PelicanParams | None = None,
        rate_hz: float = 200.0,
        seed: int = 0,
        process_noise: bool = True,
    ) -> None:
        if num_vehicles < 1:
            raise ValueError(f"num_vehicles must be >= 1, got {num_vehicles}")
        if not math.isfinite(rate_hz) or rate_hz <= 0.0:
            raise ValueError(f"rate_hz must be positive and finite, got {rate_hz}")
        self._params = params if params is not None else PelicanParams()
        self._n = int(num_vehicles)
        self._rate_hz = float(rate_hz)
        self._dt_s = 1.0 / self._rate_hz
        self._seed = int(seed)
        self._process_noise = bool(process_noise)
        p = self._params
        self._prm = p.pack()
        self._noise_std = (
            p.process_noise_std
            * math.sqrt(self._rate_hz / p.process_noise_reference_rate_hz)
            if self._process_noise
            else 0.0
        )
        self._steps = 0

        n = self._n
        self._state = np.zeros((n, lay.STATE_SIZE))
        self._cmd = np.zeros((n, lay.CMD_SIZE))
        self._air_ned = np.zeros((n, 3))
        self._battery_v = np.full(n, p.battery_max_v)
        self._on_ground = np.ones(n, dtype=np.bool_)
        self._specific_force = np.zeros((n, 3))
        self._specific_force[:, 2] = -p.gravity_mps2
        self._streams = np.array(
            [
                np.random.SeedSequence(self._seed, spawn_key=(i,)).generate_state(
                    1, dtype=np.uint64
                )[0]
                for i in range(n)
            ],
            dtype=np.uint64,
        )
        self._work = np.zeros((6, lay.ODE_SIZE))
        self._scratch = np.zeros(lay.ODE_SIZE)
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
        command, so it stays (nearly) put until commanded otherwise.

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
        if on_ground:
            x[lay.F] = 0.0
            self._cmd[i] = 0.0
        else:
            x[lay.F] = self._params.weight_n
            self._cmd[i] = 0.0
            self._cmd[i, lay.CMD_THROTTLE] = self._params.hover_throttle
        self._specific_force[i] = (0.0, 0.0, -self._params.gravity_mps2)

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
        """Set the air velocity (wind) vehicle ``index`` flies in [m/s, ENU].

        The seam for wind models: the velocity is held until changed.

        Raises:
            IndexError: for an index out of range.
            ValueError: for a non-finite velocity.
        """
        i = self._check_index(index)
        air = np.asarray(air_velocity_enu_mps, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(air)):
            raise ValueError("air velocity must be finite")
        self._air_ned[i] = frames.enu_to_ned(air)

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
        step_swarm(
            n_steps,
            self._dt_s,
            self._prm,
            self._state,
            self._cmd,
            self._air_ned,
            self._battery_v,
            self._on_ground,
            self._noise_std,
            self._streams,
            self._work,
            self._scratch,
            self._specific_force,
        )
        self._steps += n_steps
        return n_steps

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

    def specific_force_body_mps2(self, index: int) -> FloatArray:
        """True accelerometer reading ``(u', v', w') - g_b`` of the last step [m/s²].

        Forward-right-down body frame; at rest it reads ``(0, 0, -g)``.
        """
        return np.array(self._specific_force[self._check_index(index)])

    def state_ned(self) -> FloatArray:
        """(N, 13) raw model state in NED (a copy; see ``kernels.layout``)."""
        return self._state.copy()
