"""FleetView: latest state per vehicle, bounded trails, versions, pruning."""

import pytest

from groundstation.protocol import (
    FlightMode,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    PlannerStats,
    VehicleState,
)
from web.fleet_view import FleetView


class ManualClock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def state(vehicle_id: str, seq: int, east_m: float = 0.0, stamp_s: float = 1.0e9):
    return VehicleState(
        vehicle_id=vehicle_id,
        seq=seq,
        stamp_s=stamp_s + seq * 0.02,
        position_m=(east_m, 0.0, 2.0),
        velocity_mps=(1.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=True,
        mode=FlightMode.TRACKING,
    )


def stats(tick: int) -> PlannerStats:
    return PlannerStats(
        seq=tick,
        stamp_s=1.0e9,
        tick=tick,
        mission_id="m-1",
        scenario="holding",
        vehicles=3,
        replan_ms=2.5,
        tick_interval_ms=66.7,
        ess=120.0,
        state_cost=4.2,
        num_samples=10_000,
        horizon_steps=15,
        deadline_misses=0,
        jitter_ms=0.3,
    )


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


def test_keeps_the_latest_state_per_vehicle(clock: ManualClock) -> None:
    fleet = FleetView(clock=clock)
    fleet.update_state(state("uav-01", 1, east_m=1.0))
    fleet.update_state(state("uav-02", 1, east_m=5.0))
    fleet.update_state(state("uav-01", 2, east_m=2.0))

    snapshot = fleet.snapshot()

    assert list(snapshot.vehicles) == ["uav-01", "uav-02"]
    assert snapshot.vehicles["uav-01"].state.position_m[0] == 2.0
    assert snapshot.vehicles["uav-02"].state.position_m[0] == 5.0


def test_an_older_sample_does_not_replace_a_newer_one(clock: ManualClock) -> None:
    fleet = FleetView(clock=clock)
    fleet.update_state(state("uav-01", 5, east_m=5.0))
    fleet.update_state(state("uav-01", 4, east_m=4.0))

    assert fleet.snapshot().vehicles["uav-01"].state.seq == 5


def test_a_restarted_agent_is_accepted(clock: ManualClock) -> None:
    fleet = FleetView(clock=clock)
    fleet.update_state(state("uav-01", 500))
    fleet.update_state(state("uav-01", 0, stamp_s=2.0e9))

    assert fleet.snapshot().vehicles["uav-01"].state.seq == 0


def test_trail_is_bounded_and_sampled_at_its_period(clock: ManualClock) -> None:
    fleet = FleetView(trail_length=5, trail_period_s=0.2, clock=clock)
    for seq in range(50):  # 1 s at 50 Hz: 5 trail points due, 5 kept
        fleet.update_state(state("uav-01", seq, east_m=float(seq)))
        clock.now_s += 0.02
    for seq in range(50, 100):  # another second
        fleet.update_state(state("uav-01", seq, east_m=float(seq)))
        clock.now_s += 0.02

    view = fleet.snapshot().vehicles["uav-01"]

    assert len(view.trail_m) == 5
    easts = [point[0] for point in view.trail_m]
    assert easts == sorted(easts)
    assert easts[-1] >= 90.0  # the newest points are the ones kept


def test_versions_grow_only_on_change(clock: ManualClock) -> None:
    fleet = FleetView(trail_period_s=1.0, clock=clock)
    fleet.update_state(state("uav-01", 1))
    first = fleet.snapshot().vehicles["uav-01"]
    assert fleet.snapshot().vehicles["uav-01"].state_version == first.state_version

    clock.now_s += 0.1
    fleet.update_state(state("uav-01", 2))
    second = fleet.snapshot().vehicles["uav-01"]

    assert second.state_version > first.state_version
    assert second.trail_version == first.trail_version  # within the trail period


def test_prune_forgets_silent_vehicles(clock: ManualClock) -> None:
    fleet = FleetView(clock=clock)
    fleet.update_state(state("uav-01", 1))
    clock.now_s += 8.0
    fleet.update_state(state("uav-02", 1))
    clock.now_s += 3.0

    assert fleet.prune(10.0) == ["uav-01"]
    snapshot = fleet.snapshot()
    assert list(snapshot.vehicles) == ["uav-02"]
    assert snapshot.age_s("uav-02") == pytest.approx(3.0)


def test_stats_plan_and_mission_are_kept_with_versions(clock: ManualClock) -> None:
    fleet = FleetView(clock=clock)
    assert fleet.snapshot().stats is None

    fleet.update_stats(stats(1))
    fleet.update_plan(
        Plan(
            seq=1,
            stamp_s=1.0e9,
            tick=1,
            mission_id="m-1",
            dt_s=0.066,
            paths=[PlannedPath(vehicle_id="uav-01", positions_m=[(0, 0)], height_m=2)],
        )
    )
    fleet.update_mission(
        MissionState(
            seq=1,
            stamp_s=1.0e9,
            mission_id="m-1",
            scenario="holding",
            phase=MissionPhase.RUNNING,
            parameters={"radius_m": 7.0},
            vehicles=["uav-01"],
        )
    )
    first = fleet.snapshot()
    fleet.update_stats(stats(2))
    second = fleet.snapshot()

    assert first.stats is not None
    assert second.stats is not None
    assert second.stats.message.tick == 2
    assert second.stats.version > first.stats.version
    assert second.plan == first.plan
    assert second.mission is not None
    assert second.mission.message.parameters["radius_m"] == 7.0


def test_rejects_a_trail_too_short() -> None:
    with pytest.raises(ValueError, match="trail_length"):
        FleetView(trail_length=1)
