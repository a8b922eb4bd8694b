"""Failsafe decisions as a table, the latch property, and setpoint validation."""

from dataclasses import replace

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.protocol import Failsafe
from tests.unit.vehicle_agent.agent_fakes import setpoint
from vehicle_agent.safety import (
    FailsafeAction,
    FailsafeLimits,
    SafetyInputs,
    SafetyState,
    decide,
    fence_velocity,
    inside_geofence_point,
    latch,
    reset,
    setpoint_rejection,
)

LIMITS = FailsafeLimits()
F = Failsafe
A = FailsafeAction

BASE = SafetyInputs(
    now_s=100.0,
    flying=True,
    flying_since_s=50.0,
    last_setpoint_s=99.9,
    setpoint_ttl_s=0.5,
    planner_lost_since_s=None,
    position_enu_m=(0.0, 0.0, 5.0),
)


def state(*failsafes: Failsafe) -> SafetyState:
    return SafetyState(frozenset(failsafes))


TABLE = [
    # (id, prior state, input changes, action, reported failsafe, entered, left)
    ("fresh setpoint: fly", state(), {}, A.NONE, None, (), ()),
    (
        "age at ttl: still fresh",
        state(),
        {"last_setpoint_s": 99.5},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "older than ttl: hold",
        state(),
        {"last_setpoint_s": 99.4},
        A.HOLD,
        F.SETPOINT_STALE,
        (F.SETPOINT_STALE,),
        (),
    ),
    (
        "own ttl respected",
        state(),
        {"last_setpoint_s": 99.0, "setpoint_ttl_s": 1.5},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "ttl capped by the limits",
        state(),
        {"last_setpoint_s": 97.5, "setpoint_ttl_s": 30.0},
        A.HOLD,
        F.SETPOINT_STALE,
        (F.SETPOINT_STALE,),
        (),
    ),
    (
        "hold clears on a fresh setpoint",
        state(F.SETPOINT_STALE),
        {},
        A.NONE,
        None,
        (),
        (F.SETPOINT_STALE,),
    ),
    (
        "5 s without setpoint: land",
        state(F.SETPOINT_STALE),
        {"last_setpoint_s": 94.9},
        A.LAND,
        F.LINK_LOST,
        (F.LINK_LOST,),
        (),
    ),
    (
        "just under 5 s: hold",
        state(F.SETPOINT_STALE),
        {"last_setpoint_s": 95.1},
        A.HOLD,
        F.SETPOINT_STALE,
        (),
        (),
    ),
    (
        "before the first setpoint: hover",
        state(),
        {"last_setpoint_s": None, "flying_since_s": 45.0},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "idle hover timeout: land",
        state(),
        {"last_setpoint_s": None, "flying_since_s": 39.0},
        A.LAND,
        F.IDLE_TIMEOUT,
        (F.IDLE_TIMEOUT,),
        (),
    ),
    (
        "planner gone 5 s: land",
        state(),
        {"planner_lost_since_s": 94.0},
        A.LAND,
        F.PLANNER_LOST,
        (F.PLANNER_LOST,),
        (),
    ),
    (
        "planner gone 4 s: fly",
        state(),
        {"planner_lost_since_s": 96.0},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "planner lost before take-off counts from take-off",
        state(),
        {"planner_lost_since_s": 10.0, "flying_since_s": 97.0},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "land latch survives fresh setpoints",
        state(F.LINK_LOST),
        {},
        A.LAND,
        F.LINK_LOST,
        (),
        (),
    ),
    (
        "land latch survives landing",
        state(F.PLANNER_LOST),
        {"flying": False},
        A.LAND,
        F.PLANNER_LOST,
        (),
        (),
    ),
    (
        "on the ground holds clear",
        state(F.SETPOINT_STALE, F.GEOFENCE),
        {"flying": False},
        A.NONE,
        None,
        (),
        (F.GEOFENCE, F.SETPOINT_STALE),
    ),
    (
        "on the ground nothing triggers",
        state(),
        {"flying": False, "last_setpoint_s": 0.0, "planner_lost_since_s": 0.0},
        A.NONE,
        None,
        (),
        (),
    ),
    (
        "beyond the radius: return",
        state(),
        {"position_enu_m": (80.0, 70.0, 5.0)},
        A.RETURN,
        F.GEOFENCE,
        (F.GEOFENCE,),
        (),
    ),
    (
        "above the ceiling: return",
        state(),
        {"position_enu_m": (0.0, 0.0, 36.0)},
        A.RETURN,
        F.GEOFENCE,
        (F.GEOFENCE,),
        (),
    ),
    (
        "below the floor: return",
        state(),
        {"position_enu_m": (0.0, 0.0, 0.2)},
        A.RETURN,
        F.GEOFENCE,
        (F.GEOFENCE,),
        (),
    ),
    (
        "geofence hysteresis keeps returning",
        state(F.GEOFENCE),
        {"position_enu_m": (99.5, 0.0, 5.0)},
        A.RETURN,
        F.GEOFENCE,
        (),
        (),
    ),
    (
        "geofence clears well inside",
        state(F.GEOFENCE),
        {"position_enu_m": (98.5, 0.0, 5.0)},
        A.NONE,
        None,
        (),
        (F.GEOFENCE,),
    ),
    (
        "geofence outranks stale",
        state(),
        {"position_enu_m": (0.0, 0.0, 40.0), "last_setpoint_s": 99.0},
        A.RETURN,
        F.GEOFENCE,
        (F.GEOFENCE, F.SETPOINT_STALE),
        (),
    ),
    (
        "land outranks geofence",
        state(F.PLANNER_LOST),
        {"position_enu_m": (0.0, 0.0, 40.0)},
        A.LAND,
        F.PLANNER_LOST,
        (F.GEOFENCE,),
        (),
    ),
    (
        "emergency latch lands",
        state(F.EMERGENCY),
        {"flying": False},
        A.LAND,
        F.EMERGENCY,
        (),
        (),
    ),
]


