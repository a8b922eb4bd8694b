"""Hypothesis properties of the simulator: frames, clamping, kernels, hover."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from simulator import AttitudeCommand, PelicanParams, PelicanSwarm, SimConfig, frames
from simulator.kernels import rigid_body

PARAMS = PelicanParams()
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)
angle = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)


@given(vec3)
def test_enu_ned_round_trip(v: tuple[float, float, float]) -> None:
    np.testing.assert_array_equal(frames.enu_to_ned(frames.ned_to_enu(v)), v)


@given(angle)
def test_yaw_round_trip_and_range(yaw: float) -> None:
    psi = frames.yaw_enu_to_ned(yaw)
    back = frames.yaw_ned_to_enu(psi)
    assert -math.pi <= back < math.pi
    assert math.cos(back - yaw) > 1.0 - 1e-9
    assert math.sin(back - yaw) < 1e-6


@settings(deadline=None, max_examples=50)
@given(st.tuples(finite, finite, finite, finite))
def test_commands_always_within_limits(
    values: tuple[float, float, float, float],
) -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False)
    swarm.set_command(0, AttitudeCommand(*values))
    c = swarm.command(0)
    assert abs(c.pitch_rad) <= PARAMS.pitch_limit_rad
    assert abs(c.roll_rad) <= PARAMS.roll_limit_rad
    assert 0.0 <= c.throttle <= 1.0
    assert abs(c.yaw_rate_rad_s) <= PARAMS.yaw_rate_limit_radps


small = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)


@settings(deadline=None, max_examples=50)
@given(
    st.lists(small, min_size=12, max_size=12),
    st.floats(min_value=0.0, max_value=40.0),
    st.lists(small, min_size=3, max_size=3),
)
def test_derivatives_compiled_equals_python(
    x: list[float], thrust: float, air: list[float]
) -> None:
    prm = PARAMS.pack()
    xs = np.array(x)
    xs[4] = max(min(xs[4], 1.2), -1.2)  # away from the Euler singularity
    noise = np.zeros(6)
    a = np.empty(12)
    b = np.empty(12)
    args = (xs, thrust, 500.0, -200.0, 100.0, np.array(air), noise, prm)
    rigid_body.derivatives(*args, a)
    rigid_body.derivatives.py_func(*args, b)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


@settings(deadline=None, max_examples=20)
@given(
    st.floats(min_value=-100.0, max_value=100.0),
    st.floats(min_value=-100.0, max_value=100.0),
    st.floats(min_value=1.0, max_value=100.0),
    st.floats(min_value=-math.pi, max_value=math.pi),
)
def test_hover_holds_without_noise(e: float, n: float, h: float, yaw: float) -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(e, n, h), yaw_enu_rad=yaw)
    swarm.step(2.0)
    truth = swarm.truth(0)
    np.testing.assert_allclose(truth.position_enu_m, (e, n, h), atol=1e-6)
    assert abs(math.sin(truth.yaw_enu_rad - yaw)) < 1e-9
