"""The demo gives its simulated agents a geofence that fits the scenario."""

import pytest

from groundstation.demo import DemoOptions, agent_commands, geofence_radius_m


def test_geofence_is_the_default_for_small_scenarios() -> None:
    assert geofence_radius_m("holding", 10) == 100.0
    assert geofence_radius_m("cat_mouse", 5) == 100.0


def test_geofence_grows_with_the_scaling_ring() -> None:
    # 100 vehicles: the ring has d = 100 m, and they take off on it; the fence
    # leaves half of it again
    assert geofence_radius_m("holding", 100) == pytest.approx(160.0)


def testagent_commands_carry_the_geofence() -> None:
    opts = DemoOptions(vehicles=100, swarm_process=True)
    [(name, argv)] = agent_commands(opts, "tcp/127.0.0.1:7447")
    assert name == "agents"
    assert "--geofence-radius-m=160.0" in argv
