"""The agent loop against a fake backend and link on a manual clock, and on the sim."""

import msgspec
import pytest

from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    EventKind,
    Failsafe,
    FlightMode,
    decode,
    encode,
)
from tests.unit.vehicle_agent.agent_fakes import FakeBackend, FakeLink, setpoint
from vehicle_agent.agent import VehicleAgent
from vehicle_agent.clock import ManualClock
from vehicle_agent.safety import FailsafeLimits
from vehicle_agent.vehicle import MOTORS_OFF

DT = 0.02


@pytest.fixture
def rig():
    clock = ManualClock()
    link = FakeLink(clock)
    backend = FakeBackend()
    agent = VehicleAgent("uav-01", backend, link, clock)
    agent.tick()
    return clock, link, backend, agent


def run(rig, seconds, setpoints=None, every=3):
    clock, link, _, agent = rig
    for k in range(round(seconds / DT)):
        if setpoints is not None and k % every == 0:
            link.offer(setpoints)
        clock.advance(DT)
        agent.tick()


def command(kind, height_m=None, vehicle_id="uav-01"):
    return Command(
        seq=1, stamp_s=1.7e9, vehicle_id=vehicle_id, kind=kind, height_m=height_m
    )


def take_off(rig, height_m=3.0):
    _, _, backend, agent = rig
    reply = agent.handle_command(command(CommandKind.TAKEOFF, height_m))
    assert reply.accepted, reply.reason
    backend.place(0.0, 0.0, height_m)
    run(rig, 6.0)
    assert agent.mode is FlightMode.HOVER


def test_starts_disarmed_and_publishes_state(rig):
    _, link, backend, agent = rig
    assert agent.mode is FlightMode.DISARMED
    assert backend.sent == [MOTORS_OFF]
    assert link.states[-1].mode is FlightMode.DISARMED
    assert link.states[-1].target_height_m is None


def test_state_is_published_at_25_hz_armed_and_5_hz_disarmed_on_the_ground(rig):
    run(rig, 1.0)
    assert 5 <= len(rig[1].states) <= 7
    assert rig[3].handle_command(command(CommandKind.ARM)).accepted
    run(rig, 0.1)
    before = len(rig[1].states)
    run(rig, 1.0)
    assert 25 <= len(rig[1].states) - before <= 27


def test_take_off_hover_and_idle_without_setpoints(rig):
    take_off(rig)
    _, link, _, agent = rig
    state = link.states[-1]
    assert state.armed
    assert state.target_height_m == pytest.approx(3.0)
    run(rig, 30.0)  # no setpoint yet: the 5 s timer does not run
    assert agent.mode is FlightMode.HOVER
    assert agent.failsafe is None


def test_idle_hover_timeout_lands():
    clock = ManualClock()
    link, backend = FakeLink(clock), FakeBackend()
    agent = VehicleAgent(
        "uav-01", backend, link, clock, limits=FailsafeLimits(idle_hover_s=4.0)
    )
    rig = (clock, link, backend, agent)
    agent.tick()
    take_off(rig)
    run(rig, 5.0)
    assert agent.mode is FlightMode.LANDING
    assert agent.failsafe is Failsafe.IDLE_TIMEOUT


def test_tracks_then_holds_within_ttl_then_lands_within_5s(rig):
    take_off(rig)
    clock, link, backend, agent = rig
    run(rig, 1.0, setpoint(velocity_mps=(1.0, 0.0), height_m=4.0))
    assert agent.mode is FlightMode.TRACKING
    assert link.states[-1].target_height_m == pytest.approx(4.0)
    assert agent.setpoints_received > 10
    stop_s = clock.monotonic_s()
    while agent.mode is FlightMode.TRACKING:
        run(rig, DT)
    assert clock.monotonic_s() - stop_s <= 0.5 + 3 * DT
    assert agent.mode is FlightMode.HOLD
    assert agent.failsafe is Failsafe.SETPOINT_STALE
    while agent.mode is FlightMode.HOLD:
        run(rig, DT)
    assert clock.monotonic_s() - stop_s == pytest.approx(5.0, abs=0.1)
    assert agent.mode is FlightMode.LANDING
    entered = link.failsafe_events(EventKind.FAILSAFE_ENTERED)
    assert entered == ["setpoint_stale", "link_lost"]
    # Fresh setpoints do not undo a latched land.
    run(rig, 1.0, setpoint())
    assert agent.mode is FlightMode.LANDING
    backend.place(0.0, 0.0, 0.0)
    run(rig, 10.0)
    assert agent.mode is FlightMode.LANDED
    assert not agent.armed
    assert backend.sent[-1] == MOTORS_OFF
    # Leaving the latch needs the operator.
    assert agent.failsafe is Failsafe.LINK_LOST
    assert agent.handle_command(command(CommandKind.RESET)).accepted
    assert agent.failsafe is None


def test_hold_leaves_for_tracking_on_fresh_setpoints(rig):
    take_off(rig)
    _, link, _, agent = rig
    run(rig, 0.5, setpoint())
    run(rig, 1.0)
    assert agent.mode is FlightMode.HOLD
    run(rig, 0.2, setpoint(seq=2))
    assert agent.mode is FlightMode.TRACKING
    assert link.failsafe_events(EventKind.FAILSAFE_LEFT) == ["setpoint_stale"]


def test_planner_liveliness_lost_lands_after_5s(rig):
    take_off(rig)
    clock, link, _, agent = rig
    link.planner_lost_at_s = clock.monotonic_s()
    run(rig, 4.5, setpoint())
    assert agent.mode is FlightMode.TRACKING
    run(rig, 1.0, setpoint())
    assert agent.mode is FlightMode.LANDING
    assert agent.failsafe is Failsafe.PLANNER_LOST


