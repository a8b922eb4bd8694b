"""World and collisions: a collision is a crash; the vehicle falls and stops."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import (
    AttitudeCommand,
    Box,
    CrashCause,
    PelicanParams,
    PelicanSwarm,
    SimConfig,
    VehicleCrashed,
    WorldConfig,
)

PARAMS = PelicanParams()
HOVER = PARAMS.hover_throttle


def world(**kwargs: object) -> SimConfig:
    return SimConfig.ideal(world=WorldConfig(**kwargs))  # type: ignore[arg-type]


def crashes(swarm: PelicanSwarm) -> list[VehicleCrashed]:
    events = swarm.drain_events()
    assert all(isinstance(e, VehicleCrashed) for e in events)
    return events  # type: ignore[return-value]


def test_vehicles_closer_than_1_m_crash_fall_and_stop() -> None:
    swarm = PelicanSwarm(num_vehicles=3, process_noise=False, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0), yaw_enu_rad=0.0)
    swarm.reset_vehicle(1, position_enu_m=(4.0, 0.0, 10.0), yaw_enu_rad=np.pi)
    swarm.reset_vehicle(2, position_enu_m=(0.0, 10.0, 10.0))
    for i in (0, 1):  # nose down: fly towards each other
        swarm.set_command(i, AttitudeCommand(pitch_rad=-0.2, throttle=HOVER))
    swarm.step(5.0)
    events = crashes(swarm)
    assert sorted(e.vehicle_index for e in events) == [0, 1]
    first = events[0]
    assert first.cause is CrashCause.VEHICLE
    assert {first.other_vehicle, events[1].other_vehicle} == {0, 1}
    assert first.with_what.startswith("vehicle ")
    assert first.position_enu_m[2] > 9.0
    gap = np.linalg.norm(events[0].position_enu_m - events[1].position_enu_m)
    assert gap < 1.0
    for i in (0, 1):
        truth = swarm.truth(i)
        assert truth.crashed
        assert truth.on_ground
        assert truth.height_m == 0.0
        np.testing.assert_array_equal(truth.velocity_enu_mps, 0.0)
        assert truth.thrust_n == 0.0
    assert not swarm.truth(2).crashed
    # A crashed vehicle stays down whatever it is told.
    swarm.set_command(0, AttitudeCommand(throttle=1.0))
    swarm.step(1.0)
    assert swarm.truth(0).on_ground
    assert crashes(swarm) == []


def test_collision_distance_is_configurable() -> None:
    def crashed_at(distance_m: float) -> bool:
        config = world(vehicle_collision_distance_m=distance_m)
        swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=config)
        swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
        swarm.reset_vehicle(1, position_enu_m=(1.5, 0.0, 10.0))
        swarm.step(0.1)
        return bool(swarm.crashed().all())

    assert not crashed_at(1.0)
    assert crashed_at(2.0)


def test_vehicles_resting_side_by_side_do_not_collide() -> None:
    swarm = PelicanSwarm(num_vehicles=2, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 0.0))
    swarm.reset_vehicle(1, position_enu_m=(0.5, 0.0, 0.0))
    swarm.step(1.0)
    assert not swarm.crashed().any()


def test_flying_into_a_box_is_a_crash_with_its_name() -> None:
    building = Box((8.0, -4.0, 0.0), (12.0, 6.0, 20.0), name="building")
    config = world(obstacles=(building,))
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=config)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 5.0), yaw_enu_rad=0.0)
    swarm.set_command(0, AttitudeCommand(pitch_rad=-0.3, throttle=HOVER + 0.02))
    swarm.step(8.0)
    (event,) = crashes(swarm)
    assert event.cause is CrashCause.OBSTACLE
    assert event.obstacle_index == 0
    assert event.obstacle_name == "building"
    assert event.with_what == "obstacle building"
    assert event.position_enu_m[0] == pytest.approx(8.0 - 0.35, abs=0.1)
    assert swarm.truth(0).on_ground


def test_obstacles_can_change_with_the_scenario() -> None:
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 5.0))
    swarm.set_obstacles([Box((-1.0, -1.0, 0.0), (1.0, 1.0, 2.0), name="pillar")])
    swarm.step(0.1)
    assert not swarm.crashed()[0]
    swarm.set_command(0, AttitudeCommand(throttle=0.4))  # sink onto the pillar
    swarm.step(5.0)
    (event,) = crashes(swarm)
    assert event.obstacle_name == "pillar"


def test_hard_landing_is_a_crash_soft_landing_is_not() -> None:
    swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 30.0))
    swarm.reset_vehicle(1, position_enu_m=(10.0, 0.0, 3.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.0))  # motors off: falls
    swarm.set_command(1, AttitudeCommand(throttle=0.5))  # descends slowly
    swarm.step(6.0)
    (event,) = crashes(swarm)
    assert event.vehicle_index == 0
    assert event.cause is CrashCause.GROUND
    assert event.speed_mps > 3.0
    assert swarm.truth(1).on_ground
    assert not swarm.truth(1).crashed


def test_reset_clears_a_crash() -> None:
    swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.reset_vehicle(1, position_enu_m=(0.5, 0.0, 10.0))
    swarm.step(0.01)
    assert swarm.crashed().all()
    swarm.drain_events()
    swarm.reset_vehicle(0, position_enu_m=(10.0, 0.0, 0.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.7))
    swarm.step(2.0)
    assert not swarm.truth(0).crashed
    assert swarm.truth(0).height_m > 1.0
    assert swarm.truth(1).crashed
    assert swarm.drain_events() == []


def test_falling_onto_a_resting_vehicle_crashes_both() -> None:
    swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=world())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 0.0))
    swarm.reset_vehicle(1, position_enu_m=(0.0, 0.0, 10.0))
    swarm.set_command(1, AttitudeCommand(throttle=0.0))  # falls onto vehicle 0
    swarm.step(5.0)
    events = crashes(swarm)
    assert {e.vehicle_index for e in events} == {0, 1}
    assert events[0].cause is CrashCause.VEHICLE


def test_collisions_off_means_no_crash() -> None:
    swarm = PelicanSwarm(num_vehicles=2, process_noise=False, config=SimConfig.ideal())
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.reset_vehicle(1, position_enu_m=(0.5, 0.0, 10.0))
    swarm.step(1.0)
    assert not swarm.crashed().any()
    assert swarm.drain_events() == []


def test_box_validation_and_frames() -> None:
    with pytest.raises(ValueError, match="min corner"):
        Box((1.0, 0.0, 0.0), (0.0, 1.0, 1.0))
    bounds = Box((1.0, 2.0, 0.0), (3.0, 5.0, 10.0)).ned_bounds()
    np.testing.assert_array_equal(bounds, (2.0, 1.0, -10.0, 5.0, 3.0, 0.0))
