"""The velocity-height controller: planner velocity and height in, attitude out.

This is QRSim's reference velocity-height controller for the Pelican
(``shared/docs/pelican-model.md``, "The reference velocity-height controller"),
with three changes that the tests on the simulator justify:

- a drag feed-forward on the velocity loop. The Pelican's horizontal drag
  (``kuv``) and its attitude loop, which settles at about 0.75 of the commanded
  angle (``kp0`` against the 0.025°/count scale), leave the reference's pure
  proportional law some 30 % short of the target velocity in steady state: the
  feed-forward supplies the tilt that balances drag at the target speed;
- a small, clamped integral on the velocity error, in the world frame so that it
  does not spin with the heading, to cancel what the feed-forward misses (wind);
- tilt compensation of the throttle (divide by ``cos(roll) cos(pitch)``), so that
  leaning to accelerate does not cost height, a climb-rate feed-forward that
  balances the vertical drag, and stiffer height gains (Kpz 0.15 instead of 0.03:
  with the reference gains a 4 m/s velocity step costs 0.3 m of height).

Everything else is the reference: the target velocity rotated into the body frame
and clamped, pitch and roll clamped to ±0.34 rad, a proportional yaw-rate law
clamped to ±4.4 rad/s, and a throttle PID around the hover throttle whose
integrator is clamped and stops integrating while the output saturates
(anti-windup), and whose derivative acts on the measured climb rate, not on the
error, so that a jump of the reference height gives no derivative kick.

``step`` is a pure function of the gains, the controller memory, one reading, the
target and the time step; ``VelocityHeightPid`` keeps the memory for the agent.
"""

import math
from dataclasses import dataclass

from vehicle_agent.vehicle import AttitudeCommand, VehicleReading


