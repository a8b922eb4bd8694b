"""The mission's geofence: sized per scenario, published with the World, widening."""

import pytest

from groundstation.mission.geofence import MAX_RADIUS_M, mission_geofence, widened
from groundstation.protocol import Geofence, World
from groundstation.scenarios import get_scenario


def fence(name: str, vehicles: int, **params: float) -> Geofence:
    scenario = get_scenario(name)
    p = scenario.parse_parameters(params, vehicles)
    return mission_geofence(scenario, p, scenario.heights_m(vehicles))


def test_the_fence_leaves_room_around_each_scenario() -> None:
    holding = fence("holding", 3)  # ring d = 7 m
    assert holding.radius_m == pytest.approx(1.5 * 7.0 + 10.0)
    assert holding.floor_m == 0.0
    assert holding.ceiling_m == pytest.approx(6.0 + 10.0)  # heights 5, 5.5, 6
    assert fence("holding", 100).radius_m == pytest.approx(160.0)
    assert fence("cat_mouse", 4).radius_m == pytest.approx(55.0)  # arena d = 30
    assert fence("drunken", 1).radius_m == pytest.approx(40.0)  # target 20 m east
    assert fence("drunken", 1).ceiling_m == pytest.approx(15.0)
    # formation: goal 40 m east plus the line's half-width (6 slots 6 m apart)
    assert fence("formation", 6).radius_m == pytest.approx(1.5 * 55.0 + 10.0)


def test_the_fence_follows_the_parameters_and_the_start_positions() -> None:
    assert fence("holding", 3, radius_m=20.0).radius_m == pytest.approx(40.0)
    scenario = get_scenario("holding")
    params = scenario.default_params(3)
    far = mission_geofence(scenario, params, [5.0], start_extent_m=30.0)
    assert far.radius_m == pytest.approx(55.0)
    huge = mission_geofence(scenario, params, [5.0], start_extent_m=1e9)
    assert huge.radius_m == MAX_RADIUS_M
    with pytest.raises(ValueError, match="at least one"):
        mission_geofence(scenario, params, [])


def test_widened_never_shrinks() -> None:
    a = Geofence(radius_m=50.0, floor_m=0.0, ceiling_m=20.0)
    b = Geofence(radius_m=20.0, floor_m=1.0, ceiling_m=30.0)
    assert widened(None, b) == b
    assert widened(a, b) == Geofence(radius_m=50.0, floor_m=0.0, ceiling_m=30.0)


def worlds(bus) -> list[World]:
    return [m for m in bus.keys_published("swarm/v1/world") if isinstance(m, World)]


def test_mission_control_publishes_the_fence_with_the_world(mission_setup) -> None:
    clock, bus, control = mission_setup
    mission = control.start("holding", {}, None, clock.now_s())
    first = worlds(bus)[-1]
    assert first.mission_id == mission.mission_id
    assert first.geofence == fence("holding", 3)
    control.update_parameters({"radius_m": 12.0})
    control.tick(clock.now_s())
    grown = worlds(bus)[-1].geofence
    assert grown is not None
    assert grown.radius_m == pytest.approx(28.0)
    control.update_parameters({"radius_m": 5.0})
    control.tick(clock.now_s())
    assert worlds(bus)[-1].geofence == grown, "the fence never shrinks in flight"


def test_the_fence_holds_vehicles_that_start_far_out(mission_setup) -> None:
    clock, bus, control = mission_setup
    bus.positions["uav-03"][:2] = [40.0, 0.0]
    control.start("holding", {}, None, clock.now_s())
    published = worlds(bus)[-1].geofence
    assert published is not None
    assert published.radius_m == pytest.approx(70.0)
