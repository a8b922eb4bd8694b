"""FlightState: its transitions, the events they queue, and what they refuse."""

import math
from dataclasses import replace

import pytest

from groundstation.protocol import EventKind, Failsafe, FlightMode
from tests.unit.vehicle_agent.agent_fakes import autopilot_reading, setpoint
from vehicle_agent.clock import ManualClock
from vehicle_agent.events import EventQueue
from vehicle_agent.flight_state import FlightState
from vehicle_agent.height_reference import LANDING_GOAL_M, HeightReference
from vehicle_agent.safety import SafetyState
from vehicle_agent.vehicle import VehicleReading

MIN_HEIGHT_M = 0.5


class Rig:
    def __init__(self) -> None:
        self.clock = ManualClock()
        self.height = HeightReference(
            takeoff_climb_mps=1.0,
            landing_descent_mps=0.7,
            max_climb_mps=1.5,
            decel_mps2=0.5,
            takeoff_lead_m=0.3,
        )
        self.flight = FlightState(
            "uav-01",
            self.clock,
            min_height_m=MIN_HEIGHT_M,
            height=self.height,
            events=EventQueue("uav-01", self.clock),
            describe_failsafe=lambda failsafe: f"about {failsafe.value}",
        )

    def events(self) -> list[tuple[EventKind, str]]:
        return [(e.kind, e.detail) for e in self.flight.take_events()]


def at(east: float, north: float, up: float, **overrides: object) -> VehicleReading:
    reading = VehicleReading(
        position_enu_m=(east, north, up),
        velocity_enu_mps=(0.0, 0.0, 0.0),
        yaw_enu_rad=0.5,
        on_ground=up <= 0.0,
    )
    return replace(reading, **overrides)  # type: ignore[arg-type]


def flying(rig: Rig, height_m: float = 3.0) -> None:
    """Take off with the agent's own ramp and complete it."""
    reading = at(1.0, 2.0, 0.0)
    rig.flight.observe(reading)
    rig.flight.attach(reading, 0.0)
    rig.flight.start_takeoff(reading, height_m, "take-off", autopilot=False)
    rig.flight.takeoff_complete(1.0)
    rig.flight.take_events()


def test_a_new_mode_is_entered_once_with_its_event_and_time():
    rig = Rig()
    rig.flight.observe(at(1.0, 2.0, 0.0))
    rig.clock.advance(2.0)
    rig.flight.set_mode(FlightMode.LANDED, "because")
    rig.flight.set_mode(FlightMode.LANDED, "again")
    assert rig.flight.mode is FlightMode.LANDED
    assert rig.flight.mode_since_s == 2.0
    events = rig.flight.take_events()
    assert [(e.kind, e.mode, e.detail) for e in events] == [
        (EventKind.MODE_CHANGED, FlightMode.LANDED, "because")
    ]
    assert events[0].position_m == (1.0, 2.0, 0.0)
    assert not rig.flight.events_waiting


def test_an_event_without_a_finite_position_has_none():
    rig = Rig()
    rig.flight.observe(at(math.nan, 0.0, 1.0))
    rig.flight.queue_event(EventKind.AUTOPILOT_TEXT, detail="x" * 2000)
    (event,) = rig.flight.take_events()
    assert event.position_m is None
    assert event.mode is FlightMode.DISARMED
    assert len(event.detail) == 1000


def test_attaching_on_the_ground_keeps_the_vehicle_as_it_is():
    rig = Rig()
    rig.flight.attach(at(1.0, 2.0, 0.0), 0.0)
    assert rig.flight.attached
    assert rig.flight.mode is FlightMode.DISARMED
    assert not rig.flight.armed
    assert rig.events() == []
    armed = Rig()
    armed.flight.attach(at(1.0, 2.0, 0.0, armed=True), 0.0)
    assert armed.flight.mode is FlightMode.LANDED
    assert armed.flight.armed
    assert armed.events() == [(EventKind.MODE_CHANGED, "attached: armed on the ground")]


def test_attaching_in_flight_holds_there_and_takes_home_there():
    rig = Rig()
    rig.flight.attach(autopilot_reading(0.2, armed=True, on_ground=False), 7.0)
    assert rig.flight.mode is FlightMode.HOLD
    assert rig.flight.armed
    assert rig.flight.flying_since_s == 7.0
    assert rig.flight.home_enu_m == (0.0, 0.0)
    assert rig.height.goal_m == MIN_HEIGHT_M  # never below the minimum
    assert rig.height.ref_m == 0.2
    landing = Rig()
    landing.flight.attach(autopilot_reading(4.0, armed=True, mode="LAND"), 0.0)
    assert landing.flight.mode is FlightMode.LANDING
    assert landing.flight.autopilot_flies


