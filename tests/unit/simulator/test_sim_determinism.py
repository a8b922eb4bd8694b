"""Determinism for a seed, and the compiled kernels equal their Python originals."""

from __future__ import annotations

import numpy as np

from simulator import AttitudeCommand, Box, PelicanParams, PelicanSwarm, SimConfig
from simulator.config import WorldConfig
from simulator.kernels import rigid_body, rng
from simulator.kernels import swarm as swarm_kernels

PARAMS = PelicanParams()


def _fly(seed: int, chunks: int) -> np.ndarray:
    """Three vehicles in the full world (wind, sensors, battery, collisions)."""
    swarm = PelicanSwarm(
        num_vehicles=3, seed=seed, process_noise=True, config=SimConfig()
    )
    for i in range(3):
        swarm.reset_vehicle(i, position_enu_m=(5.0 * i, 0.0, 10.0))
        swarm.set_command(
            i, AttitudeCommand(pitch_rad=-0.05 * i, throttle=0.6, yaw_rate_rad_s=0.1)
        )
    for _ in range(chunks):
        swarm.step(2.0 / chunks)
    return np.concatenate(
        [swarm.state_ned().ravel(), swarm.sensed_positions_enu_m().ravel()]
    )


def test_same_seed_same_flight_whatever_the_chunking() -> None:
    a = _fly(seed=7, chunks=1)
    np.testing.assert_array_equal(a, _fly(seed=7, chunks=1))
    np.testing.assert_array_equal(a, _fly(seed=7, chunks=100))


def test_different_seed_different_flight() -> None:
    assert not np.array_equal(_fly(seed=7, chunks=1), _fly(seed=8, chunks=1))


def test_vehicle_stream_does_not_depend_on_fleet_size() -> None:
    small = PelicanSwarm(num_vehicles=1, seed=5, config=SimConfig())
    large = PelicanSwarm(num_vehicles=4, seed=5, config=SimConfig())
    small.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    large.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    small.step(1.0)
    large.step(1.0)
    np.testing.assert_array_equal(small.state_ned()[0], large.state_ned()[0])


def test_rng_kernel_equals_py_func() -> None:
    a = np.array([1, 2**63 + 5], dtype=np.uint64)
    b = a.copy()
    spare_a = np.full(2, np.nan)
    spare_b = np.full(2, np.nan)
    with np.errstate(over="ignore"):
        for _ in range(5):
            assert rng.next_uint64(a, 1) == rng.next_uint64.py_func(b, 1)
            assert rng.normal(a, spare_a, 0) == rng.normal.py_func(b, spare_b, 0)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(spare_a, spare_b)


def test_rng_normal_moments() -> None:
    streams = np.array([42], dtype=np.uint64)
    spares = np.full(1, np.nan)
    draws = np.array([rng.normal(streams, spares, 0) for _ in range(20000)])
    assert abs(draws.mean()) < 0.03
    assert abs(draws.std() - 1.0) < 0.02
    # Consecutive draws (the two branches of one transform) are uncorrelated.
    assert abs(np.corrcoef(draws[0::2], draws[1::2])[0, 1]) < 0.03


def test_derivatives_kernel_equals_py_func() -> None:
    prm = PARAMS.pack()
    x = np.array([1.0, -2.0, -3.0, 0.1, -0.2, 2.0, 1.0, 0.5, -0.3, 0.4, -3.0, 0.2])
    air = np.array([1.0, -0.5, 0.2])
    noise = np.array([0.1, -0.1, 0.05, 0.0, 0.2, -0.2])
    out_jit = np.empty(12)
    out_py = np.empty(12)
    args = (x, 17.0, 100.0, -50.0, 30.0, air, noise, prm)
    rigid_body.derivatives(*args, out_jit)
    rigid_body.derivatives.py_func(*args, out_py)
    np.testing.assert_allclose(out_jit, out_py, rtol=1e-13, atol=1e-13)
    for throttle in (0.02, 0.6, 1.0):
        assert rigid_body.update_thrust(
            10.0, throttle, 30.0, prm, 0.005
        ) == rigid_body.update_thrust.py_func(10.0, throttle, 30.0, prm, 0.005)


def test_step_swarm_kernel_equals_py_func() -> None:
    """The whole step, realism on (wind, sensors, battery, a box, collisions)."""
    config = SimConfig(
        world=WorldConfig(obstacles=(Box((3.0, -1.0, 0.0), (4.0, 1.0, 10.0)),))
    )

    def run(fn: object) -> list[np.ndarray]:
        swarm = PelicanSwarm(num_vehicles=3, seed=11, config=config)
        swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 5.0))
        swarm.reset_vehicle(1, position_enu_m=(0.0, 3.0, 0.0))
        swarm.reset_vehicle(2, position_enu_m=(0.0, 1.2, 5.0))
        swarm.set_commands(
            [[-0.3, 0.0, 0.62, 0.5], [0.0, 0.0, 0.8, 0.0], [0.0, 0.3, 0.6, 0.0]]
        )
        s = swarm
        args = s._kernel_args(200)
        with np.errstate(over="ignore"):
            fn(*args)  # type: ignore[operator]
        assert s._ev_count[0] > 0, "the scenario must produce events"
        return [
            np.asarray(a)
            for a in args
            if isinstance(a, np.ndarray) and a is not s._work
        ]

    jit = run(swarm_kernels.step_swarm)
    py = run(swarm_kernels.step_swarm.py_func)
    for a, b in zip(jit, py, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
