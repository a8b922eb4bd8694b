"""A standby refuses requests; a new leader takes the mirrored mission over and
flies it with its fence; a deposed leader lets its mission go without landing."""

import time

import pytest

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import MissionControl, MissionError
from groundstation.protocol import (
    CommandKind,
    FlightMode,
    MissionPhase,
    MissionState,
    Setpoint,
    World,
)
from tests.unit.mission.conftest import make_control
from tests.unit.mission.fakes import FakeBus

PERIOD_S = 1.0 / 15.0
VEHICLES = ["uav-01", "uav-02", "uav-03"]


def _ticks(control: MissionControl, clock: ManualClock, n: int = 5) -> None:
    for _ in range(n):
        time.sleep(0.02)
        clock.advance(PERIOD_S)
        control.tick(clock.now_s())


def _flying(bus: FakeBus) -> None:
    for i, v in enumerate(VEHICLES):
        bus.modes[v] = FlightMode.TRACKING
        bus.positions[v] = [5.0 * i, 2.0, 3.0 + i]


def _mirrored(phase: MissionPhase = MissionPhase.RUNNING) -> MissionState:
    return MissionState(
        seq=40,
        stamp_s=time.time(),
        mission_id="m-abc",
        scenario="holding",
        phase=phase,
        parameters={"radius_m": 9.0},
        vehicles=VEHICLES,
    )


@pytest.fixture
def standby():
    clock = ManualClock(100.0)
    bus = FakeBus(VEHICLES, clock)
    control = make_control(bus)
    control.follow("gs-a (epoch 5)")
    yield clock, bus, control
    control.close()


def test_a_standby_refuses_requests_and_sends_nothing(standby) -> None:
    clock, bus, control = standby
    with pytest.raises(MissionError, match="standby: gs-a"):
        control.start("holding", {}, None, clock.now_s())
    with pytest.raises(MissionError, match="standby"):
        control.stop(clock.now_s())
    with pytest.raises(MissionError, match="standby"):
        control.update_parameters({"radius_m": 5.0})
    _ticks(control, clock)
    assert bus.published == []


def test_the_new_leader_flies_the_mirrored_mission_with_its_fence(standby) -> None:
    clock, bus, control = standby
    _flying(bus)
    world = World(seq=1, stamp_s=time.time(), mission_id="m-abc")
    mission = control.lead(7, "gs-b", _mirrored(), world, clock.now_s())
    assert mission is not None
    assert mission.mission_id == "m-abc"
    assert mission.phase == MissionPhase.RUNNING
    assert mission.params.radius_m == 9.0
    assert "taken over by gs-b" in mission.history[-1].reason
    assert control.standby is None
    _ticks(control, clock)
    setpoints = [
        m for m in bus.keys_published("swarm/v1/vehicle/") if isinstance(m, Setpoint)
    ]
    assert {s.vehicle_id for s in setpoints} == set(VEHICLES)
    assert all((s.leader_epoch, s.leader_id) == (7, "gs-b") for s in setpoints)
    assert all(s.mission_id == "m-abc" for s in setpoints)
    # no take-off, no landing: the vehicles fly on
    assert not [
        c for c in bus.commands if c.kind in (CommandKind.TAKEOFF, CommandKind.LAND)
    ]
    # and it answers requests now
    control.update_parameters({"radius_m": 8.0})
    control.stop(clock.now_s())
    _ticks(control, clock)
    assert {c.vehicle_id for c in bus.commands if c.kind == CommandKind.LAND} == set(
        VEHICLES
    )


@pytest.mark.parametrize(
    "phase", [MissionPhase.DONE, MissionPhase.ABORTED, MissionPhase.IDLE]
)
def test_an_ended_mission_is_not_taken_over(standby, phase) -> None:
    clock, _, control = standby
    assert control.lead(7, "gs-b", _mirrored(phase), None, clock.now_s()) is None
    assert control.current() is None


def test_a_mirrored_mission_with_bad_parameters_is_not_taken_over(standby) -> None:
    clock, _, control = standby
    bad = MissionState(
        seq=1,
        stamp_s=time.time(),
        mission_id="m-x",
        scenario="no-such-scenario",
        phase=MissionPhase.RUNNING,
        parameters={},
        vehicles=VEHICLES,
    )
    assert control.lead(7, "gs-b", bad, None, clock.now_s()) is None


def test_a_deposed_leader_lets_its_mission_go_without_landing() -> None:
    clock = ManualClock(100.0)
    bus = FakeBus(VEHICLES, clock)
    control = make_control(bus)
    try:
        control.start("holding", {}, None, clock.now_s())
        _ticks(control, clock)
        assert control.current().phase == MissionPhase.RUNNING
        bus.commands.clear()
        control.follow("gs-c (epoch 9)")
        assert control.current() is None
        assert "handed over to gs-c" in control.last().reason
        _ticks(control, clock)
        assert not [c for c in bus.commands if c.kind == CommandKind.LAND]
    finally:
        control.close()
