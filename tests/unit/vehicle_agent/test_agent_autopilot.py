"""The agent with an autopilot behind its backend (the MAVLink path), on fakes.

The autopilot flies take-off, landing and return itself: the agent starts them,
sends no targets meanwhile, follows what the autopilot reports and never cuts the
motors of a vehicle it finds in the air.
"""

import time
from dataclasses import dataclass, replace

import pytest

from groundstation.protocol import (
    Command,
    CommandKind,
    EventKind,
    Failsafe,
    FlightMode,
    Geofence,
)
from tests.unit.vehicle_agent.agent_fakes import (
    FakeAutopilot,
    FakeBackend,
    FakeLink,
    autopilot_reading,
    setpoint,
)
from vehicle_agent.agent import VehicleAgent
from vehicle_agent.clock import ManualClock
from vehicle_agent.vehicle import MOTORS_OFF, ControlInterface, VelocityCommand

DT = 0.02


@dataclass
class Rig:
    clock: ManualClock
    link: FakeLink
    backend: FakeBackend
    autopilot: FakeAutopilot
    agent: VehicleAgent


def make(reading=None) -> Rig:
    clock = ManualClock()
    link = FakeLink(clock)
    autopilot = FakeAutopilot()
    backend = FakeBackend(
        reading=reading or autopilot_reading(),
        interface=ControlInterface.VELOCITY,
        autopilot=autopilot,
    )
    agent = VehicleAgent("uav-01", backend, link, clock)
    agent.tick()
    return Rig(clock, link, backend, autopilot, agent)


def run(rig: Rig, seconds: float, planner: bool = False) -> None:
    for k in range(round(seconds / DT)):
        if planner and k % 3 == 0:
            rig.link.offer(setpoint(height_m=3.0))
        rig.clock.advance(DT)
        rig.agent.tick()


def wait_for_maneuvers(agent, autopilot, count, timeout_s=2.0):
    deadline = time.monotonic() + timeout_s
    while len(autopilot.calls) < count and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.02)
    agent.tick()


def cmd(kind, height_m=None):
    return Command(
        seq=1, stamp_s=1.7e9, vehicle_id="uav-01", kind=kind, height_m=height_m
    )


def test_on_the_ground_nothing_is_sent():
    rig = make()
    run(rig, 1.0)
    assert set(rig.backend.sent) == {None}
    assert rig.agent.mode is FlightMode.DISARMED


def test_take_off_is_the_autopilots_and_sends_no_targets():
    rig = make()
    reply = rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0))
    assert reply.accepted, reply.reason
    assert "takeoff: ACCEPTED" in reply.reason
    assert rig.autopilot.calls == ["fence", "takeoff"]  # its own fence first
    radius_m, ceiling_m = rig.autopilot.fences[-1]
    fence = rig.agent.fence()
    assert radius_m == pytest.approx(fence.radius_m + 5.0)  # home at the origin
    assert ceiling_m == pytest.approx(fence.ceiling_m + 5.0)
    assert rig.agent.mode is FlightMode.TAKEOFF
    rig.backend.reading = autopilot_reading(1.5, armed=True)
    rig.backend.sent.clear()
    run(rig, 1.0)
    assert set(rig.backend.sent) == {None}  # the autopilot climbs by itself
    rig.backend.reading = autopilot_reading(2.9, armed=True)
    run(rig, 0.1)
    assert rig.agent.mode is FlightMode.HOVER
    run(rig, 0.5, planner=True)
    assert rig.agent.mode is FlightMode.TRACKING
    sent = rig.backend.sent[-1]
    assert isinstance(sent, VelocityCommand)
    assert sent.velocity_enu_mps[0] == pytest.approx(1.0)
    assert sent.velocity_enu_mps[2] > 0.0  # 2.9 m to 3.0 m: climbing


def test_no_take_off_when_the_autopilots_fence_cannot_be_verified():
    rig = make()
    rig.autopilot.refuse["fence"] = "FENCE_RADIUS set to 205, read 300"
    reply = rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0))
    assert not reply.accepted
    assert "FENCE_RADIUS set to 205, read 300" in reply.reason
    assert rig.autopilot.calls == ["fence"]
    assert rig.agent.mode is FlightMode.DISARMED


