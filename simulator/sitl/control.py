"""The SITL autopilot's own flight controller: position, velocity, height, heading.

A cascade in the style of ArduCopter's ``AC_PosControl``, written for the Pelican
model of ``pelican-model.md``:

1. a *reference* (position and velocity, ENU) is moved towards what the flight
   mode asks for under acceleration limits, so a step in the commanded velocity
   becomes a ramp (ArduCopter's jerk-limited shaping, simplified to an
   acceleration limit), and a position is approached along a square-root
   profile that stops on the point;
2. position error -> velocity correction (P), velocity error -> acceleration
   (PI, with anti-windup), plus the model's linear drag as a feed-forward;
3. acceleration -> tilt (the thrust vector) and thrust; tilt -> the model's
   commanded pitch and roll through the identified loop's steady-state gain
   ``-kp0 / angle_rad_per_count`` (0.745: the angle the attitude loop settles at
   per radian commanded), thrust -> throttle through the inverse thrust map.

The controller knows the airframe (mass, drag, thrust map) as a tuned autopilot
does, but not the wind: the velocity integrators take that up.

Pure: no I/O, no clock; the caller passes ``dt_s``. Imports only the simulator's
parameters and command type.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.frames import wrap_angle_rad
from simulator.params import PelicanParams
from simulator.vehicle import AttitudeCommand

__all__ = ["ControllerGains", "FlightController", "FlightLimits", "NavEstimate"]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class NavEstimate:
    """What the flight controller knows of its vehicle (the estimator's output)."""

    position_enu_m: Vec3
    """Position in the vehicle's local ENU frame [m]; z is the height."""
    velocity_enu_mps: Vec3
    """Velocity, ENU [m/s]."""
    roll_rad: float
    """Roll [rad], positive right side down."""
    pitch_rad: float
    """Pitch [rad], positive nose up."""
    yaw_ned_rad: float
    """Heading, clockwise from north [rad] (MAVLink's yaw)."""
    body_rates_radps: Vec3
    """Body rates ``(p, q, r)`` of the forward-right-down body [rad/s]."""
    on_ground: bool
    """The vehicle rests on the ground."""
    position_valid: bool = True
    """The estimator has had a GPS fix (the position is not dead reckoning)."""
    crashed: bool = False
    """The vehicle has crashed (it stays down)."""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the cascade (ArduCopter ``PSC_*`` defaults where they fit)."""

    position_xy: float = 1.0
    """Horizontal position error -> velocity [1/s] (``PSC_POSXY_P``)."""
    velocity_xy: float = 2.0
    """Horizontal velocity error -> acceleration [1/s] (``PSC_VELXY_P``)."""
    velocity_xy_i: float = 0.6
    """Horizontal velocity error integral gain [1/s²] (takes up wind)."""
    integrator_xy_max_mps2: float = 2.0
    """Bound of the horizontal integrator's acceleration [m/s²]."""
    position_z: float = 1.0
    """Height error -> climb rate [1/s] (``PSC_POSZ_P``)."""
    velocity_z: float = 4.0
    """Climb rate error -> vertical acceleration [1/s]."""
    velocity_z_i: float = 1.5
    """Climb rate error integral gain [1/s²]."""
    integrator_z_max_mps2: float = 3.0
    """Bound of the vertical integrator's acceleration [m/s²]."""
    yaw: float = 2.0
    """Heading error -> yaw rate [1/s]."""


@dataclass(frozen=True)
class FlightLimits:
    """Speed, acceleration and lean limits (ArduCopter defaults, SI)."""

    speed_xy_mps: float = 10.0
    """Largest horizontal speed the reference may take (``WPNAV_SPEED``)."""
    climb_mps: float = 2.5
    """Largest climb rate (``WPNAV_SPEED_UP``, ``PILOT_SPEED_UP``)."""
    descent_mps: float = 1.5
    """Largest descent rate (``WPNAV_SPEED_DN``)."""
    accel_xy_mps2: float = 2.5
    """Horizontal acceleration of the reference (``WPNAV_ACCEL``)."""
    accel_z_mps2: float = 2.5
    """Vertical acceleration of the reference (``PILOT_ACCEL_Z``)."""
    jerk_xy_mps3: float = 5.0
    """Horizontal jerk of a GUIDED velocity target's reference (``PSC_JERK_XY``):
    with ``accel_xy_mps2`` it sets the time constant ``accel / jerk`` (0.5 s) at
    which the reference's velocity approaches the target."""
    lean_max_rad: float = math.radians(30.0)
    """Largest tilt the controller asks for (``ANGLE_MAX``, 30°)."""
    leash_xy_m: float = 3.0
    """The reference is kept within this distance of the vehicle [m]."""
    leash_z_m: float = 2.0
    """... and within this height of it [m]."""
    yaw_rate_max_radps: float = math.radians(90.0)
    """Largest yaw rate asked for [rad/s] (``ATC_RATE_Y_MAX``-like)."""

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"FlightLimits.{name} must be > 0, got {value}")


