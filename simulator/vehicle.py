"""What goes into and comes out of one simulated vehicle.

:class:`AttitudeCommand` is the Pelican model's input in the model's own
convention; :class:`VehicleTruth` is the true state and :class:`SensedState` the
autopilot's estimate of it, both already converted to ENU by
:mod:`simulator.frames`; :class:`SensorReadings` are the raw sensor outputs.
Leaf module: numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["AttitudeCommand", "SensedState", "SensorReadings", "VehicleTruth"]


@dataclass(frozen=True)
class AttitudeCommand:
    """Inputs of the Pelican's attitude autopilot, in the model's convention.

    These are exactly the spec's ``pt, rl, th, ya`` (``pelican-model.md``, inputs
    table), with NED aviation signs:

    - ``pitch_rad``: commanded pitch, positive raises the nose, so a *negative*
      pitch accelerates the vehicle forward (along its heading);
    - ``roll_rad``: commanded roll, positive lowers the right side and accelerates
      the vehicle to its right;
    - ``throttle``: 0..1; about 0.59 hovers (see ``PelicanParams.hover_throttle``);
    - ``yaw_rate_rad_s``: commanded yaw rate, positive turns clockwise seen from
      above (NED), i.e. *decreases* the ENU yaw.

    The swarm clamps every value to its range (pitch and roll ±0.9 rad, throttle
    0..1, yaw rate ±4.5 rad/s) and rejects NaN or infinite values with
    ``ValueError``. Beware that the identified roll/pitch loop settles at
    ``0.745 x`` the commanded angle (``kp0 / 4.36332e-4``): the model's fact, not a
    bug.
    """

    pitch_rad: float = 0.0
    """Commanded pitch [rad], positive nose up, clamped to ±0.9."""
    roll_rad: float = 0.0
    """Commanded roll [rad], positive right side down, clamped to ±0.9."""
    throttle: float = 0.0
    """Throttle, 0 (idle) .. 1 (full)."""
    yaw_rate_rad_s: float = 0.0
    """Commanded yaw rate [rad/s], positive clockwise from above, clamped to ±4.5."""

    def as_tuple(self) -> tuple[float, float, float, float]:
        """The command as ``(pitch_rad, roll_rad, throttle, yaw_rate_rad_s)``."""
        return (self.pitch_rad, self.roll_rad, self.throttle, self.yaw_rate_rad_s)


def _frozen(values: npt.ArrayLike) -> npt.NDArray[np.float64]:
    out = np.array(values, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class VehicleTruth:
    """The true state of one vehicle, ENU, as a read-only snapshot.

    Roll, pitch and the body rates keep the model's aviation convention
    (forward-right-down body, see :mod:`simulator.frames`), the same as
    :class:`AttitudeCommand`; only heading, positions and velocities are ENU.
    """

    position_enu_m: npt.NDArray[np.float64]
    """(3,) position in the local ENU frame [m]; z is the height above ground."""
    velocity_enu_mps: npt.NDArray[np.float64]
    """(3,) ground velocity in ENU [m/s]."""
    roll_rad: float
    """Roll [rad], positive right side down."""
    pitch_rad: float
    """Pitch [rad], positive nose up."""
    yaw_enu_rad: float
    """Heading [rad], counter-clockwise from east, in [-pi, pi)."""
    body_rates_radps: npt.NDArray[np.float64]
    """(3,) body rates ``(p, q, r)`` of the forward-right-down body frame [rad/s]."""
    thrust_n: float
    """Total rotor thrust [N]."""
    on_ground: bool
    """True while the vehicle rests on the ground."""
    crashed: bool = False
    """True once the vehicle has crashed (it stays down until reset)."""

    @classmethod
    def build(
        cls,
        *,
        position_enu_m: npt.ArrayLike,
        velocity_enu_mps: npt.ArrayLike,
        roll_rad: float,
        pitch_rad: float,
        yaw_enu_rad: float,
        body_rates_radps: npt.ArrayLike,
        thrust_n: float,
        on_ground: bool,
        crashed: bool = False,
    ) -> VehicleTruth:
        """Build a snapshot, copying the vectors into read-only float64 arrays."""
        return cls(
            position_enu_m=_frozen(position_enu_m),
            velocity_enu_mps=_frozen(velocity_enu_mps),
            roll_rad=float(roll_rad),
            pitch_rad=float(pitch_rad),
            yaw_enu_rad=float(yaw_enu_rad),
            body_rates_radps=_frozen(body_rates_radps),
            thrust_n=float(thrust_n),
            on_ground=bool(on_ground),
            crashed=bool(crashed),
        )

    @property
    def height_m(self) -> float:
        """Height above ground [m]."""
        return float(self.position_enu_m[2])

    @property
    def speed_mps(self) -> float:
        """Ground speed [m/s]."""
        return math.sqrt(float(np.dot(self.velocity_enu_mps, self.velocity_enu_mps)))


@dataclass(frozen=True, eq=False)
class SensedState:
    """What the vehicle's autopilot believes, ENU: the agent's view, never the truth.

    The same fields as :class:`VehicleTruth`, estimated from noisy sensors (see
    :mod:`simulator.kernels.sensors`), plus the battery. In noise-free mode
    (``SensorConfig(enabled=False)``) the kinematic fields equal the truth.
    """

    position_enu_m: npt.NDArray[np.float64]
    """(3,) estimated position, ENU [m]: GPS-aided horizontally, barometric height."""
    velocity_enu_mps: npt.NDArray[np.float64]
    """(3,) estimated ground velocity, ENU [m/s]."""
    roll_rad: float
    """Estimated roll [rad], positive right side down."""
    pitch_rad: float
    """Estimated pitch [rad], positive nose up."""
    yaw_enu_rad: float
    """Estimated heading [rad], counter-clockwise from east, in [-pi, pi)."""
    body_rates_radps: npt.NDArray[np.float64]
    """(3,) gyroscope reading ``(p, q, r)``, forward-right-down body [rad/s]."""
    thrust_n: float
    """Rotor thrust [N] (the autopilot's own output, not measured)."""
    on_ground: bool
    """Landed detector: True while the vehicle rests on the ground."""
    crashed: bool
    """True once the vehicle has crashed."""
    battery_fraction: float
    """Remaining battery charge, 0..1."""
    battery_voltage_v: float
    """Battery terminal voltage under the present load [V]."""
    position_valid: bool = True
    """False until the first GPS fix has been delivered after a reset."""

    @property
    def height_m(self) -> float:
        """Estimated height above the ground [m]."""
        return float(self.position_enu_m[2])


@dataclass(frozen=True, eq=False)
class SensorReadings:
    """The raw sensor outputs of one vehicle, ENU where they are vectors in space."""

    gps_position_enu_m: npt.NDArray[np.float64]
    """(3,) last delivered GPS fix, ENU [m]."""
    gps_measured_at_s: float
    """Simulated time at which that fix was measured (it arrives one sample late)."""
    gps_fix_count: int
    """Fixes delivered since the vehicle's last reset."""
    baro_height_m: float
    """Barometric height reading [m]."""
    accel_body_mps2: npt.NDArray[np.float64]
    """(3,) accelerometer, forward-right-down body [m/s²]; ``(0, 0, -g)`` at rest."""
    gyro_body_radps: npt.NDArray[np.float64]
    """(3,) gyroscope, forward-right-down body [rad/s]."""
    roll_rad: float
    """Orientation estimate: roll [rad]."""
    pitch_rad: float
    """Orientation estimate: pitch [rad]."""
    yaw_enu_rad: float
    """Orientation estimate: heading, ENU [rad]."""
