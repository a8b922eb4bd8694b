"""Vehicles in separate processes share one world when they share a seed."""

import numpy as np
import pytest

from simulator import AttitudeCommand, PelicanSwarm, SimConfig


def hover(swarm: PelicanSwarm, seconds: float) -> None:
    for i in range(swarm.num_vehicles):
        swarm.set_command(i, AttitudeCommand(throttle=0.62))
    swarm.step(seconds)


def test_same_seed_distinct_keys_share_the_world_not_the_vehicle_noise():
    a = PelicanSwarm(1, seed=7, config=SimConfig(), vehicle_keys=[11])
    b = PelicanSwarm(1, seed=7, config=SimConfig(), vehicle_keys=[12])
    both = PelicanSwarm(2, seed=7, config=SimConfig(), vehicle_keys=[11, 12])
    start = {
        id(s): [s.truth(i).position_enu_m.copy() for i in range(s.num_vehicles)]
        for s in (a, b, both)
    }
    for swarm in (a, b, both):
        hover(swarm, 3.0)

    def moved(swarm: PelicanSwarm, i: int) -> np.ndarray:
        return swarm.truth(i).position_enu_m - start[id(swarm)][i]

    assert a.wind_direction_enu_rad == b.wind_direction_enu_rad
    np.testing.assert_allclose(a.gps_common_error_enu_m(), b.gps_common_error_enu_m())
    # each vehicle flies as it would inside one shared swarm
    np.testing.assert_allclose(moved(a, 0), moved(both, 0))
    np.testing.assert_allclose(moved(b, 0), moved(both, 1))
    assert not np.allclose(moved(a, 0), moved(b, 0))


@pytest.mark.parametrize("keys", [[1, 1], [-1, 2], [0, 2**32], [3]])
def test_bad_vehicle_keys_are_refused(keys):
    with pytest.raises(ValueError, match="vehicle_keys"):
        PelicanSwarm(2, vehicle_keys=keys)
