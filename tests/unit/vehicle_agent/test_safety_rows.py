"""The failsafe rows added for real flight: battery, position, fence, health."""

import math

import pytest

from groundstation.protocol import Failsafe
from vehicle_agent.safety import (
    FailsafeAction,
    FailsafeLimits,
    Fence,
    SafetyInputs,
    SafetyState,
    decide,
    outside_geofence,
    preflight_refusal,
    reset,
)

LIMITS = FailsafeLimits()


def inputs(now_s: float = 10.0, **overrides):
    base = dict(
        now_s=now_s,
        flying=True,
        flying_since_s=0.0,
        last_setpoint_s=now_s - 0.1,
        setpoint_ttl_s=0.5,
        planner_lost_since_s=None,
        position_enu_m=(1.0, 2.0, 3.0),
        airborne=True,
    )
    base.update(overrides)
    return SafetyInputs(**base)


def run(steps, limits=LIMITS, state=None):
    """Decide over a list of inputs; the last decision."""
    state = state or SafetyState()
    decision = None
    for step in steps:
        decision = decide(state, step, limits)
        state = decision.state
    assert decision is not None
    return decision


def test_nominal_flight_has_no_failsafe():
    decision = run([inputs(battery_fraction=0.9)])
    assert decision.action is FailsafeAction.NONE
    assert decision.failsafe is None


def test_low_battery_returns_to_launch_and_stays_latched():
    decision = run([inputs(battery_fraction=0.2)])
    assert decision.action is FailsafeAction.RETURN_TO_LAUNCH
    assert decision.failsafe is Failsafe.BATTERY_LOW
    # A reading that bounces back up does not resume the mission.
    decision = run([inputs(battery_fraction=0.3)], state=decision.state)
    assert decision.action is FailsafeAction.RETURN_TO_LAUNCH


def test_low_battery_can_be_configured_to_land():
    limits = FailsafeLimits(battery_low_action=FailsafeAction.LAND)
    assert run([inputs(battery_fraction=0.2)], limits).action is FailsafeAction.LAND


def test_critical_battery_lands_even_while_returning():
    decision = run([inputs(flying=False, airborne=True, battery_fraction=0.1)])
    assert decision.action is FailsafeAction.LAND
    assert decision.failsafe is Failsafe.BATTERY_CRITICAL


def test_battery_on_the_ground_raises_nothing():
    decision = run([inputs(flying=False, airborne=False, battery_fraction=0.05)])
    assert decision.action is FailsafeAction.NONE


def test_an_invalid_position_brakes_then_lands():
    steps = [inputs(now_s=10.0 + 0.5 * k, position_valid=False) for k in range(8)]
    decision = run(steps[:2])
    assert decision.action is FailsafeAction.BRAKE
    assert decision.failsafe is Failsafe.POSITION_INVALID
    decision = run(steps[2:], state=decision.state)  # 3.5 s in: still braking
    assert decision.action is FailsafeAction.BRAKE
    later = inputs(
        now_s=10.0 + LIMITS.position_invalid_land_s + 0.1, position_valid=False
    )
    decision = run([later], state=decision.state)
    assert decision.action is FailsafeAction.LAND
    # Escalated: a position that comes back does not cancel the landing.
    back = run([inputs(now_s=20.0)], state=decision.state)
    assert back.action is FailsafeAction.LAND
    assert reset(back.state).active == frozenset()


def test_a_position_that_recovers_in_time_clears_the_brake():
    decision = run([inputs(now_s=10.0, position_valid=False)])
    decision = run([inputs(now_s=12.0)], state=decision.state)
    assert decision.action is FailsafeAction.NONE
    assert Failsafe.POSITION_INVALID in decision.left


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_position_is_never_inside_the_fence(bad):
    assert outside_geofence((bad, 0.0, 3.0), LIMITS)
    assert outside_geofence((0.0, 0.0, bad), LIMITS)


