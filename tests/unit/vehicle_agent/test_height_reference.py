"""HeightReference: the ramp's rate limits per mode, its braking, the take-off lead
and the landing descent."""

import itertools
import math

import pytest

from groundstation.protocol import FlightMode
from vehicle_agent.agent import AgentConfig
from vehicle_agent.height_reference import LANDING_GOAL_M, HeightReference

DT = 0.02


def make() -> HeightReference:
    """The reference with the agent's default configuration."""
    config = AgentConfig()
    return HeightReference(
        takeoff_climb_mps=config.takeoff_climb_mps,
        landing_descent_mps=config.landing_descent_mps,
        max_climb_mps=config.max_climb_mps,
        decel_mps2=config.height_ref_decel_mps2,
        takeoff_lead_m=config.takeoff_lead_m,
    )


@pytest.mark.parametrize(
    ("mode", "rate_mps"),
    [
        (FlightMode.TAKEOFF, 1.0),  # takeoff_climb_mps
        (FlightMode.HOVER, 1.5),  # max_climb_mps
        (FlightMode.TRACKING, 1.5),
        (FlightMode.HOLD, 1.5),
    ],
)
def test_far_from_its_goal_the_reference_climbs_at_the_modes_limit(mode, rate_mps):
    height = make()
    height.set_goal(10.0)
    rate = height.step(mode, measured_height_m=0.0, dt_s=DT)
    assert rate == pytest.approx(rate_mps)
    assert height.ref_m == pytest.approx(rate_mps * DT)
    assert not height.ramp_done


def test_near_its_goal_the_reference_brakes_at_the_deceleration():
    height = make()
    height.reset_to(2.9)
    height.set_goal(3.0)
    rate = height.step(FlightMode.HOVER, measured_height_m=2.9, dt_s=DT)
    # sqrt(2 * 0.5 m/s² * 0.1 m) = 0.316 m/s, below the 1.5 m/s limit
    assert rate == pytest.approx(math.sqrt(2.0 * 0.5 * 0.1))


def test_the_ramp_arrives_exactly_without_overshoot():
    height = make()
    height.set_goal(3.0)
    refs = []
    for _ in range(round(10.0 / DT)):
        height.step(FlightMode.HOVER, measured_height_m=height.ref_m, dt_s=DT)
        refs.append(height.ref_m)
        if height.ramp_done:
            break
    assert height.ramp_done
    assert height.ref_m == 3.0
    assert max(refs) <= 3.0
    assert all(b >= a for a, b in itertools.pairwise(refs))
    # 1.5 m/s cruise, then the braking tail at 0.5 m/s²: about 3.5 s in all
    assert 3.0 <= len(refs) * DT <= 4.0


def test_a_take_off_ramp_never_leads_the_vehicle_by_more_than_the_lead():
    height = make()
    height.set_goal(3.0)
    for _ in range(100):
        height.step(FlightMode.TAKEOFF, measured_height_m=0.0, dt_s=DT)
    assert height.ref_m == pytest.approx(0.3)  # takeoff_lead_m
    rate = height.step(FlightMode.TAKEOFF, measured_height_m=0.0, dt_s=DT)
    assert rate == pytest.approx(0.0)
    rate = height.step(FlightMode.TAKEOFF, measured_height_m=0.1, dt_s=DT)
    # the lead now allows 0.4 m; the climb limit allows 0.02 m this tick
    assert height.ref_m == pytest.approx(0.32)
    assert rate == pytest.approx(1.0)


def test_a_landing_descends_at_its_rate_into_the_ground_and_stops_below_it():
    height = make()
    height.reset_to(5.0)
    height.set_goal(5.0)
    height.begin_descent(2.0)  # the vehicle is lower than the reference
    assert height.ref_m == 2.0
    assert height.goal_m == LANDING_GOAL_M
    assert height.target_height_m == 0.0
    rate = height.step(FlightMode.LANDING, measured_height_m=2.0, dt_s=DT)
    assert rate == pytest.approx(-0.7)  # landing_descent_mps
    for _ in range(round(10.0 / DT)):
        height.step(FlightMode.LANDING, measured_height_m=0.0, dt_s=DT)
    assert height.ref_m == LANDING_GOAL_M
    assert height.reached_ground(0.05)


def test_a_descent_never_raises_the_reference():
    height = make()
    height.reset_to(1.0)
    height.begin_descent(2.0)
    assert height.ref_m == 1.0


def test_a_zero_tick_moves_nothing():
    height = make()
    height.set_goal(3.0)
    assert height.step(FlightMode.HOVER, measured_height_m=0.0, dt_s=0.0) == 0.0
    assert height.ref_m == 0.0


def test_the_published_target_is_the_goal_never_below_the_ground():
    height = make()
    height.set_goal(4.0)
    assert height.target_height_m == 4.0
    height.set_goal(-1.0)
    assert height.target_height_m == 0.0