def test_failsafes_entered_and_left_are_events_in_order_with_their_detail():
    rig = Rig()
    rig.flight.set_safety(
        SafetyState(frozenset({Failsafe.SETPOINT_STALE, Failsafe.LINK_LOST}))
    )
    assert rig.flight.safety.primary is Failsafe.LINK_LOST
    entered = rig.flight.take_events()
    assert [(e.kind, e.failsafe, e.detail) for e in entered] == [
        (EventKind.FAILSAFE_ENTERED, f, f"about {f.value}")
        for f in sorted({Failsafe.SETPOINT_STALE, Failsafe.LINK_LOST})
    ]
    rig.flight.set_safety(SafetyState(frozenset({Failsafe.LINK_LOST})))
    assert [(e.kind, e.failsafe) for e in rig.flight.take_events()] == [
        (EventKind.FAILSAFE_LEFT, Failsafe.SETPOINT_STALE)
    ]


def test_an_operator_reset_clears_a_latched_failsafe_and_the_hold():
    rig = Rig()
    flying(rig)
    rig.flight.operator_hold_here(at(1.0, 2.0, 3.0))
    rig.flight.latch(Failsafe.EMERGENCY)
    assert rig.flight.safety.latched is Failsafe.EMERGENCY
    assert rig.flight.operator_hold
    rig.flight.operator_reset()
    assert rig.flight.safety == SafetyState()
    assert not rig.flight.operator_hold
    kinds = [kind for kind, _ in rig.events()]
    assert kinds[-2:] == [EventKind.FAILSAFE_ENTERED, EventKind.FAILSAFE_LEFT]


def test_an_own_take_off_ramps_from_the_vehicle_an_autopilots_from_the_goal():
    own = Rig()
    reading = at(1.0, 2.0, 0.1)
    own.flight.start_takeoff(reading, 3.0, "up", autopilot=False)
    assert own.flight.mode is FlightMode.TAKEOFF
    assert own.flight.armed
    assert not own.flight.autopilot_flies
    assert (own.height.ref_m, own.height.goal_m) == (0.1, 3.0)
    assert own.flight.home_enu_m == own.flight.hold_enu_m == (1.0, 2.0)
    assert own.flight.yaw_ref_rad == 0.5
    auto = Rig()
    auto.flight.start_takeoff(reading, 3.0, "up", autopilot=True)
    assert not auto.flight.armed  # until the autopilot accepts
    assert auto.flight.autopilot_flies
    assert (auto.height.ref_m, auto.height.goal_m) == (3.0, 3.0)
    auto.flight.takeoff_refused(FlightMode.DISARMED, "refused")
    assert auto.flight.mode is FlightMode.DISARMED
    assert not auto.flight.autopilot_flies


def test_take_off_complete_hovers_and_starts_the_flying_clock():
    rig = Rig()
    flying(rig)
    assert rig.flight.mode is FlightMode.HOVER
    assert rig.flight.flying_since_s == 1.0
    assert rig.flight.flying
    assert rig.flight.airborne


def test_an_operator_hold_during_a_take_off_stops_the_climb_where_it_is():
    rig = Rig()
    reading = at(1.0, 2.0, 0.0)
    rig.flight.start_takeoff(reading, 3.0, "up", autopilot=True)
    rig.clock.advance(4.0)
    rig.flight.operator_hold_here(at(1.5, 2.5, 1.2))
    assert rig.flight.mode is FlightMode.HOLD
    assert rig.flight.operator_hold
    assert rig.flight.hold_enu_m == (1.5, 2.5)
    assert (rig.height.ref_m, rig.height.goal_m) == (1.2, 1.2)
    assert rig.flight.flying_since_s == 4.0
    rig.flight.release_operator_hold()
    assert not rig.flight.operator_hold


def test_an_own_landing_descends_over_where_it_began():
    rig = Rig()
    flying(rig)
    rig.flight.hand_to_autopilot(FlightMode.RETURNING, "rtl")
    assert rig.flight.autopilot_flies
    rig.flight.start_landing(at(4.0, 5.0, 2.0), "land")
    assert rig.flight.mode is FlightMode.LANDING
    assert not rig.flight.autopilot_flies
    assert rig.flight.hold_enu_m == (4.0, 5.0)
    assert rig.height.goal_m == LANDING_GOAL_M
    rig.flight.disarm(FlightMode.LANDED, "touchdown, disarmed")
    assert not rig.flight.armed
    assert rig.flight.on_ground