def _limit_norm(x: float, y: float, limit: float) -> tuple[float, float]:
    norm = math.hypot(x, y)
    if norm <= limit or norm == 0.0:
        return x, y
    return x * limit / norm, y * limit / norm


def _clamp(value: float, low: float, high: float) -> float:
    return min(high, max(low, value))


class FlightController:
    """Reference shaping plus the position/velocity/height cascade of one vehicle.

    Args:
        params: the airframe the controller is tuned for.
        gains: cascade gains.
        limits: speeds, accelerations and lean.
    """

    def __init__(
        self,
        params: PelicanParams,
        gains: ControllerGains | None = None,
        limits: FlightLimits | None = None,
    ) -> None:
        self._p = params
        self._gains = gains if gains is not None else ControllerGains()
        self._limits = limits if limits is not None else FlightLimits()
        self._angle_gain = -params.kp0 / params.angle_rad_per_count
        self._yaw_rate_gain = params.kr0 / (
            params.yaw_rate_radps_per_count * params.kr1
        )
        self._ref_pos: list[float] = [0.0, 0.0, 0.0]
        self._ref_vel: list[float] = [0.0, 0.0, 0.0]
        self._ref_acc: list[float] = [0.0, 0.0, 0.0]
        self._int_xy: list[float] = [0.0, 0.0]
        self._int_z = 0.0

    @property
    def limits(self) -> FlightLimits:
        """The limits the controller flies to."""
        return self._limits

    @property
    def reference_position_enu_m(self) -> Vec3:
        """Where the reference is [m, ENU]."""
        return (self._ref_pos[0], self._ref_pos[1], self._ref_pos[2])

    @property
    def reference_velocity_enu_mps(self) -> Vec3:
        """How fast the reference moves [m/s, ENU]."""
        return (self._ref_vel[0], self._ref_vel[1], self._ref_vel[2])

    def reset(self, estimate: NavEstimate, keep_velocity: bool = False) -> None:
        """Put the reference on the vehicle and clear the integrators.

        Args:
            estimate: where the vehicle is.
            keep_velocity: start the reference at the vehicle's velocity (a mode
                change in flight) instead of at rest.
        """
        self._ref_pos = list(estimate.position_enu_m)
        self._ref_vel = list(estimate.velocity_enu_mps) if keep_velocity else [0.0] * 3
        self._ref_acc = [0.0, 0.0, 0.0]
        self._int_xy = [0.0, 0.0]
        self._int_z = 0.0

    # ----------------------------------------------------------- the reference
    def shape_velocity(self, velocity_enu_mps: Vec3, dt_s: float) -> None:
        """Move the reference's velocity towards ``velocity_enu_mps`` and advance it.

        The target is first limited to the speed limits, then approached at the
        acceleration limits.
        """
        lim = self._limits
        vx, vy = _limit_norm(velocity_enu_mps[0], velocity_enu_mps[1], lim.speed_xy_mps)
        vz = _clamp(velocity_enu_mps[2], -lim.descent_mps, lim.climb_mps)
        dx, dy = _limit_norm(
            vx - self._ref_vel[0], vy - self._ref_vel[1], lim.accel_xy_mps2 * dt_s
        )
        step_z = lim.accel_z_mps2 * dt_s
        dz = _clamp(vz - self._ref_vel[2], -step_z, step_z)
        self._ref_vel[0] += dx
        self._ref_vel[1] += dy
        self._ref_vel[2] += dz
        self._ref_acc = [dx / dt_s, dy / dt_s, dz / dt_s]
        for k in range(3):
            self._ref_pos[k] += self._ref_vel[k] * dt_s

    def shape_velocity_jerk_limited(self, velocity_enu_mps: Vec3, dt_s: float) -> None:
        """As :meth:`shape_velocity`, with ArduCopter's kinematic shaping of a
        GUIDED velocity target horizontally (``AC_PosControl::input_vel_accel_xy``):
        the velocity error asks for an acceleration ``error * jerk / accel``,
        limited to the acceleration limit, which the reference's acceleration
        approaches at the jerk limit. A step in the target becomes a first-order
        approach with time constant ``accel / jerk``; the planner's 15 Hz steps are
        smoothed as the real autopilot smooths them (its velocity follows a target
        about 0.6 s late, measured on ArduCopter SITL). Vertically as
        :meth:`shape_velocity`.
        """
        lim = self._limits
        vx, vy = _limit_norm(velocity_enu_mps[0], velocity_enu_mps[1], lim.speed_xy_mps)
        gain = lim.jerk_xy_mps3 / lim.accel_xy_mps2
        ax, ay = _limit_norm(
            gain * (vx - self._ref_vel[0]),
            gain * (vy - self._ref_vel[1]),
            lim.accel_xy_mps2,
        )
        dax, day = _limit_norm(
            ax - self._ref_acc[0], ay - self._ref_acc[1], lim.jerk_xy_mps3 * dt_s
        )
        acc_x, acc_y = self._ref_acc[0] + dax, self._ref_acc[1] + day
        vz = _clamp(velocity_enu_mps[2], -lim.descent_mps, lim.climb_mps)
        step_z = lim.accel_z_mps2 * dt_s
        dz = _clamp(vz - self._ref_vel[2], -step_z, step_z)
        self._ref_vel[0] += acc_x * dt_s
        self._ref_vel[1] += acc_y * dt_s
        self._ref_vel[2] += dz
        self._ref_acc = [acc_x, acc_y, dz / dt_s]
        for k in range(3):
            self._ref_pos[k] += self._ref_vel[k] * dt_s

    def shape_position(
        self, target_enu_m: Vec3, dt_s: float, speed_xy_mps: float | None = None
    ) -> None:
        """Move the reference towards ``target_enu_m`` and stop on it.

        The velocity asked of the reference follows the square-root profile
        ``min(speed, sqrt(2 a d), k d)`` along the remaining distance ``d``,
        horizontally and vertically, so it arrives without overshoot.
        """
        lim = self._limits
        speed_xy = lim.speed_xy_mps if speed_xy_mps is None else speed_xy_mps
        ex = target_enu_m[0] - self._ref_pos[0]
        ey = target_enu_m[1] - self._ref_pos[1]
        ez = target_enu_m[2] - self._ref_pos[2]
        dist_xy = math.hypot(ex, ey)
        # Braking from v at the acceleration limit takes v²/2a; the factor keeps the
        # reference's own velocity ramp from overshooting the point.
        k = 0.5 / dt_s
        v_xy = min(speed_xy, math.sqrt(2.0 * lim.accel_xy_mps2 * dist_xy), k * dist_xy)
        if dist_xy > 0.0:
            vx, vy = v_xy * ex / dist_xy, v_xy * ey / dist_xy
        else:
            vx = vy = 0.0
        v_z = min(math.sqrt(2.0 * lim.accel_z_mps2 * abs(ez)), k * abs(ez))
        vz = math.copysign(v_z, ez)
        self.shape_velocity((vx, vy, vz), dt_s)

    def _leash(self, estimate: NavEstimate) -> None:
        lim = self._limits
        pos = estimate.position_enu_m
        ex, ey = self._ref_pos[0] - pos[0], self._ref_pos[1] - pos[1]
        ex, ey = _limit_norm(ex, ey, lim.leash_xy_m)
        self._ref_pos[0], self._ref_pos[1] = pos[0] + ex, pos[1] + ey
        ez = _clamp(self._ref_pos[2] - pos[2], -lim.leash_z_m, lim.leash_z_m)
        self._ref_pos[2] = pos[2] + ez

    def hold_height_with_climb_rate(
        self, estimate: NavEstimate, climb_mps: float, dt_s: float
    ) -> None:
        """Attitude flight: the horizontal reference follows the vehicle, the
        vertical one moves at ``climb_mps``."""
        self._ref_pos[0], self._ref_pos[1] = (
            estimate.position_enu_m[0],
            estimate.position_enu_m[1],
        )
        self._ref_vel[0], self._ref_vel[1] = (
            estimate.velocity_enu_mps[0],
            estimate.velocity_enu_mps[1],
        )
        lim = self._limits
        vz = _clamp(climb_mps, -lim.descent_mps, lim.climb_mps)
        step_z = lim.accel_z_mps2 * dt_s
        dz = _clamp(vz - self._ref_vel[2], -step_z, step_z)
        self._ref_vel[2] += dz
        self._ref_acc = [0.0, 0.0, dz / dt_s]
        self._ref_pos[2] += self._ref_vel[2] * dt_s

    # ------------------------------------------------------------------ output
    def _thrust_to_throttle(self, thrust_n: float) -> float:
        p = self._p
        if thrust_n <= p.cth0:
            return 0.0
        return _clamp(p.throttle_for_thrust(thrust_n), 0.0, 1.0)

    def _vertical(self, estimate: NavEstimate, dt_s: float, tilt_cos: float) -> float:
        """Throttle that tracks the vertical reference."""
        g = self._gains
        p = self._p
        vz = estimate.velocity_enu_mps[2]
        v_cmd = self._ref_vel[2] + g.position_z * (
            self._ref_pos[2] - estimate.position_enu_m[2]
        )
        err = v_cmd - vz
        accel = self._ref_acc[2] + g.velocity_z * err + self._int_z
        # Thrust for the acceleration, the weight and the model's vertical drag
        # (``kw``, spec), divided by the tilt so its vertical part is what is needed.
        thrust = p.mass_kg * (p.gravity_mps2 + accel - p.kw * vz) / tilt_cos
        cap = p.battery_thrust_cap_n(p.battery_max_v)
        saturated = (thrust >= cap and err > 0.0) or (thrust <= 0.0 and err < 0.0)
        if not saturated:
            self._int_z = _clamp(
                self._int_z + g.velocity_z_i * err * dt_s,
                -g.integrator_z_max_mps2,
                g.integrator_z_max_mps2,
            )
        return self._thrust_to_throttle(_clamp(thrust, 0.0, cap))

    def _yaw_rate_command(
        self, estimate: NavEstimate, yaw_ned_rad: float | None, yaw_rate_radps: float
    ) -> float:
        rate = yaw_rate_radps
        if yaw_ned_rad is not None:
            rate += self._gains.yaw * wrap_angle_rad(yaw_ned_rad - estimate.yaw_ned_rad)
        lim = self._limits.yaw_rate_max_radps
        rate = _clamp(rate, -lim, lim)
        # The model's yaw loop settles at ``_yaw_rate_gain`` x the commanded rate.
        return _clamp(rate / self._yaw_rate_gain, -4.4, 4.4)

    def command(
        self,
        estimate: NavEstimate,
        dt_s: float,
        yaw_ned_rad: float | None,
        yaw_rate_radps: float = 0.0,
    ) -> AttitudeCommand:
        """The attitude command that tracks the reference.

        Args:
            estimate: the vehicle's state.
            dt_s: time since the last call [s].
            yaw_ned_rad: heading to hold (clockwise from north), or None.
            yaw_rate_radps: yaw rate to add (feed-forward or rate control) [rad/s].
        """
        g = self._gains
        p = self._p
        self._leash(estimate)
        pos, vel = estimate.position_enu_m, estimate.velocity_enu_mps
        vcx = self._ref_vel[0] + g.position_xy * (self._ref_pos[0] - pos[0])
        vcy = self._ref_vel[1] + g.position_xy * (self._ref_pos[1] - pos[1])
        ex, ey = vcx - vel[0], vcy - vel[1]
        # Acceleration asked for, plus the drag the tilt must also overcome
        # (``kuv``, spec; the wind is the integrator's business).
        ax = self._ref_acc[0] + g.velocity_xy * ex + self._int_xy[0] - p.kuv * vel[0]
        ay = self._ref_acc[1] + g.velocity_xy * ey + self._int_xy[1] - p.kuv * vel[1]
        a_max = p.gravity_mps2 * math.tan(self._limits.lean_max_rad)
        saturated = math.hypot(ax, ay) > a_max
        ax, ay = _limit_norm(ax, ay, a_max)
        if not saturated:
            for k, err in enumerate((ex, ey)):
                self._int_xy[k] = _clamp(
                    self._int_xy[k] + g.velocity_xy_i * err * dt_s,
                    -g.integrator_xy_max_mps2,
                    g.integrator_xy_max_mps2,
                )
        # ENU acceleration -> forward/right of the heading (ENU yaw = pi/2 - psi).
        yaw_enu = 0.5 * math.pi - estimate.yaw_ned_rad
        a_fwd = ax * math.cos(yaw_enu) + ay * math.sin(yaw_enu)
        a_right = ax * math.sin(yaw_enu) - ay * math.cos(yaw_enu)
        pitch = -math.atan2(a_fwd, p.gravity_mps2)
        roll = math.atan2(a_right * math.cos(pitch), p.gravity_mps2)
        return self._attitude_out(
            estimate, dt_s, roll, pitch, yaw_ned_rad, yaw_rate_radps
        )

    def attitude(
        self,
        estimate: NavEstimate,
        dt_s: float,
        roll_rad: float,
        pitch_rad: float,
        yaw_ned_rad: float | None,
        yaw_rate_radps: float,
        climb_mps: float,
    ) -> AttitudeCommand:
        """Fly a given attitude while climbing at ``climb_mps`` (guided attitude)."""
        lean = self._limits.lean_max_rad
        self.hold_height_with_climb_rate(estimate, climb_mps, dt_s)
        self._leash(estimate)
        return self._attitude_out(
            estimate,
            dt_s,
            _clamp(roll_rad, -lean, lean),
            _clamp(pitch_rad, -lean, lean),
            yaw_ned_rad,
            yaw_rate_radps,
        )

    def attitude_at_throttle(
        self,
        estimate: NavEstimate,
        dt_s: float,
        roll_rad: float,
        pitch_rad: float,
        yaw_ned_rad: float | None,
        yaw_rate_radps: float,
        throttle: float,
    ) -> AttitudeCommand:
        """Fly a given attitude at a given throttle, 0..1 (guided attitude with
        thrust as thrust). The reference follows the vehicle, so that a later
        height hold starts from where it is (``init_z_controller``)."""
        del dt_s
        lean = self._limits.lean_max_rad
        self.reset(estimate, keep_velocity=True)
        return AttitudeCommand(
            pitch_rad=_clamp(pitch_rad, -lean, lean) / self._angle_gain,
            roll_rad=_clamp(roll_rad, -lean, lean) / self._angle_gain,
            throttle=_clamp(throttle, 0.0, 1.0),
            yaw_rate_rad_s=self._yaw_rate_command(
                estimate, yaw_ned_rad, yaw_rate_radps
            ),
        )

    def _attitude_out(
        self,
        estimate: NavEstimate,
        dt_s: float,
        roll_rad: float,
        pitch_rad: float,
        yaw_ned_rad: float | None,
        yaw_rate_radps: float,
    ) -> AttitudeCommand:
        tilt_cos = max(0.5, math.cos(estimate.roll_rad) * math.cos(estimate.pitch_rad))
        throttle = self._vertical(estimate, dt_s, tilt_cos)
        return AttitudeCommand(
            pitch_rad=pitch_rad / self._angle_gain,
            roll_rad=roll_rad / self._angle_gain,
            throttle=throttle,
            yaw_rate_rad_s=self._yaw_rate_command(
                estimate, yaw_ned_rad, yaw_rate_radps
            ),
        )