def test_invalid_setpoints_are_rejected_and_counted(rig):
    take_off(rig)
    _, link, _, agent = rig
    run(rig, 0.3, setpoint(velocity_mps=(1.0, 0.0)))
    good = agent.setpoints_received
    for bad in (
        setpoint(velocity_mps=(6.0, 0.0), seq=5),
        setpoint(height_m=50.0, seq=6),
        setpoint(vehicle_id="uav-02", seq=7),
    ):
        link.offer(bad)
        run(rig, DT)
    link.decode_rejections = 4
    run(rig, 2 * DT)
    assert agent.setpoints_received == good
    assert agent.setpoints_rejected == 3 + 4
    assert link.states[-1].setpoints_rejected == 7
    assert any(e.kind is EventKind.SETPOINT_REJECTED for e in link.events)
    # The last good setpoint still flies the vehicle until it goes stale.
    assert agent.mode is FlightMode.TRACKING


def test_commands(rig):
    _clock, _link, backend, agent = rig
    assert not agent.handle_command(command(CommandKind.TAKEOFF)).accepted  # no height
    assert not agent.handle_command(command(CommandKind.TAKEOFF, 100.0)).accepted
    assert not agent.handle_command(command(CommandKind.HOLD)).accepted  # on ground
    assert agent.handle_command(command(CommandKind.ARM)).accepted
    assert agent.armed
    assert agent.mode is FlightMode.LANDED
    assert agent.handle_command(command(CommandKind.DISARM)).accepted
    take_off(rig)
    reply = agent.handle_command(command(CommandKind.TAKEOFF, 3.0))
    assert not reply.accepted
    assert "not on the ground" in reply.reason
    assert not agent.handle_command(command(CommandKind.DISARM)).accepted
    assert not agent.handle_command(command(CommandKind.ARM)).accepted
    other = agent.handle_command(command(CommandKind.LAND, vehicle_id="uav-02"))
    assert not other.accepted
    # Operator hold: setpoints do not resume tracking until RESET.
    assert agent.handle_command(command(CommandKind.HOLD)).accepted
    run(rig, 0.5, setpoint())
    assert agent.mode is FlightMode.HOLD
    assert agent.handle_command(command(CommandKind.RESET)).accepted
    run(rig, 0.2, setpoint(seq=3))
    assert agent.mode is FlightMode.TRACKING
    reply = agent.handle_command(command(CommandKind.LAND))
    assert reply.accepted
    assert reply.mode is FlightMode.LANDING
    assert agent.handle_command(command(CommandKind.KILL)).accepted
    assert agent.mode is FlightMode.DISARMED
    assert not agent.armed
    assert agent.failsafe is Failsafe.EMERGENCY
    run(rig, DT)
    assert backend.sent[-1] == MOTORS_OFF
    assert agent.handle_command(command(CommandKind.TAKEOFF, 2.0)).accepted
    assert agent.failsafe is None


@pytest.mark.parametrize(
    "payload",
    [
        None,
        b"",
        b"not json",
        b'{"type":"command"}',
        b"[1,2]",
        b'{"type":"command","seq":1,"stamp_s":1,"vehicle_id":"uav-01","kind":"fly"}',
        b'{"type":"command","seq":-1,"stamp_s":1,"vehicle_id":"uav-01","kind":"land"}',
        b"\xff\xfe" * 100,
    ],
)
def test_malformed_commands_get_a_rejected_reply(rig, payload):
    reply = decode(rig[3].handle_command_payload(payload), CommandReply)
    assert not reply.accepted
    assert reply.reason
    assert rig[3].mode is FlightMode.DISARMED


def test_command_payload_round_trip(rig):
    raw = rig[3].handle_command_payload(encode(command(CommandKind.ARM)))
    reply = decode(raw, CommandReply)
    assert reply.accepted
    assert reply.kind is CommandKind.ARM
    assert msgspec.json.decode(raw)["mode"] == "landed"


def test_flight_on_the_simulator():
    """Take off, track, lose the planner's setpoints, hold, land: on the real model."""
    from vehicle_agent.backends.sim import SimWorld

    clock = ManualClock()
    link = FakeLink(clock)
    world = SimWorld([(2.0, -1.0)], seed=3)
    agent = VehicleAgent("uav-01", world.backend(0), link, clock)

    def fly(seconds, sp=None):
        for k in range(round(seconds / DT)):
            if sp is not None and k % 3 == 0:
                link.offer(sp)
            agent.tick()
            world.advance(DT)
            clock.advance(DT)

    fly(DT)
    assert agent.handle_command(command(CommandKind.TAKEOFF, 3.0)).accepted
    fly(8.0)
    assert agent.mode is FlightMode.HOVER
    hover = world.read(0)
    assert hover.height_m == pytest.approx(3.0, abs=0.3)
    assert hover.position_enu_m[:2] == pytest.approx((2.0, -1.0), abs=0.3)
    fly(6.0, setpoint(velocity_mps=(1.5, 1.0), height_m=4.0))
    tracking = world.read(0)
    assert agent.mode is FlightMode.TRACKING
    assert tracking.velocity_enu_mps[:2] == pytest.approx((1.5, 1.0), abs=0.25)
    assert tracking.height_m == pytest.approx(4.0, abs=0.3)
    fly(0.6)
    assert agent.mode is FlightMode.HOLD
    hold_point = agent.hold_enu_m
    fly(4.0)
    held = world.read(0)
    assert held.position_enu_m[:2] == pytest.approx(hold_point, abs=0.5)
    assert held.height_m == pytest.approx(4.0, abs=0.3)
    fly(1.0)
    assert agent.mode is FlightMode.LANDING
    fly(10.0)
    assert agent.mode is FlightMode.LANDED
    assert not agent.armed
    assert world.read(0).on_ground
