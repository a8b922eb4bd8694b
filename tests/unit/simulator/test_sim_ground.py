"""Ground contact: at rest until thrust exceeds weight; never below ground."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import AttitudeCommand, PelicanParams, PelicanSwarm, SimConfig

PARAMS = PelicanParams()


def test_resting_vehicle_stays_put_level_and_still() -> None:
    swarm = PelicanSwarm(num_vehicles=1, seed=1, process_noise=True)
    swarm.reset_vehicle(0, position_enu_m=(3.0, -4.0, 0.0), yaw_enu_rad=1.0)
    swarm.set_command(
        0,
        AttitudeCommand(pitch_rad=0.5, roll_rad=-0.5, throttle=0.55, yaw_rate_rad_s=2),
    )
    swarm.step(5.0)
    truth = swarm.truth(0)
    assert truth.on_ground
    np.testing.assert_array_equal(truth.position_enu_m, (3.0, -4.0, 0.0))
    np.testing.assert_array_equal(truth.velocity_enu_mps, 0.0)
    np.testing.assert_array_equal(truth.body_rates_radps, 0.0)
    assert truth.roll_rad == 0.0
    assert truth.pitch_rad == 0.0
    assert truth.yaw_enu_rad == pytest.approx(1.0)
    assert truth.thrust_n < PARAMS.weight_n
    np.testing.assert_allclose(
        swarm.specific_force_body_mps2(0), (0.0, 0.0, -PARAMS.gravity_mps2)
    )


def test_lifts_off_when_thrust_exceeds_weight() -> None:
    swarm = PelicanSwarm(num_vehicles=1, seed=1, process_noise=False)
    swarm.set_command(0, AttitudeCommand(throttle=0.7))
    swarm.step(2.0)
    truth = swarm.truth(0)
    assert not truth.on_ground
    assert truth.height_m > 1.0
    assert truth.velocity_enu_mps[2] > 0.0


def test_descent_stops_on_the_ground_never_below() -> None:
    swarm = PelicanSwarm(num_vehicles=1, seed=2, process_noise=True, config=SimConfig())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 3.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.5))
    landed_at = None
    for k in range(400):
        swarm.step(0.01)
        truth = swarm.truth(0)
        assert truth.height_m >= 0.0
        if truth.on_ground and landed_at is None:
            landed_at = k
    assert landed_at is not None
    truth = swarm.truth(0)
    assert truth.on_ground
    assert truth.height_m == 0.0
    np.testing.assert_array_equal(truth.velocity_enu_mps, 0.0)
    assert truth.roll_rad == 0.0
    assert truth.pitch_rad == 0.0
    assert not truth.crashed


def test_reset_above_ground_hovers() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 5.0))
    assert not swarm.truth(0).on_ground
    assert swarm.command(0).throttle == pytest.approx(PARAMS.hover_throttle)
    swarm.step(1.0)
    assert swarm.truth(0).height_m == pytest.approx(5.0, abs=1e-6)


def test_reset_below_ground_is_raised_to_ground() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, -2.0))
    assert swarm.truth(0).on_ground
    assert swarm.truth(0).height_m == 0.0
