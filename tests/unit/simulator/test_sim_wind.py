"""Wind against the spec: MIL-F-8785C shear profile and turbulence statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import (
    BatteryConfig,
    PelicanSwarm,
    SensorConfig,
    SimConfig,
    WindConfig,
    WorldConfig,
)
from simulator.kernels import wind as wind_kernels

FT = 0.3048
W20 = 2.0


def windy(turbulence: bool, direction: float = 0.5, speed: float = W20) -> SimConfig:
    return SimConfig(
        wind=WindConfig(
            speed_at_6m_mps=speed, direction_enu_rad=direction, turbulence=turbulence
        ),
        sensors=SensorConfig(enabled=False),
        battery=BatteryConfig(enabled=False),
        world=WorldConfig(collisions=False),
    )


def shear_formula(height_m: float, w20: float = W20) -> float:
    h_ft = height_m / FT
    return w20 * math.log(h_ft / 0.15) / math.log(20.0 / 0.15)


@pytest.mark.parametrize("height_m", [2.0, 20 * FT, 30.0])
def test_shear_profile_at_three_heights(height_m: float) -> None:
    direction = 0.5
    swarm = PelicanSwarm(
        num_vehicles=1, process_noise=False, config=windy(False, direction)
    )
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, height_m))
    swarm.step(0.005)
    air = swarm.air_velocity_enu_mps(0)
    expected = shear_formula(height_m)
    np.testing.assert_allclose(
        air,
        (expected * math.cos(direction), expected * math.sin(direction), 0.0),
        rtol=1e-6,
        atol=1e-9,
    )


def test_shear_equals_w20_at_20_ft_and_vanishes_at_the_ground() -> None:
    assert wind_kernels.shear_speed_mps(20 * FT, 3.0, 0.15) == pytest.approx(3.0)
    assert wind_kernels.shear_speed_mps(0.04 * FT, 3.0, 0.15) == 0.0
    # Between 0.05 ft and z0 the logarithm is negative: held at zero, not reversed.
    assert wind_kernels.shear_speed_mps(0.1 * FT, 3.0, 0.15) == 0.0
    assert wind_kernels.shear_speed_mps(
        10.0, 3.0, 0.15
    ) == wind_kernels.shear_speed_mps.py_func(10.0, 3.0, 0.15)


def test_wind_pushes_a_hovering_vehicle_downwind() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=windy(False, 0.0))
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 20 * FT))
    swarm.step(3.0)
    velocity = swarm.truth(0).velocity_enu_mps
    assert velocity[0] > 1.0  # blown east, towards the wind's direction
    assert abs(velocity[1]) < 0.05


def test_wind_direction_is_drawn_from_the_seed_when_unset() -> None:
    def direction(seed: int) -> float:
        config = SimConfig(wind=WindConfig(direction_enu_rad=None))
        return PelicanSwarm(
            num_vehicles=1, seed=seed, config=config
        ).wind_direction_enu_rad

    assert direction(1) == direction(1)
    assert direction(1) != direction(2)


def _acf(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x) * len(x) / (len(x) - lag))


def test_turbulence_std_and_correlation_length_match_formulas() -> None:
    """40 independent series of 1500 s each: std and L within 10% per axis."""
    height_m = 20 * FT
    airspeed_mps = 5.5
    dt_s = 0.02
    n_series, n_steps = 40, 75_000
    h_ft = 20.0
    s = 0.177 + 0.000823 * h_ft
    sigma = np.array([0.1 * W20 / s**0.4, 0.1 * W20 / s**0.4, 0.1 * W20])
    length_ft = np.array([h_ft / s**1.2, h_ft / s**1.2, h_ft])
    streams = np.arange(1, n_series + 1, dtype=np.uint64) * np.uint64(7919)
    spares = np.full(n_series, np.nan)
    series = np.empty((n_series, n_steps, 3))
    for k in range(n_series):
        wind_kernels.turbulence_series(
            series[k],
            height_m,
            airspeed_mps,
            dt_s,
            W20,
            10.0,
            1000.0,
            streams,
            spares,
            k,
        )
    std = np.sqrt(np.mean(series**2, axis=(0, 1)))
    np.testing.assert_allclose(std, sigma, rtol=0.10)
    v_ftps = airspeed_mps / FT
    for axis in range(3):
        lag = round(length_ft[axis] / (v_ftps * dt_s))  # one correlation length
        acf = np.mean([_acf(series[k, :, axis], lag) for k in range(n_series)])
        estimated_length_ft = -lag * v_ftps * dt_s / math.log(acf)
        assert estimated_length_ft == pytest.approx(length_ft[axis], rel=0.10)


def test_turbulence_in_the_swarm_has_the_spec_intensity() -> None:
    """An ensemble of hovering vehicles at 20 ft sees sigma_u and sigma_w."""
    n = 200
    config = windy(True, direction=0.0)
    swarm = PelicanSwarm(num_vehicles=n, seed=4, process_noise=False, config=config)
    for i in range(n):
        swarm.reset_vehicle(i, position_enu_m=(3.0 * i, 0.0, 20 * FT))
    swarm.step(0.5)
    air = np.array([swarm.air_velocity_enu_mps(i) for i in range(n)])
    gust = air - air.mean(axis=0)
    s = 0.177 + 0.000823 * 20.0
    assert gust[:, 0].std() == pytest.approx(0.1 * W20 / s**0.4, rel=0.2)
    assert gust[:, 1].std() == pytest.approx(0.1 * W20 / s**0.4, rel=0.2)
    assert gust[:, 2].std() == pytest.approx(0.1 * W20, rel=0.2)
    assert air[:, 0].mean() == pytest.approx(W20, abs=0.1)


def test_wind_off_means_still_air() -> None:
    swarm = PelicanSwarm(
        num_vehicles=1, config=SimConfig(wind=WindConfig(enabled=False))
    )
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.step(1.0)
    np.testing.assert_array_equal(swarm.air_velocity_enu_mps(0), 0.0)


def test_external_air_velocity_adds_to_the_wind() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=windy(False, 0.0))
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 20 * FT))
    swarm.set_air_velocity(0, (0.0, 1.0, 0.0))
    swarm.step(0.005)
    np.testing.assert_allclose(
        swarm.air_velocity_enu_mps(0), (W20, 1.0, 0.0), rtol=1e-3, atol=1e-3
    )
