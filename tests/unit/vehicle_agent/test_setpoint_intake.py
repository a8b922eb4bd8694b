"""SetpointIntake: what it takes, what it refuses and counts, and freshness."""

import msgspec
import pytest

from tests.unit.vehicle_agent.agent_fakes import FakeLink, setpoint
from vehicle_agent.clock import ManualClock
from vehicle_agent.safety import FailsafeLimits
from vehicle_agent.setpoint_intake import DEFAULT_TTL_S, SetpointIntake


def make(limits: FailsafeLimits | None = None):
    clock = ManualClock(start_s=10.0)
    link = FakeLink(clock)
    intake = SetpointIntake(
        "uav-01",
        link,
        clock,
        limits or FailsafeLimits(),
        rejection_event_interval_s=1.0,
    )
    return clock, link, intake


def test_a_valid_current_setpoint_is_taken_once():
    clock, link, intake = make()
    assert intake.setpoint is None
    assert intake.ttl_s == DEFAULT_TTL_S
    link.offer(setpoint(ttl_s=0.8))
    assert intake.poll(clock.monotonic_s()) is None
    assert intake.received == 1
    assert intake.setpoint is not None
    assert intake.ttl_s == 0.8
    intake.poll(clock.monotonic_s())  # the same entry again: not counted again
    assert intake.received == 1
    assert intake.arrival_since_s(0.0) == 10.0


def test_a_setpoint_outside_the_limits_is_rejected_and_reported_once_a_second():
    clock, link, intake = make()
    link.offer(setpoint(velocity_mps=(6.0, 0.0)))
    detail = intake.poll(clock.monotonic_s())
    assert detail == "speed 6.00 m/s > 5.0 m/s (1 rejected so far)"
    link.offer(setpoint(height_m=50.0))
    clock.advance(0.5)
    assert intake.poll(clock.monotonic_s()) is None  # counted, not reported
    link.decode_rejections = 3
    link.offer(setpoint(vehicle_id="uav-02"))
    clock.advance(0.5)
    detail = intake.poll(clock.monotonic_s())
    assert detail is not None
    assert detail.endswith("(6 rejected so far)")
    assert intake.rejected == 3 + 3
    assert intake.not_current == 0
    assert intake.received == 0
    assert intake.setpoint is None


def test_a_stale_or_replayed_setpoint_is_not_current():
    clock, link, intake = make()
    link.offer_as_is(
        msgspec.structs.replace(setpoint(seq=1), stamp_s=clock.wall_s() - 3.0)
    )
    detail = intake.poll(clock.monotonic_s())
    assert detail is not None
    assert detail.startswith("not current: stamp -3.0 s from the agent's clock")
    link.offer_as_is(msgspec.structs.replace(setpoint(seq=5), stamp_s=clock.wall_s()))
    assert intake.poll(clock.monotonic_s()) is None
    link.offer_as_is(msgspec.structs.replace(setpoint(seq=5), stamp_s=clock.wall_s()))
    clock.advance(2.0)
    assert intake.poll(clock.monotonic_s()) is not None  # the same sequence again
    assert (intake.received, intake.rejected, intake.not_current) == (1, 2, 2)


def test_the_arrival_is_never_later_than_the_tick_that_took_it():
    _, link, intake = make()
    link.offer(setpoint())
    intake.poll(9.5)  # a tick stamped before the link's arrival time
    assert intake.arrival_since_s(0.0) == 9.5


def test_freshness_counts_only_since_flying_within_the_capped_ttl():
    clock, link, intake = make(FailsafeLimits(max_setpoint_ttl_s=1.0))
    link.offer(setpoint(ttl_s=5.0))
    intake.poll(clock.monotonic_s())
    assert intake.is_fresh(10.9, flying_since_s=0.0)
    assert not intake.is_fresh(11.1, flying_since_s=0.0)  # capped at 1 s, not 5 s
    assert intake.arrival_since_s(10.5) is None  # arrived before the flight began
    assert not intake.is_fresh(10.6, flying_since_s=10.5)


@pytest.mark.parametrize("ttl_s", [0.2, 0.5])
def test_a_setpoint_is_fresh_for_its_own_ttl(ttl_s):
    clock, link, intake = make()
    link.offer(setpoint(ttl_s=ttl_s))
    intake.poll(clock.monotonic_s())
    assert intake.is_fresh(10.0 + ttl_s, flying_since_s=0.0)
    assert not intake.is_fresh(10.0 + ttl_s + 0.01, flying_since_s=0.0)