@pytest.mark.parametrize(
    ("prior", "changes", "action", "failsafe", "entered", "left"),
    [row[1:] for row in TABLE],
    ids=[row[0] for row in TABLE],
)
def test_decide(prior, changes, action, failsafe, entered, left):
    decision = decide(prior, replace(BASE, **changes), LIMITS)
    assert decision.action is action
    assert decision.failsafe == failsafe
    assert decision.entered == entered
    assert decision.left == left


def test_reset_and_latch():
    latched = latch(SafetyState(), F.EMERGENCY)
    assert latched.latched is F.EMERGENCY
    assert reset(latched) == SafetyState()


inputs = st.builds(
    SafetyInputs,
    now_s=st.floats(0.0, 1e4),
    flying=st.booleans(),
    flying_since_s=st.floats(0.0, 1e4),
    last_setpoint_s=st.none() | st.floats(0.0, 1e4),
    setpoint_ttl_s=st.floats(0.01, 60.0),
    planner_lost_since_s=st.none() | st.floats(0.0, 1e4),
    position_enu_m=st.tuples(
        st.floats(-500, 500), st.floats(-500, 500), st.floats(-5, 60)
    ),
)


@settings(max_examples=200, deadline=None)
@given(
    trigger=st.sampled_from([F.LINK_LOST, F.PLANNER_LOST, F.IDLE_TIMEOUT, F.EMERGENCY]),
    sequence=st.lists(inputs, min_size=1, max_size=30),
)
def test_a_land_failsafe_stays_latched_until_reset(trigger, sequence):
    current = latch(SafetyState(), trigger)
    for observation in sequence:
        decision = decide(current, observation, LIMITS)
        assert decision.action is FailsafeAction.LAND
        assert trigger in decision.state.active
        assert trigger not in decision.left
        current = decision.state
    assert decide(reset(current), sequence[-1], LIMITS).state.latched in (
        None,
        F.LINK_LOST,
        F.PLANNER_LOST,
        F.IDLE_TIMEOUT,
    )


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({}, None),
        ({"vehicle_id": "uav-02"}, "for vehicle"),
        ({"velocity_mps": (4.0, 3.1)}, "speed"),
        ({"velocity_mps": (3.0, 4.0)}, None),
        ({"height_m": 0.4}, "height"),
        ({"height_m": 30.5}, "height"),
        ({"height_m": 30.0}, None),
    ],
)
def test_setpoint_rejection(changes, reason):
    candidate = msgspec.structs.replace(setpoint(), **changes)
    result = setpoint_rejection(candidate, "uav-01", LIMITS)
    if reason is None:
        assert result is None
    else:
        assert result is not None
        assert reason in result


def test_fence_velocity_drops_only_the_outward_part_near_the_fence():
    inside = (10.0, 0.0, 5.0)
    assert fence_velocity((2.0, 1.0), inside, LIMITS) == (2.0, 1.0)
    at_fence = (99.5, 0.0, 5.0)
    assert fence_velocity((2.0, 1.0), at_fence, LIMITS) == pytest.approx((0.0, 1.0))
    assert fence_velocity((-2.0, 1.0), at_fence, LIMITS) == (-2.0, 1.0)


def test_inside_geofence_point():
    e, n, u = inside_geofence_point((200.0, 0.0, 50.0), LIMITS)
    assert (e, n) == pytest.approx((99.0, 0.0))
    assert u == pytest.approx(34.0)


def test_limits_are_validated():
    with pytest.raises(ValueError, match="min_height_m"):
        FailsafeLimits(min_height_m=5.0, max_height_m=1.0)