def test_the_mission_fence_is_applied_when_stricter():
    fence = Fence.local(LIMITS).stricter(radius_m=20.0, floor_m=0.0, ceiling_m=10.0)
    assert fence.radius_m == 20.0
    assert fence.floor_m == LIMITS.geofence_floor_m  # the local floor is stricter
    assert fence.ceiling_m == 10.0
    decision = run([inputs(position_enu_m=(21.0, 0.0, 3.0), fence=fence)])
    assert decision.action is FailsafeAction.RETURN
    assert run([inputs(position_enu_m=(21.0, 0.0, 3.0))]).action is FailsafeAction.NONE


def test_a_mission_fence_that_leaves_no_room_is_ignored():
    local = Fence.local(LIMITS)
    assert local.stricter(radius_m=50.0, floor_m=40.0, ceiling_m=45.0) == local


def test_the_fence_applies_while_taking_off_except_its_floor():
    fence = Fence.local(LIMITS).stricter(20.0, 0.0, 10.0)
    taking_off = dict(flying=False, airborne=True, fence=fence, last_setpoint_s=None)
    low = run([inputs(position_enu_m=(0.0, 0.0, 0.1), **taking_off)])
    assert low.action is FailsafeAction.NONE
    high = run([inputs(position_enu_m=(0.0, 0.0, 11.0), **taking_off)])
    assert high.failsafe is Failsafe.GEOFENCE


def test_outside_the_fence_too_long_lands():
    outside = (LIMITS.geofence_radius_m + 5.0, 0.0, 3.0)
    decision = run([inputs(now_s=1.0, position_enu_m=outside)])
    assert decision.action is FailsafeAction.RETURN
    late = inputs(now_s=1.0 + LIMITS.geofence_land_s + 0.1, position_enu_m=outside)
    decision = run([late], state=decision.state)
    assert decision.action is FailsafeAction.LAND
    assert decision.state.latched is Failsafe.GEOFENCE


def test_autopilot_link_lost_is_reported_and_leaves_it_to_the_autopilot():
    decision = run([inputs(autopilot_link_ok=False, last_setpoint_s=8.0)])
    assert decision.failsafe is Failsafe.AUTOPILOT_LINK_LOST
    assert decision.action is FailsafeAction.NONE
    on_ground = run([inputs(flying=False, airborne=False, autopilot_link_ok=False)])
    assert Failsafe.AUTOPILOT_LINK_LOST in on_ground.state.active


@pytest.mark.parametrize(
    ("field", "failsafe"),
    [("agent_fault", Failsafe.AGENT_FAULT), ("duplicate_id", Failsafe.DUPLICATE_ID)],
)
def test_agent_fault_and_duplicate_id_hold(field, failsafe):
    decision = run([inputs(**{field: True})])
    assert decision.failsafe is failsafe
    assert decision.action is FailsafeAction.HOLD


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        (dict(position_valid=False), "no valid position"),
        (dict(battery_fraction=0.3), "battery 30% below the take-off threshold 40%"),
        (dict(position_enu_m=(500.0, 0.0, 0.0)), "outside the geofence"),
        (dict(duplicate_id=True), "another agent claims this vehicle id"),
    ],
)
def test_preflight_names_the_reason(kwargs, reason):
    args = dict(
        position_enu_m=(0.0, 0.0, 0.0),
        position_valid=True,
        battery_fraction=0.9,
        limits=LIMITS,
    )
    duplicate = kwargs.pop("duplicate_id", False)
    args.update(kwargs)
    refusal = preflight_refusal(**args, duplicate_id=duplicate)
    assert refusal is not None
    assert reason in refusal


def test_preflight_passes_a_healthy_vehicle():
    assert preflight_refusal((0.0, 0.0, 0.0), True, 0.9, LIMITS, fence=None) is None


def test_inconsistent_battery_thresholds_are_refused():
    with pytest.raises(ValueError, match="battery fractions"):
        FailsafeLimits(battery_low_fraction=0.5, battery_takeoff_fraction=0.4)