@dataclass(frozen=True)
class PidGains:
    """Gains and limits of the velocity-height controller (SI units)."""

    velocity_p_rad_per_mps: float = 0.2
    """Kv: tilt per m/s of body-frame velocity error (reference: 0.15)."""
    velocity_i_rad_per_m: float = 0.05
    """Tilt per metre of integrated (world-frame) velocity error."""
    velocity_ff_rad_per_mps: float = 0.068
    """Tilt per m/s of target velocity: balances drag, kuv / (0.745 g)."""
    velocity_integral_limit_rad: float = 0.15
    """Largest tilt the velocity integrator may contribute, per axis [rad]."""
    velocity_integral_band_mps: float = 0.7
    """The velocity integrator only runs while the error is below this [m/s]:
    a step's transient would otherwise wind it up into an overshoot."""
    max_speed_mps: float = 5.0
    """The target horizontal speed is clamped to this norm [m/s]."""
    max_tilt_rad: float = 0.34
    """Pitch and roll commands are clamped to ±this [rad] (reference)."""
    yaw_p_per_s: float = 6.0
    """Kya: yaw rate per radian of heading error (reference: 6)."""
    max_yaw_rate_radps: float = 4.4
    """Yaw-rate command clamp [rad/s] (reference)."""
    hover_throttle: float = 0.59
    """Throttle that balances the weight (pelican-model.md: th ≈ 0.59)."""
    height_p_per_m: float = 0.15
    """Kpz: throttle per metre of height error (reference: 0.03)."""
    height_i_per_m_s: float = 0.01
    """Kiz: throttle per metre-second of integrated height error (reference:
    0.0008, likely per 50 Hz sample rather than per second)."""
    height_d_s_per_m: float = 0.06
    """Kdz: throttle per m/s of climb-rate error (reference: 0.04)."""
    height_integral_limit: float = 0.1
    """Largest throttle the height integrator may contribute."""
    climb_ff_per_mps: float = 0.045
    """Throttle per m/s of reference climb rate: balances the vertical drag,
    m |kw| / (dF/dth) at hover = 1.68 · 1.353 / 50.5 (pelican-model.md)."""
    tilt_compensation: bool = True
    """Divide the throttle by cos(roll) cos(pitch) so leaning keeps height."""
    min_tilt_cosine: float = 0.8
    """Floor of the tilt-compensation divisor (caps the boost at 25 %)."""
    position_p_per_s: float = 0.8
    """Hover and hold: target velocity per metre of position error [1/s]."""
    max_position_speed_mps: float = 2.0
    """Hover and hold: the position loop's speed limit [m/s]."""
    height_velocity_p_per_s: float = 1.0
    """Velocity interface: climb rate per metre of height error [1/s] (on top of
    the reference height's own rate)."""

    def __post_init__(self) -> None:
        for name in (
            "velocity_p_rad_per_mps",
            "velocity_i_rad_per_m",
            "velocity_ff_rad_per_mps",
            "velocity_integral_limit_rad",
            "velocity_integral_band_mps",
            "yaw_p_per_s",
            "height_p_per_m",
            "height_i_per_m_s",
            "height_d_s_per_m",
            "height_integral_limit",
            "climb_ff_per_mps",
            "position_p_per_s",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0")
        for name in ("max_speed_mps", "max_tilt_rad", "max_yaw_rate_radps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        if not 0.0 < self.hover_throttle < 1.0:
            raise ValueError("hover_throttle must be in (0, 1)")
        if not 0.0 < self.min_tilt_cosine <= 1.0:
            raise ValueError("min_tilt_cosine must be in (0, 1]")


@dataclass(frozen=True)
class ControlTarget:
    """What the controller steers to."""

    velocity_enu_mps: tuple[float, float]
    """Target horizontal velocity (east, north) [m/s]."""
    height_m: float
    """Reference height [m]."""
    yaw_enu_rad: float
    """Reference heading [rad], counter-clockwise from east."""
    climb_rate_mps: float = 0.0
    """Feed-forward of the reference height's rate of change [m/s]."""


@dataclass(frozen=True)
class PidMemory:
    """The controller's state between steps."""

    velocity_integral_enu_m: tuple[float, float] = (0.0, 0.0)
    """Integrated (east, north) velocity error [m]."""
    height_integral_m_s: float = 0.0
    """Integrated height error [m s]."""


def wrap_angle_rad(angle_rad: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def _finite(value: float) -> float:
    """Zero for NaN or infinity, so that one bad reading cannot poison the loop."""
    return value if math.isfinite(value) else 0.0


def position_hold_velocity(
    gains: PidGains,
    position_enu_m: tuple[float, float],
    hold_enu_m: tuple[float, float],
) -> tuple[float, float]:
    """Target velocity that flies back to ``hold_enu_m``: a clamped P law.

    Args:
        gains: uses ``position_p_per_s`` and ``max_position_speed_mps``.
        position_enu_m: current (east, north) position [m].
        hold_enu_m: the position to hold [m].

    Returns:
        (east, north) target velocity [m/s].
    """
    ve = gains.position_p_per_s * (hold_enu_m[0] - position_enu_m[0])
    vn = gains.position_p_per_s * (hold_enu_m[1] - position_enu_m[1])
    speed = math.hypot(ve, vn)
    if speed > gains.max_position_speed_mps:
        scale = gains.max_position_speed_mps / speed
        ve, vn = ve * scale, vn * scale
    return ve, vn


def climb_rate_for_height(
    gains: PidGains,
    height_m: float,
    reference_m: float,
    reference_rate_mps: float,
    max_climb_mps: float,
) -> float:
    """The vertical speed that flies the reference height, for a velocity target.

    Args:
        gains: uses ``height_velocity_p_per_s``.
        height_m: measured height [m].
        reference_m: reference height [m].
        reference_rate_mps: the reference's rate of change (feed-forward) [m/s].
        max_climb_mps: the result is clamped to ±this [m/s].

    Returns:
        Up velocity [m/s]; 0 for non-finite inputs.
    """
    climb = _finite(reference_rate_mps) + gains.height_velocity_p_per_s * _finite(
        reference_m - height_m
    )
    return _clamp(climb, -max_climb_mps, max_climb_mps)


def step(
    gains: PidGains,
    memory: PidMemory,
    reading: VehicleReading,
    target: ControlTarget,
    dt_s: float,
) -> tuple[AttitudeCommand, PidMemory]:
    """One step of the velocity-height controller.

    Args:
        gains: gains and limits.
        memory: the integrators from the previous step.
        reading: the vehicle's current state (ENU).
        target: target horizontal velocity, height, heading and climb rate.
        dt_s: time since the previous step [s]; 0 or less integrates nothing.

    Returns:
        The attitude command (model convention, every field within its clamp)
        and the memory for the next step.
    """
    dt = dt_s if math.isfinite(dt_s) and dt_s > 0.0 else 0.0
    yaw = _finite(reading.yaw_enu_rad)
    cos_y, sin_y = math.cos(yaw), math.sin(yaw)
    ve, vn = _finite(reading.velocity_enu_mps[0]), _finite(reading.velocity_enu_mps[1])
    vz = _finite(reading.velocity_enu_mps[2])

    # Target velocity: finite, clamped in norm (the reference clamps per axis).
    te, tn = _finite(target.velocity_enu_mps[0]), _finite(target.velocity_enu_mps[1])
    speed = math.hypot(te, tn)
    if speed > gains.max_speed_mps:
        # Scale factor first: te * max_speed could overflow for huge targets.
        scale = gains.max_speed_mps / speed
        te, tn = te * scale, tn * scale

    # World-frame velocity integrator, clamped so its tilt stays within its limit.
    ie, in_ = memory.velocity_integral_enu_m
    if gains.velocity_i_rad_per_m > 0.0:
        limit_m = gains.velocity_integral_limit_rad / gains.velocity_i_rad_per_m
        error_e, error_n = te - ve, tn - vn
        if math.hypot(error_e, error_n) < gains.velocity_integral_band_mps:
            ie = _clamp(ie + error_e * dt, -limit_m, limit_m)
            in_ = _clamp(in_ + error_n * dt, -limit_m, limit_m)
    else:
        ie = in_ = 0.0

    # Into the body frame: forward and right components of an ENU vector.
    def forward(e: float, n: float) -> float:
        return e * cos_y + n * sin_y

    def right(e: float, n: float) -> float:
        return e * sin_y - n * cos_y

    u, v = forward(ve, vn), right(ve, vn)
    ut, vt = forward(te, tn), right(te, tn)
    iu, iv = forward(ie, in_), right(ie, in_)

    # Forward acceleration needs negative pitch; rightward needs positive roll.
    accel_fwd = (
        gains.velocity_p_rad_per_mps * (ut - u)
        + gains.velocity_ff_rad_per_mps * ut
        + gains.velocity_i_rad_per_m * iu
    )
    accel_right = (
        gains.velocity_p_rad_per_mps * (vt - v)
        + gains.velocity_ff_rad_per_mps * vt
        + gains.velocity_i_rad_per_m * iv
    )
    pitch = _clamp(-accel_fwd, -gains.max_tilt_rad, gains.max_tilt_rad)
    roll = _clamp(accel_right, -gains.max_tilt_rad, gains.max_tilt_rad)

    # Heading: ENU yaw is counter-clockwise, the model's yaw rate clockwise.
    yaw_error = wrap_angle_rad(_finite(target.yaw_enu_rad) - yaw)
    yaw_rate = _clamp(
        -gains.yaw_p_per_s * yaw_error,
        -gains.max_yaw_rate_radps,
        gains.max_yaw_rate_radps,
    )

    # Height: PID around hover; derivative on the measured climb rate (no kick).
    height_error = _finite(target.height_m) - _finite(reading.height_m)
    climb_error = _finite(target.climb_rate_mps) - vz
    unsaturated = (
        gains.hover_throttle
        + gains.height_p_per_m * height_error
        + gains.height_d_s_per_m * climb_error
        + gains.climb_ff_per_mps * _finite(target.climb_rate_mps)
    )
    hz = memory.height_integral_m_s
    if reading.on_ground:
        pass  # resting on the ground: the error is not the controller's to integrate
    elif gains.height_i_per_m_s > 0.0:
        candidate = hz + height_error * dt
        limit_ms = gains.height_integral_limit / gains.height_i_per_m_s
        candidate = _clamp(candidate, -limit_ms, limit_ms)
        trial = unsaturated + gains.height_i_per_m_s * candidate
        # Conditional integration: never wind further into a saturated output.
        pushing_up = trial > 1.0 and height_error > 0.0
        pushing_down = trial < 0.0 and height_error < 0.0
        if not (pushing_up or pushing_down):
            hz = candidate
    else:
        hz = 0.0
    throttle = unsaturated + gains.height_i_per_m_s * hz
    if gains.tilt_compensation:
        tilt_cos = math.cos(_finite(reading.roll_rad)) * math.cos(
            _finite(reading.pitch_rad)
        )
        throttle /= max(tilt_cos, gains.min_tilt_cosine)
    throttle = _clamp(throttle, 0.0, 1.0)

    command = AttitudeCommand(
        pitch_rad=pitch,
        roll_rad=roll,
        throttle=throttle,
        yaw_rate_rad_s=yaw_rate,
        heading_enu_rad=_finite(target.yaw_enu_rad),
    )
    return command, PidMemory(
        velocity_integral_enu_m=(ie, in_),
        height_integral_m_s=hz,
    )


class VelocityHeightPid:
    """``step`` with its memory kept between calls (one per vehicle)."""

    def __init__(self, gains: PidGains | None = None) -> None:
        self.gains = gains if gains is not None else PidGains()
        self.memory = PidMemory()

    def reset(self) -> None:
        """Forget the integrators (on take-off, after a disarm)."""
        self.memory = PidMemory()

    def step(
        self, reading: VehicleReading, target: ControlTarget, dt_s: float
    ) -> AttitudeCommand:
        """One step; see :func:`step`."""
        command, self.memory = step(self.gains, self.memory, reading, target, dt_s)
        return command
