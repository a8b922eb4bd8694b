"""Sensors and estimator against the spec: noise-free mode, GPS timing and common
mode, Gauss-Markov errors, accelerometer and gyro noise, estimated velocity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import (
    AttitudeCommand,
    BatteryConfig,
    PelicanParams,
    PelicanSwarm,
    SensorConfig,
    SimConfig,
    WindConfig,
    WorldConfig,
)
from simulator.__main__ import _hover_commands

PARAMS = PelicanParams()
G = PARAMS.gravity_mps2


def with_sensors(**kwargs: float | bool) -> SimConfig:
    return SimConfig(
        wind=WindConfig(enabled=False),
        sensors=SensorConfig(**kwargs),  # type: ignore[arg-type]
        battery=BatteryConfig(enabled=False),
        world=WorldConfig(collisions=False),
    )


def test_noise_free_mode_senses_the_truth() -> None:
    config = SimConfig(sensors=SensorConfig(enabled=False))
    swarm = PelicanSwarm(num_vehicles=2, seed=3, config=config)
    swarm.reset_vehicle(0, position_enu_m=(1.0, 2.0, 8.0), yaw_enu_rad=0.4)
    swarm.set_command(0, AttitudeCommand(pitch_rad=-0.1, throttle=0.6))
    swarm.step(2.0)
    truth, sensed = swarm.truth(0), swarm.sensed(0)
    np.testing.assert_array_equal(sensed.position_enu_m, truth.position_enu_m)
    np.testing.assert_array_equal(sensed.velocity_enu_mps, truth.velocity_enu_mps)
    np.testing.assert_array_equal(sensed.body_rates_radps, truth.body_rates_radps)
    assert (sensed.roll_rad, sensed.pitch_rad, sensed.yaw_enu_rad) == (
        truth.roll_rad,
        truth.pitch_rad,
        truth.yaw_enu_rad,
    )
    assert 0.99 < sensed.battery_fraction < 1.0
    np.testing.assert_array_equal(
        swarm.sensed_positions_enu_m(), swarm.positions_enu_m()
    )


def test_sensed_state_differs_from_truth_with_sensors_on() -> None:
    swarm = PelicanSwarm(num_vehicles=1, seed=3, config=SimConfig())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 8.0))
    swarm.step(2.0)
    assert not np.array_equal(
        swarm.sensed(0).position_enu_m, swarm.truth(0).position_enu_m
    )


def test_gps_is_5_hz_and_one_sample_late() -> None:
    config = with_sensors(
        gps_common_sigma_m=0.0,
        gps_common_sigma_vertical_m=0.0,
        gps_receiver_sigma_m=0.0,
    )
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=config)
    swarm.set_command(0, AttitudeCommand(throttle=0.7))  # climbing: position changes
    history = {}
    for k in range(1, 16):
        swarm.step(0.2)
        history[k] = swarm.truth(0).position_enu_m
        readings = swarm.sensor_readings(0)
        assert readings.gps_fix_count == k - 1
        if k >= 2:
            assert readings.gps_measured_at_s == pytest.approx(0.2 * (k - 1))
            np.testing.assert_allclose(
                readings.gps_position_enu_m, history[k - 1], atol=1e-9
            )
    swarm.step(0.1)  # between ticks the fix is held
    assert swarm.sensor_readings(0).gps_fix_count == 14


def test_position_valid_only_after_the_first_fix() -> None:
    swarm = PelicanSwarm(num_vehicles=1, config=with_sensors())
    assert not swarm.sensed(0).position_valid
    swarm.step(0.2)
    assert not swarm.sensed(0).position_valid  # measured, not delivered yet
    swarm.step(0.2)
    assert swarm.sensed(0).position_valid


def test_gps_errors_of_two_vehicles_are_correlated_above_0_9() -> None:
    swarm = PelicanSwarm(num_vehicles=2, seed=9, config=with_sensors())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 0.0))
    swarm.reset_vehicle(1, position_enu_m=(30.0, 0.0, 0.0))
    truths = [swarm.truth(i).position_enu_m for i in range(2)]
    errors: list[list[np.ndarray]] = [[], []]
    for _ in range(1500):  # 300 s at the GPS rate
        swarm.step(0.2)
        for i in range(2):
            fix = swarm.sensor_readings(i).gps_position_enu_m
            errors[i].append(fix - truths[i])
    a, b = np.array(errors[0]), np.array(errors[1])
    for axis in range(3):
        assert np.corrcoef(a[:, axis], b[:, axis])[0, 1] > 0.9
    assert not np.array_equal(a, b), "each receiver adds its own noise"
    assert np.max(np.abs(a)) > 0.1, "the common-mode error is of the order of a metre"


def test_orientation_and_baro_errors_are_gauss_markov() -> None:
    """Ensemble of resting vehicles: error std after T follows the GM formula."""
    n, duration_s = 150, 40.0
    swarm = PelicanSwarm(num_vehicles=n, seed=2, config=with_sensors())
    for i in range(n):
        swarm.reset_vehicle(i, position_enu_m=(3.0 * i, 0.0, 0.0))
    r0 = swarm.sensor_readings(0)
    assert r0.roll_rad == 0.0
    assert r0.baro_height_m == 0.0
    swarm.step(duration_s)
    readings = [swarm.sensor_readings(i) for i in range(n)]
    samples = duration_s * 50.0

    def gm_std(decay: float, sigma: float) -> float:
        return sigma * math.sqrt((1.0 - decay ** (2 * samples)) / (1.0 - decay**2))

    att = gm_std(math.exp(-0.01 * 0.02), 0.0005)
    roll_pitch = np.array([[r.roll_rad, r.pitch_rad] for r in readings])
    assert roll_pitch.std() == pytest.approx(att, rel=0.15)
    baro = np.array([r.baro_height_m for r in readings])
    assert baro.std() == pytest.approx(gm_std(math.exp(-0.02 / 300.0), 0.03), rel=0.15)


def test_accelerometer_and_gyro_noise_at_rest() -> None:
    swarm = PelicanSwarm(num_vehicles=1, seed=5, config=with_sensors())
    accel, gyro = [], []
    for _ in range(2000):
        swarm.step(0.005)
        r = swarm.sensor_readings(0)
        accel.append(r.accel_body_mps2)
        gyro.append(r.gyro_body_radps)
    accel_a, gyro_a = np.array(accel), np.array(gyro)
    np.testing.assert_allclose(accel_a.mean(axis=0), (0.0, 0.0, -G), atol=2e-4)
    np.testing.assert_allclose(accel_a.std(axis=0), 0.0025, rtol=0.1)
    np.testing.assert_allclose(gyro_a.std(axis=0), 0.0002, rtol=0.1)


def test_accelerometer_reads_specific_force_in_a_climb() -> None:
    config = with_sensors(accel_sigma_mps2=0.0)
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=config)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.8))
    swarm.step(0.5)
    reading = swarm.sensor_readings(0).accel_body_mps2
    np.testing.assert_allclose(reading, swarm.specific_force_body_mps2(0))
    # Thrust along body -z; drag reduces it as the climb speeds up.
    thrust_accel = swarm.truth(0).thrust_n / PARAMS.mass_kg
    w = -swarm.truth(0).velocity_enu_mps[2]
    assert reading[2] == pytest.approx(-thrust_accel + PARAMS.kw * w, rel=3e-3)


def test_estimated_velocity_tracks_the_truth_in_the_full_world() -> None:
    n = 6
    swarm = PelicanSwarm(num_vehicles=n, seed=8, config=SimConfig())
    reference = np.array([(8.0 * i, 0.0, 6.0) for i in range(n)])
    for i in range(n):
        swarm.reset_vehicle(i, position_enu_m=reference[i])
    commands = np.zeros((n, 4))
    velocity_errors, position_errors = [], []
    for k in range(1500):  # 30 s at 50 Hz
        _hover_commands(swarm, PARAMS.hover_throttle, reference, commands)
        swarm.set_commands(commands)
        swarm.step(0.02)
        if k >= 250:
            velocity_errors.append(
                swarm.sensed_velocities_enu_mps() - swarm.velocities_enu_mps()
            )
            position_errors.append(
                swarm.sensed_positions_enu_m()[:, :2] - swarm.positions_enu_m()[:, :2]
            )
    v_err = np.array(velocity_errors)
    rms = np.sqrt(np.mean(v_err**2, axis=(0, 1)))
    assert np.all(rms < 0.35), rms
    # Horizontal position errors are mostly the shared GPS error: close across
    # vehicles, and the estimate hovers close to where the controller wanted it.
    p_err = np.array(position_errors)
    spread = p_err.std(axis=1).mean()
    assert spread < 0.5
    assert not swarm.crashed().any()