def test_a_refused_take_off_names_the_autopilots_reason_and_stays_on_the_ground():
    rig = make()
    rig.autopilot.refuse["takeoff"] = "PreArm: Need Position Estimate"
    reply = rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0))
    assert not reply.accepted
    assert "PreArm: Need Position Estimate" in reply.reason
    assert rig.agent.mode is FlightMode.DISARMED


def test_pre_arm_checks_come_first():
    rig = make(autopilot_reading(battery_fraction=0.2))
    reply = rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0))
    assert not reply.accepted
    assert "battery 20%" in reply.reason
    assert rig.autopilot.calls == []


def test_attaches_to_a_vehicle_in_flight_without_cutting_its_motors():
    rig = make(autopilot_reading(4.0, armed=True))
    assert rig.agent.mode is FlightMode.HOLD
    assert rig.agent.armed
    run(rig, 1.0)
    assert MOTORS_OFF not in rig.backend.sent
    assert "kill" not in rig.autopilot.calls
    assert "disarm" not in rig.autopilot.calls
    hold = rig.backend.sent[-1]
    assert isinstance(hold, VelocityCommand)  # holding where it was found
    assert abs(hold.velocity_enu_mps[0]) < 0.1
    events = [e for e in rig.link.events if e.kind is EventKind.MODE_CHANGED]
    assert "attached to a vehicle in flight" in events[0].detail


def test_attaches_to_a_landing_vehicle_and_follows_it():
    rig = make(autopilot_reading(4.0, armed=True, mode="LAND"))
    assert rig.agent.mode is FlightMode.LANDING
    run(rig, 0.5)
    assert set(rig.backend.sent) == {None}
    rig.backend.reading = autopilot_reading(0.0, armed=False, mode="LAND")
    run(rig, 0.1)
    assert rig.agent.mode is FlightMode.LANDED


def test_the_autopilots_own_landing_is_followed():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.5, planner=True)
    assert rig.agent.mode is FlightMode.TRACKING
    rig.backend.reading = autopilot_reading(
        3.0, armed=True, mode="LAND"
    )  # GCS failsafe
    run(rig, 0.1)
    assert rig.agent.mode is FlightMode.LANDING
    rig.backend.sent.clear()
    run(rig, 0.5, planner=True)
    assert set(rig.backend.sent) == {None}


def test_a_failsafe_landing_asks_the_autopilot_off_the_loop_thread():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.5, planner=True)
    rig.link.planner_lost_at_s = rig.clock.monotonic_s()
    run(rig, 6.0)
    assert rig.agent.mode is FlightMode.LANDING
    wait_for_maneuvers(rig.agent, rig.autopilot, 1)
    assert rig.autopilot.calls == ["land"]
    results = [e for e in rig.link.events if e.kind is EventKind.COMMAND_RESULT]
    assert results
    assert "land accepted" in results[0].detail


def test_a_refused_failsafe_landing_is_flown_by_the_agent():
    rig = make(autopilot_reading(3.0, armed=True))
    rig.autopilot.refuse["land"] = "Mode change to LAND failed"
    run(rig, 0.5, planner=True)
    rig.link.planner_lost_at_s = rig.clock.monotonic_s()
    run(rig, 6.0)
    wait_for_maneuvers(rig.agent, rig.autopilot, 1)
    run(rig, 0.5)
    assert rig.agent.mode is FlightMode.LANDING
    descent = rig.backend.sent[-1]
    assert isinstance(descent, VelocityCommand)
    assert descent.velocity_enu_mps[2] < 0.0


def test_low_battery_asks_for_rtl():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.3, planner=True)
    rig.backend.reading = replace(rig.backend.reading, battery_fraction=0.2)
    run(rig, 0.1, planner=True)
    assert rig.agent.mode is FlightMode.RETURNING
    wait_for_maneuvers(rig.agent, rig.autopilot, 1)
    assert rig.autopilot.calls == ["rtl"]


def test_kill_is_a_forced_disarm():
    rig = make(autopilot_reading(3.0, armed=True))
    reply = rig.agent.handle_command(cmd(CommandKind.KILL))
    assert reply.accepted
    assert rig.autopilot.calls == ["kill"]
    assert rig.agent.mode is FlightMode.DISARMED
    assert Failsafe.EMERGENCY in rig.agent.active_failsafes


