"""Validation against pelican-model.md: step responses and the speed target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import AttitudeCommand, PelicanParams, PelicanSwarm, SimConfig
from simulator.__main__ import REAL_TIME_TARGET, run_bench

PARAMS = PelicanParams()


def _second_order_step(t: np.ndarray, target: float) -> np.ndarray:
    """Analytic response of ``x'' = kp1 (target - x) + kp2 x'`` from rest."""
    zeta_wn = -PARAMS.kp2 / 2.0
    wd = math.sqrt(PARAMS.kp1 - zeta_wn**2)
    envelope = np.exp(-zeta_wn * t)
    return target * (1.0 - envelope * (np.cos(wd * t) + zeta_wn / wd * np.sin(wd * t)))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_attitude_loop_step_response_matches_the_identified_model(axis: str) -> None:
    command = 0.1
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0))
    kwargs = {f"{axis}_rad": command}
    swarm.set_command(0, AttitudeCommand(throttle=PARAMS.hover_throttle, **kwargs))
    times = np.arange(1, 121) * 0.005
    angles = []
    for _ in times:
        swarm.step(0.005)
        truth = swarm.truth(0)
        angles.append(truth.pitch_rad if axis == "pitch" else truth.roll_rad)
    target = -PARAMS.kp0 / PARAMS.angle_rad_per_count * command
    expected = _second_order_step(times, target)
    np.testing.assert_allclose(angles, expected, atol=0.01 * target)
    # Damping ratio 0.91, natural frequency 13.4 rad/s: settled within 0.6 s.
    assert angles[-1] == pytest.approx(target, rel=0.01)
    assert max(angles) < 1.01 * target


def test_yaw_rate_loop_step_response_is_first_order() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0))
    swarm.set_command(
        0, AttitudeCommand(throttle=PARAMS.hover_throttle, yaw_rate_rad_s=-1.0)
    )
    swarm.step(0.2)
    steady = (PARAMS.kr0 / PARAMS.yaw_rate_radps_per_count) / PARAMS.kr1 * -1.0
    expected = steady * (1.0 - math.exp(PARAMS.kr1 * 0.2))
    assert swarm.truth(0).body_rates_radps[2] == pytest.approx(expected, rel=1e-3)


def test_thrust_loop_step_down_then_up() -> None:
    """Slew limit in both directions, settling on the thrust map."""
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 100.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.4))
    swarm.step(0.05)
    assert swarm.truth(0).thrust_n == pytest.approx(
        PARAMS.weight_n - PARAMS.tau1 * 0.05, rel=1e-9
    )
    swarm.step(0.5)
    assert swarm.truth(0).thrust_n == pytest.approx(PARAMS.thrust_n(0.4))


def test_bench_flies_100_vehicles_with_every_feature_on() -> None:
    """What ``simulator bench`` measures: wind, sensors, battery and collisions on,
    every vehicle airborne and none crashed. Its speed target (20x real time per
    CPU second) is checked by the bench itself in ``make bench``, not here."""
    result = run_bench(vehicles=100, rate_hz=200.0, duration_s=1.0)
    assert all(result["features"].values())
    assert result["crashed"] == 0
    assert result["airborne"] == 100
    assert result["cpu_real_time_factor"] > 0.0
    assert result["target_cpu_real_time_factor"] == REAL_TIME_TARGET
