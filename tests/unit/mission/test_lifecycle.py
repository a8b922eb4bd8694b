"""The lifecycle's rules as pure functions: phases, timeouts, the commands sent."""

import time

import msgspec

from groundstation.mission.lifecycle import (
    Lifecycle,
    Mission,
    MissionTimeouts,
    apply,
)
from groundstation.protocol import CommandKind, FlightMode, MissionPhase, VehicleState
from groundstation.scenarios import Roles, get_scenario

VEHICLES = ["uav-01", "uav-02"]


def mission() -> Mission:
    scenario = get_scenario("holding")
    return Mission(
        mission_id="m-0123456789",
        scenario=scenario,
        params=scenario.default_params(2),
        vehicles=list(VEHICLES),
        heights_m={"uav-01": 5.0, "uav-02": 5.5},
        roles=Roles(planned=tuple(VEHICLES)),
    )


def state(vehicle_id: str, mode: FlightMode, height_m: float = 0.0) -> VehicleState:
    return VehicleState(
        seq=1,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        position_m=(0.0, 0.0, height_m),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=mode != FlightMode.LANDED,
        mode=mode,
    )


LIFE = Lifecycle(MissionTimeouts(preflight_s=2.0, takeoff_s=3.0, landing_s=4.0))


def test_a_mission_goes_through_every_phase_to_done():
    m = mission()
    landed = {v: state(v, FlightMode.LANDED) for v in VEHICLES}
    step = LIFE.advance(m, landed, 0.0)
    assert step.change.phase == MissionPhase.TAKEOFF
    assert step.commands == (
        ("uav-01", CommandKind.TAKEOFF, 5.0),
        ("uav-02", CommandKind.TAKEOFF, 5.5),
    )
    apply(m, step)
    halfway = {
        "uav-01": state("uav-01", FlightMode.HOVER, 5.0),
        "uav-02": state("uav-02", FlightMode.TAKEOFF, 2.0),
    }
    assert LIFE.advance(m, halfway, 1.0).change is None
    up = {v: state(v, FlightMode.HOVER, m.heights_m[v]) for v in VEHICLES}
    step = LIFE.advance(m, up, 1.5)
    assert step.change.phase == MissionPhase.RUNNING
    assert not step.commands
    apply(m, step)
    assert LIFE.advance(m, up, 100.0).change is None, "running holds"
    step = LIFE.stop(m, 101.0, "operator")
    assert step.change.phase == MissionPhase.LANDING
    assert {k for _, k, _ in step.commands} == {CommandKind.LAND}
    apply(m, step)
    assert LIFE.stop(m, 101.5, "again").change is None, "one stop lands once"
    step = LIFE.advance(m, landed, 102.0)
    assert step.change.phase == MissionPhase.DONE
    apply(m, step)
    assert m.ended
    assert [c.phase for c in m.history] == [
        MissionPhase.TAKEOFF,
        MissionPhase.RUNNING,
        MissionPhase.LANDING,
        MissionPhase.DONE,
    ]


def test_preflight_waits_then_aborts_naming_who_was_not_ready():
    m = mission()
    only_one = {"uav-01": state("uav-01", FlightMode.LANDED), "uav-02": None}
    assert LIFE.advance(m, only_one, 1.0).change is None
    step = LIFE.advance(m, only_one, 2.5)
    assert step.change.phase == MissionPhase.LANDING
    assert step.aborted
    assert "uav-02" in step.change.reason
    apply(m, step)
    step = LIFE.advance(m, only_one, 3.0)
    assert step.change.phase == MissionPhase.ABORTED
    assert "preflight failed" in step.change.reason


def test_preflight_waits_longer_for_autopilots_still_aligning_and_says_why():
    life = Lifecycle(MissionTimeouts(preflight_s=2.0, initialising_s=6.0))
    aligning = msgspec.structs.replace(
        state("uav-02", FlightMode.DISARMED),
        armed=False,
        position_valid=False,
        sensors_unhealthy=("GPS",),
    )
    m = mission()
    states = {"uav-01": state("uav-01", FlightMode.LANDED), "uav-02": aligning}
    assert life.advance(m, states, 5.0).change is None  # past 2 s: still waiting
    step = life.advance(m, states, 6.5)
    assert step.aborted
    assert "uav-02: initialising: no valid position yet (unhealthy: GPS)" in (
        step.change.reason
    )
    assert "after 6 s" in step.change.reason
    # a vehicle that is not merely aligning gets the short limit
    m = mission()
    gone = {"uav-01": None, "uav-02": aligning}
    step = life.advance(m, gone, 2.5)
    assert step.aborted
    assert "uav-01: no fresh state" in step.change.reason
    # aligned in time: the mission takes off
    m = mission()
    ready = {v: state(v, FlightMode.LANDED) for v in VEHICLES}
    assert life.advance(m, states, 5.0).change is None
    assert life.advance(m, ready, 5.5).change.phase == MissionPhase.TAKEOFF


def test_landing_ends_after_its_timeout_naming_who_is_still_airborne():
    m = mission()
    apply(m, LIFE.stop(m, 0.0, "operator"))
    flying = {v: state(v, FlightMode.HOLD, 5.0) for v in VEHICLES}
    assert LIFE.advance(m, flying, 3.0).change is None
    step = LIFE.advance(m, flying, 4.5)
    assert step.change.phase == MissionPhase.DONE
    assert "still airborne" in step.change.reason