def test_link_lost_is_reported_and_nothing_is_sent_on_its_return_but_targets():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.3, planner=True)
    rig.backend.reading = replace(rig.backend.reading, link_ok=False)
    run(rig, 0.5, planner=True)
    assert rig.agent.failsafe is Failsafe.AUTOPILOT_LINK_LOST
    assert rig.link.states[-1].failsafe is Failsafe.AUTOPILOT_LINK_LOST
    rig.backend.reading = replace(rig.backend.reading, link_ok=True)
    run(rig, 0.5, planner=True)
    assert rig.agent.mode is FlightMode.TRACKING
    assert rig.autopilot.calls == []  # no re-take-off, no disarm


def test_a_failing_tick_holds_with_a_zero_velocity_target():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.3, planner=True)

    def broken():
        raise RuntimeError("sensor driver bug")

    rig.backend.read = broken  # type: ignore[method-assign]
    rig.backend.sent.clear()
    rig.clock.advance(DT)
    rig.agent.tick()
    assert rig.backend.sent == [VelocityCommand((0.0, 0.0, 0.0))]
    del rig.backend.read
    run(rig, 0.1, planner=True)
    assert Failsafe.AGENT_FAULT in {
        e.failsafe for e in rig.link.events if e.kind is EventKind.FAILSAFE_ENTERED
    }


def test_a_take_off_through_the_mission_ceiling_stops_at_it():
    rig = make()
    rig.link.geofence = Geofence(radius_m=30.0, floor_m=0.0, ceiling_m=5.0)
    refused = rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 4.5))
    assert not refused.accepted
    assert "ceiling" in refused.reason
    assert rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.5)).accepted
    # The autopilot overshoots its take-off through the ceiling.
    rig.backend.reading = autopilot_reading(5.5, armed=True)
    run(rig, 0.1)
    assert rig.agent.mode is FlightMode.HOLD
    assert Failsafe.GEOFENCE in rig.agent.active_failsafes
    hold = rig.backend.sent[-1]
    assert isinstance(hold, VelocityCommand)  # our targets now, not its take-off
    assert hold.velocity_enu_mps[2] < 0.0


# --- the heartbeat: "this agent is healthy and in control" ---------------------


def test_the_agent_reports_itself_in_control_only_while_it_hears_the_autopilot():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.5)
    assert rig.autopilot.in_control[-1] is True
    # one-way loss: the agent no longer hears the autopilot (its heartbeat stale)
    rig.backend.reading = autopilot_reading(3.0, armed=True, link_ok=False)
    run(rig, 0.5)
    assert rig.autopilot.in_control[-5:] == [False] * 5
    rig.backend.reading = autopilot_reading(3.0, armed=True)
    run(rig, 0.1)
    assert rig.autopilot.in_control[-1] is True


def test_a_tick_that_keeps_raising_is_not_in_control(monkeypatch):
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.5)
    failing = True

    def read():
        if failing:
            raise RuntimeError("a broken reading")
        return autopilot_reading(3.0, armed=True)

    monkeypatch.setattr(rig.backend, "read", read)
    run(rig, 3.0)
    assert not any(rig.autopilot.in_control[-100:])
    failing = False
    run(rig, 0.5)
    assert rig.autopilot.in_control[-1] is False  # within healthy_after_fault_s
    run(rig, 0.6)
    assert rig.autopilot.in_control[-1] is True


def test_a_take_off_that_never_reaches_its_height_lands():
    rig = make()
    assert rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0)).accepted
    rig.backend.reading = autopilot_reading(1.2, armed=True)  # stuck at 1.2 m
    run(rig, rig.agent.config.takeoff_timeout_s - 1.0)
    assert rig.agent.mode is FlightMode.TAKEOFF
    run(rig, 1.5)
    wait_for_maneuvers(rig.agent, rig.autopilot, 2)
    assert rig.autopilot.calls[-1] == "land"
    assert rig.agent.mode is FlightMode.LANDING
    changes = [e for e in rig.link.events if e.kind is EventKind.MODE_CHANGED]
    assert "take-off not at 3.0 m after 40 s (at 1.2 m)" in changes[-1].detail