def test_tracking_keeps_the_hold_point_under_the_vehicle():
    rig = Rig()
    flying(rig)
    rig.flight.track(setpoint(height_m=4.0, heading_rad=1.0), (6.0, 7.0))
    assert rig.height.goal_m == 4.0
    assert rig.flight.yaw_ref_rad == 1.0
    assert rig.flight.hold_enu_m == (6.0, 7.0)
    rig.flight.track(setpoint(height_m=5.0), (6.5, 7.0))
    assert rig.flight.yaw_ref_rad == 1.0  # no heading: the last one stays


def test_a_brake_holds_the_height_and_its_end_holds_where_the_vehicle_is():
    rig = Rig()
    flying(rig)
    rig.flight.start_brake(0.2)
    assert rig.flight.brake
    assert rig.flight.mode is FlightMode.HOLD
    assert rig.height.goal_m == MIN_HEIGHT_M
    rig.flight.end_brake(at(8.0, 9.0, 3.0))
    assert not rig.flight.brake
    assert rig.flight.hold_enu_m == (8.0, 9.0)


def test_flying_home_never_descends_below_the_minimum():
    rig = Rig()
    flying(rig, height_m=0.5)
    rig.height.set_goal(0.2)
    rig.flight.operator_hold_here(at(1.0, 2.0, 0.5))
    rig.flight.fly_home("low battery")
    assert rig.flight.mode is FlightMode.RETURNING
    assert not rig.flight.operator_hold
    assert rig.height.goal_m == MIN_HEIGHT_M


def test_following_the_autopilot_disarm_lands_a_landing_and_stops_a_flight():
    rig = Rig()
    rig.flight.attach(autopilot_reading(4.0, armed=True, mode="LAND"), 0.0)
    rig.flight.follow_autopilot(autopilot_reading(0.0, armed=False, mode="LAND"), 1.0)
    assert rig.flight.mode is FlightMode.LANDED
    assert not rig.flight.armed
    assert not rig.flight.autopilot_flies
    held = Rig()
    held.flight.attach(autopilot_reading(4.0, armed=True), 0.0)
    held.flight.follow_autopilot(autopilot_reading(4.0, armed=False), 1.0)
    assert held.flight.mode is FlightMode.DISARMED


def test_following_the_autopilot_a_pilots_mode_and_guided_given_back():
    rig = Rig()
    rig.flight.attach(autopilot_reading(4.0, armed=True), 0.0)
    rig.flight.follow_autopilot(autopilot_reading(4.0, armed=True, mode="LOITER"), 1.0)
    assert rig.flight.mode is FlightMode.PILOT
    rig.flight.follow_autopilot(autopilot_reading(5.0, armed=True), 2.0)
    assert rig.flight.mode is FlightMode.HOLD
    assert rig.flight.flying_since_s == 2.0
    assert rig.height.goal_m == 5.0
    details = [detail for _, detail in rig.events()]
    assert details[-1] == "given GUIDED back: holding"


def test_following_the_autopilot_its_own_landing_then_guided_lands_by_the_agent():
    rig = Rig()
    rig.flight.attach(autopilot_reading(4.0, armed=True), 0.0)
    rig.flight.follow_autopilot(autopilot_reading(4.0, armed=True, mode="LAND"), 1.0)
    assert rig.flight.mode is FlightMode.LANDING
    assert rig.flight.autopilot_flies
    rig.flight.follow_autopilot(autopilot_reading(3.0, armed=True, mode="LAND"), 1.1)
    rig.flight.follow_autopilot(autopilot_reading(3.0, armed=True), 1.2)
    assert rig.flight.mode is FlightMode.LANDING
    assert not rig.flight.autopilot_flies  # the agent's own descent now
    assert rig.height.goal_m == LANDING_GOAL_M


@pytest.mark.parametrize("mode", ["LAND", "RTL"])
def test_guided_before_the_autopilot_was_seen_landing_is_not_a_handback(mode):
    rig = Rig()
    rig.flight.attach(autopilot_reading(4.0, armed=True), 0.0)
    rig.flight.hand_to_autopilot(
        FlightMode.LANDING if mode == "LAND" else FlightMode.RETURNING, "asked"
    )
    rig.flight.follow_autopilot(autopilot_reading(4.0, armed=True), 1.0)
    assert rig.flight.autopilot_flies  # the mode switch may not have happened yet
