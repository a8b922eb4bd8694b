"""Mission control and duplicate vehicle ids; command replies recorded."""

import time

import pytest

from groundstation.mission.control import MissionError
from groundstation.protocol import (
    CommandKind,
    FlightMode,
    MissionPhase,
    Setpoint,
    VehicleState,
)

PERIOD_S = 1.0 / 15.0


def claim(bus, vehicle_id: str, instances: list[str], now_s: float) -> None:
    """States of ``vehicle_id`` from these agent instances, in this order."""
    for i, instance in enumerate(instances):
        bus.registry.observe(
            VehicleState(
                seq=i,
                stamp_s=time.time(),
                vehicle_id=vehicle_id,
                position_m=(0.0, 0.0, 0.0),
                velocity_mps=(0.0, 0.0, 0.0),
                yaw_rad=0.0,
                armed=False,
                mode=FlightMode.LANDED,
                instance_id=instance,
            ),
            now_s=now_s + 0.01 * i,
        )


def run_ticks(control, clock, ticks: int, each=None) -> None:
    for _ in range(ticks):
        time.sleep(0.01)  # the command pool
        clock.advance(PERIOD_S)
        if each is not None:
            each()
        control.tick(clock.now_s())


def setpoint_ids(bus, since: int) -> set[str]:
    return {m.vehicle_id for _, m in bus.published[since:] if isinstance(m, Setpoint)}


def test_a_mission_with_a_claimed_vehicle_is_refused(mission_setup) -> None:
    clock, bus, control = mission_setup
    claim(bus, "uav-02", ["a1", "b2"] * 4, clock.now_s())
    for vehicles in (None, ["uav-02", "uav-03"]):
        with pytest.raises(MissionError, match="uav-02 is claimed by 2") as err:
            control.start("holding", {}, vehicles, clock.now_s())
        assert "a1, b2" in str(err.value)
    assert control.current() is None
    # a mission without it may fly
    mission = control.start("holding", {}, ["uav-01", "uav-03"], clock.now_s())
    assert mission.vehicles == ["uav-01", "uav-03"]


def test_a_running_mission_does_not_fly_a_claimed_vehicle(mission_setup) -> None:
    clock, bus, control = mission_setup
    control.start("holding", {}, None, clock.now_s())
    run_ticks(control, clock, 6)
    mission = control.current()
    assert mission is not None
    assert mission.phase == MissionPhase.RUNNING
    mark = len(bus.published)
    run_ticks(control, clock, 2)
    assert setpoint_ids(bus, mark) == {"uav-01", "uav-02", "uav-03"}

    claim(bus, "uav-02", ["a", "b"] * 4, clock.now_s())
    mark = len(bus.published)
    run_ticks(
        control, clock, 5, each=lambda: claim(bus, "uav-02", ["a", "b"], clock.now_s())
    )
    assert setpoint_ids(bus, mark) == {"uav-01", "uav-03"}
    assert mission.left_out == ("uav-02",)
    assert mission.phase == MissionPhase.RUNNING

    # the second agent stops: after the window the vehicle flies again
    run_ticks(
        control, clock, 50, each=lambda: claim(bus, "uav-02", ["a"], clock.now_s())
    )
    assert mission.left_out == ()
    mark = len(bus.published)
    run_ticks(control, clock, 2)
    assert setpoint_ids(bus, mark) == {"uav-01", "uav-02", "uav-03"}


def test_preflight_waits_for_a_conflict_and_names_it_when_it_gives_up(
    mission_setup,
) -> None:
    clock, bus, control = mission_setup
    mission = control.start("holding", {}, None, clock.now_s())
    claim(bus, "uav-01", ["a", "b"] * 4, clock.now_s())
    run_ticks(control, clock, 3)
    assert mission.phase == MissionPhase.PREFLIGHT
    assert not [c for c in bus.commands if c.kind == CommandKind.TAKEOFF]
    run_ticks(
        control,
        clock,
        330,  # past MissionTimeouts.preflight_s (20 s)
        each=lambda: claim(bus, "uav-01", ["a", "b"], clock.now_s()),
    )
    assert mission.phase in (MissionPhase.LANDING, MissionPhase.ABORTED)
    assert "claimed by several agent processes" in mission.reason


def test_command_replies_are_recorded_with_their_reason(mission_setup) -> None:
    clock, bus, control = mission_setup
    bus.refuse.add("uav-03")
    control.start("holding", {}, None, clock.now_s())
    run_ticks(control, clock, 4)
    refused = bus.registry.last_command("uav-03")
    assert refused is not None
    assert refused.kind == CommandKind.TAKEOFF
    assert not refused.accepted
    assert refused.reason == "refused"
    accepted = bus.registry.last_command("uav-01")
    assert accepted is not None
    assert accepted.accepted


def test_preflight_waits_for_a_valid_position(mission_setup) -> None:
    clock, bus, control = mission_setup
    bus.position_invalid.add("uav-02")
    mission = control.start("holding", {}, None, clock.now_s())
    run_ticks(control, clock, 5)
    assert mission.phase == MissionPhase.PREFLIGHT
    assert not [c for c in bus.commands if c.kind == CommandKind.TAKEOFF]
    bus.position_invalid.clear()  # the GPS fix and the EKF are in
    run_ticks(control, clock, 5)
    assert mission.phase in (MissionPhase.TAKEOFF, MissionPhase.RUNNING)
    assert len([c for c in bus.commands if c.kind == CommandKind.TAKEOFF]) == 3