def test_kill_is_never_refused_for_a_command_in_flight():
    """A take-off the autopilot has not answered yet does not hold up a kill."""
    import threading

    rig = make()
    release = threading.Event()
    answers: list = []

    def slow_takeoff(height_m: float):
        release.wait(5.0)
        return rig.autopilot._answer("takeoff")

    rig.autopilot.takeoff = slow_takeoff  # type: ignore[method-assign]
    worker = threading.Thread(
        target=lambda: answers.append(
            rig.agent.handle_command(cmd(CommandKind.TAKEOFF, 3.0))
        )
    )
    worker.start()
    wait_until = time.monotonic() + 2.0
    while rig.agent.mode is not FlightMode.TAKEOFF and time.monotonic() < wait_until:
        time.sleep(0.01)
    busy = rig.agent.handle_command(cmd(CommandKind.LAND))
    assert not busy.accepted
    assert "busy" in busy.reason
    started = time.monotonic()
    killed = rig.agent.handle_command(cmd(CommandKind.KILL))
    assert time.monotonic() - started < 0.5
    assert killed.accepted, killed.reason
    assert rig.agent.mode is FlightMode.DISARMED
    release.set()
    worker.join(5.0)
    assert rig.autopilot.calls[-2:] == ["kill", "takeoff"]
    assert not answers[0].accepted
    assert "overtaken" in answers[0].reason
    assert rig.agent.mode is FlightMode.DISARMED  # the late answer changes nothing
    assert not rig.agent.armed


# --- the pilot wins ------------------------------------------------------------


def test_a_mode_the_agent_did_not_ask_for_is_the_pilots():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.5, planner=True)
    assert rig.agent.mode is FlightMode.TRACKING
    rig.backend.reading = autopilot_reading(3.0, armed=True, mode="LOITER")
    rig.backend.sent.clear()
    run(rig, 1.0, planner=True)
    assert rig.agent.mode is FlightMode.PILOT
    assert set(rig.backend.sent) == {None}  # nothing commanded
    changes = [e for e in rig.link.events if e.kind is EventKind.MODE_CHANGED]
    assert "LOITER, not asked for by the agent" in changes[-1].detail
    # its failsafes do not switch the pilot's mode: the planner goes, low battery
    rig.link.planner_lost_at_s = rig.clock.monotonic_s()
    rig.backend.reading = replace(rig.backend.reading, battery_fraction=0.1)
    run(rig, 8.0)
    time.sleep(0.05)
    assert rig.autopilot.calls == []
    assert rig.agent.mode is FlightMode.PILOT
    # GUIDED given back: the agent holds where the vehicle is
    rig.backend.reading = autopilot_reading(3.0, armed=True, battery_fraction=0.9)
    run(rig, 0.1)
    assert rig.agent.mode is FlightMode.HOLD


def test_a_landing_switched_out_of_land_into_guided_lands_on_its_own():
    rig = make(autopilot_reading(3.0, armed=True))
    run(rig, 0.3, planner=True)
    assert rig.agent.handle_command(cmd(CommandKind.LAND)).accepted
    rig.backend.reading = autopilot_reading(3.0, armed=True, mode="LAND")
    run(rig, 0.2)
    assert rig.agent.mode is FlightMode.LANDING
    rig.backend.reading = autopilot_reading(2.5, armed=True, mode="GUIDED")
    rig.backend.sent.clear()
    run(rig, 0.5)
    assert rig.agent.mode is FlightMode.LANDING
    descending = [c for c in rig.backend.sent if isinstance(c, VelocityCommand)]
    assert descending
    assert descending[-1].velocity_enu_mps[2] < 0.0


def test_the_autopilots_texts_reach_the_operator_as_events_at_a_bounded_rate():
    rig = make(autopilot_reading(0.0))
    rig.autopilot.texts = [f"WARNING: PreArm: check {i}" for i in range(8)]
    run(rig, 0.1)
    relayed = [e.detail for e in rig.link.events if e.kind is EventKind.AUTOPILOT_TEXT]
    assert relayed == [f"WARNING: PreArm: check {i}" for i in range(5)]
    rig.autopilot.texts = ["CRITICAL: EKF3 IMU0 emergency yaw reset"]
    run(rig, 1.1)
    relayed = [e.detail for e in rig.link.events if e.kind is EventKind.AUTOPILOT_TEXT]
    assert relayed[5:] == [
        "WARNING: PreArm: check 5",
        "WARNING: PreArm: check 6",
        "WARNING: PreArm: check 7",
        "CRITICAL: EKF3 IMU0 emergency yaw reset",
    ]


def test_the_autopilots_health_is_in_the_state():
    rig = make(autopilot_reading(0.0, prearm_ok=False, sensors_unhealthy=("GPS",)))
    run(rig, 0.5)
    state = rig.link.states[-1]
    assert state.prearm_ok is False
    assert state.sensors_unhealthy == ("GPS",)
