"""The velocity-height PID: signs, limits, anti-windup, tracking on the simulator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_agent.control import (
    ControlTarget,
    PidGains,
    PidMemory,
    VelocityHeightPid,
    position_hold_velocity,
    step,
)
from vehicle_agent.vehicle import VehicleReading

GAINS = PidGains()


def reading(
    velocity=(0.0, 0.0, 0.0), height_m=5.0, yaw=0.0, roll=0.0, pitch=0.0
) -> VehicleReading:
    return VehicleReading(
        position_enu_m=(0.0, 0.0, height_m),
        velocity_enu_mps=velocity,
        yaw_enu_rad=yaw,
        roll_rad=roll,
        pitch_rad=pitch,
    )


def command_for(target: ControlTarget, r: VehicleReading | None = None):
    cmd, _ = step(GAINS, PidMemory(), r or reading(), target, 0.02)
    return cmd


@pytest.mark.parametrize(
    ("yaw", "velocity", "pitch_sign", "roll_sign"),
    [
        (0.0, (1.0, 0.0), -1, 0),  # facing east, go east: nose down
        (0.0, (0.0, 1.0), 0, -1),  # facing east, go north (left): roll left
        (0.0, (0.0, -1.0), 0, 1),  # go south (right): roll right
        (math.pi / 2, (0.0, 1.0), -1, 0),  # facing north, go north
        (math.pi / 2, (1.0, 0.0), 0, 1),  # facing north, go east (right)
        (math.pi, (1.0, 0.0), 1, 0),  # facing west, go east: nose up (back)
    ],
)
def test_velocity_is_rotated_into_the_body_frame(yaw, velocity, pitch_sign, roll_sign):
    cmd = command_for(ControlTarget(velocity, 5.0, yaw), reading(yaw=yaw))
    assert np.sign(round(cmd.pitch_rad, 9)) == pitch_sign
    assert np.sign(round(cmd.roll_rad, 9)) == roll_sign


def test_hover_at_the_reference_height_gives_hover_throttle():
    cmd = command_for(ControlTarget((0.0, 0.0), 5.0, 0.0))
    assert cmd.throttle == pytest.approx(GAINS.hover_throttle)
    assert cmd.pitch_rad == cmd.roll_rad == cmd.yaw_rate_rad_s == 0.0


def test_yaw_rate_turns_towards_the_heading_clockwise_positive():
    # Target 0.5 rad counter-clockwise of the current heading: turn CCW, negative.
    cmd = command_for(ControlTarget((0.0, 0.0), 5.0, 0.5))
    assert cmd.yaw_rate_rad_s == pytest.approx(-GAINS.yaw_p_per_s * 0.5)
    # Across the wrap: from 3.1 rad to -3.1 rad is a short CCW turn.
    cmd = command_for(ControlTarget((0.0, 0.0), 5.0, -3.1), reading(yaw=3.1))
    assert cmd.yaw_rate_rad_s < 0.0
    assert abs(cmd.yaw_rate_rad_s) < 1.0


def test_a_jump_of_the_reference_height_gives_no_derivative_kick():
    before = command_for(ControlTarget((0.0, 0.0), 5.0, 0.0))
    after = command_for(ControlTarget((0.0, 0.0), 6.0, 0.0))
    kick = after.throttle - before.throttle
    assert kick == pytest.approx(GAINS.height_p_per_m, abs=1e-3)


def test_height_integrator_does_not_wind_up_while_saturated():
    memory = PidMemory()
    far_below = reading(height_m=0.5)
    for _ in range(5000):
        cmd, memory = step(
            GAINS, memory, far_below, ControlTarget((0, 0), 30.0, 0), 0.02
        )
    assert cmd.throttle == 1.0
    limit = GAINS.height_integral_limit / GAINS.height_i_per_m_s
    assert abs(memory.height_integral_m_s) <= limit
    # Once back at the reference, the output is not pinned by a wound integrator.
    cmd, memory = step(
        GAINS, memory, reading(height_m=30.0), ControlTarget((0, 0), 30.0, 0), 0.02
    )
    assert cmd.throttle < 0.75


def test_velocity_integrator_is_clamped_and_banded():
    memory = PidMemory()
    for _ in range(5000):
        _, memory = step(
            GAINS, memory, reading(), ControlTarget((5.0, 0.0), 5.0, 0.0), 0.02
        )
    # A 5 m/s error is outside the band: nothing integrated.
    assert memory.velocity_integral_enu_m == (0.0, 0.0)
    for _ in range(5000):
        _, memory = step(
            GAINS, memory, reading(), ControlTarget((0.5, 0.0), 5.0, 0.0), 0.02
        )
    limit = GAINS.velocity_integral_limit_rad / GAINS.velocity_i_rad_per_m
    assert memory.velocity_integral_enu_m[0] == pytest.approx(limit)


def test_position_hold_velocity_is_clamped():
    assert position_hold_velocity(GAINS, (0.0, 0.0), (1.0, 0.0)) == pytest.approx(
        (GAINS.position_p_per_s, 0.0)
    )
    ve, vn = position_hold_velocity(GAINS, (0.0, 0.0), (100.0, 100.0))
    assert math.hypot(ve, vn) == pytest.approx(GAINS.max_position_speed_mps)


def test_gains_are_validated():
    with pytest.raises(ValueError, match="hover_throttle"):
        PidGains(hover_throttle=1.5)
    with pytest.raises(ValueError, match="height_p_per_m"):
        PidGains(height_p_per_m=-1.0)


anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
moderate = st.floats(-1e6, 1e6)


@settings(max_examples=300, deadline=None)
@given(
    velocity=st.tuples(anything, anything, anything),
    height=anything,
    yaw=anything,
    roll=st.one_of(anything, st.floats(-1.5, 1.5)),
    pitch=st.one_of(anything, st.floats(-1.5, 1.5)),
    target_v=st.tuples(anything, anything),
    target_h=anything,
    target_yaw=anything,
    climb=anything,
    dt=st.one_of(anything, st.floats(0.0, 1.0)),
    steps=st.integers(1, 5),
)
def test_outputs_stay_within_limits_for_any_input(
    velocity, height, yaw, roll, pitch, target_v, target_h, target_yaw, climb, dt, steps
):
    r = VehicleReading((0.0, 0.0, height), velocity, yaw, roll, pitch)
    target = ControlTarget(target_v, target_h, target_yaw, climb)
    pid = VelocityHeightPid()
    for _ in range(steps):
        cmd = pid.step(r, target, dt)
        assert abs(cmd.pitch_rad) <= GAINS.max_tilt_rad
        assert abs(cmd.roll_rad) <= GAINS.max_tilt_rad
        assert 0.0 <= cmd.throttle <= 1.0
        assert abs(cmd.yaw_rate_rad_s) <= GAINS.max_yaw_rate_radps
        assert all(math.isfinite(x) for x in pid.memory.velocity_integral_enu_m)
        assert math.isfinite(pid.memory.height_integral_m_s)


# ----------------------------------------------------------- on the simulator


def fly_step(velocity_enu_mps, yaw_enu_rad, seed, height_m=5.0, duration_s=8.0):
    """Hover 3 s at ``height_m``, then step the target velocity; sample at 50 Hz."""
    from vehicle_agent.backends.sim import SimWorld

    world = SimWorld([(0.0, 0.0)], [yaw_enu_rad], seed=seed, process_noise=True)
    world._swarm.reset_vehicle(
        0, position_enu_m=(0, 0, height_m), yaw_enu_rad=yaw_enu_rad
    )
    pid = VelocityHeightPid()
    dt = 0.02
    for _ in range(150):
        r = world.read(0)
        world.send(0, pid.step(r, ControlTarget((0.0, 0.0), height_m, yaw_enu_rad), dt))
        world.advance(dt)
    target = ControlTarget(velocity_enu_mps, height_m, yaw_enu_rad)
    direction = np.array(velocity_enu_mps) / np.hypot(*velocity_enu_mps)
    speeds, heights = [], []
    for _ in range(round(duration_s / dt)):
        r = world.read(0)
        speeds.append(float(np.dot(r.velocity_enu_mps[:2], direction)))
        heights.append(r.height_m)
        world.send(0, pid.step(r, target, dt))
        world.advance(dt)
    return np.array(speeds), np.array(heights)


STEPS = [
    ((2.0, 0.0), 0.0),
    ((0.0, 2.0), 0.0),
    ((1.5, -1.5), 1.0),
    ((-1.0, 0.5), -2.0),
    ((4.0, 0.0), 0.0),
]


@pytest.mark.parametrize(("velocity", "yaw"), STEPS)
@pytest.mark.parametrize("seed", [0, 1])
def test_velocity_step_reached_within_3s_without_overshoot(velocity, yaw, seed):
    speeds, heights = fly_step(velocity, yaw, seed)
    target = math.hypot(*velocity)
    t = np.arange(len(speeds)) * 0.02
    reached = np.nonzero(speeds >= 0.9 * target)[0]
    assert len(reached), "never reached 90 % of the target"
    rise_s = t[reached[0]]
    overshoot = (speeds.max() - target) / target
    assert rise_s <= 3.0
    assert overshoot <= 0.20
    # Stays within 10 % once reached, and holds the height while flying.
    assert np.all(np.abs(speeds[t >= 3.0] - target) <= 0.1 * target + 0.1)
    assert np.max(np.abs(heights - 5.0)) <= 0.3
