"""Mission lifecycle on a manual clock against an in-memory bus and the real planner."""

import time
from types import SimpleNamespace

import numpy as np
import pytest

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import (
    MissionControl,
    MissionError,
)
from groundstation.planner.costs import CostParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.protocol import (
    CommandKind,
    MissionPhase,
    MissionState,
    Plan,
    Setpoint,
)
from tests.unit.mission.conftest import make_control, tiny_planner
from tests.unit.mission.fakes import FakeBus

PERIOD_S = 1.0 / 15.0
small_planner = tiny_planner


def wait_commands(
    control: MissionControl, clock: ManualClock, bus: FakeBus, ticks: int = 5
) -> None:
    """Let the command pool finish, ticking the loop meanwhile."""
    for _ in range(ticks):
        time.sleep(0.02)
        clock.advance(PERIOD_S)
        control.tick(clock.now_s())


@pytest.fixture
def setup():
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02", "uav-03"], clock)
    control = make_control(bus)
    yield clock, bus, control
    control.close()


def test_full_lifecycle_takes_off_runs_and_lands(setup):
    clock, bus, control = setup
    mission = control.start("holding", {}, None, clock.now_s())
    assert mission.phase == MissionPhase.PREFLIGHT
    heights = sorted(mission.heights_m.values())
    assert len(set(heights)) == 3, "each vehicle gets its own height"

    wait_commands(control, clock, bus)
    takeoffs = [c for c in bus.commands if c.kind == CommandKind.TAKEOFF]
    assert sorted(c.vehicle_id for c in takeoffs) == mission.vehicles
    assert control.current().phase == MissionPhase.RUNNING

    report = control.tick(clock.now_s())
    assert report is not None
    assert report.vehicles == 3
    setpoints = bus.keys_published("swarm/v1/vehicle/")
    assert {s.vehicle_id for s in setpoints if isinstance(s, Setpoint)} == set(
        mission.vehicles
    )
    for s in setpoints:
        assert s.height_m == mission.heights_m[s.vehicle_id]
        assert s.mission_id == mission.mission_id
    assert any(isinstance(m, Plan) for m in bus.keys_published("swarm/v1/planner/plan"))

    control.stop(clock.now_s())
    wait_commands(control, clock, bus)
    assert control.current() is None
    assert control.last().phase == MissionPhase.DONE
    assert [c.phase for c in control.last().history] == [
        MissionPhase.PREFLIGHT,
        MissionPhase.TAKEOFF,
        MissionPhase.RUNNING,
        MissionPhase.LANDING,
        MissionPhase.DONE,
    ]
    assert all(c.kind != CommandKind.TAKEOFF for c in bus.commands[3:])
    phases = [
        m.phase
        for m in bus.keys_published("swarm/v1/mission")
        if isinstance(m, MissionState)
    ]
    assert phases[0] == MissionPhase.PREFLIGHT
    assert phases[-1] == MissionPhase.DONE
    summary = control.summaries[mission.mission_id]
    assert summary["phase"] == "done"
    assert summary["samples"] >= 1


def test_second_start_conflicts_and_bad_input_is_rejected(setup):
    clock, _bus, control = setup
    with pytest.raises(KeyError, match="unknown scenario"):
        control.start("nope", {}, None, clock.now_s())
    with pytest.raises(ValueError, match="unknown parameter 'bogus'"):
        control.start("holding", {"bogus": 1.0}, None, clock.now_s())
    with pytest.raises(ValueError, match="finite"):
        control.start("holding", {"radius_m": float("nan")}, None, clock.now_s())
    with pytest.raises(ValueError, match="not alive"):
        control.start("holding", {}, ["uav-09"], clock.now_s())
    control.start("holding", {"radius_m": 8.0}, ["uav-01"], clock.now_s())
    with pytest.raises(MissionError, match="stop it first"):
        control.start("holding", {}, None, clock.now_s())


def test_stop_without_mission_is_an_error(setup):
    clock, _bus, control = setup
    with pytest.raises(MissionError):
        control.stop(clock.now_s())


def test_takeoff_timeout_aborts_and_lands_everyone(setup):
    clock, bus, control = setup
    bus.refuse.add("uav-02")
    control.start("holding", {}, None, clock.now_s())
    wait_commands(control, clock, bus)
    clock.advance(6.0)
    control.tick(clock.now_s())
    mission = control.current()
    assert mission is not None
    assert mission.phase == MissionPhase.LANDING
    assert "uav-02" in mission.reason
    wait_commands(control, clock, bus)
    lands = {c.vehicle_id for c in bus.commands if c.kind == CommandKind.LAND}
    assert lands == {"uav-01", "uav-02", "uav-03"}
    assert control.current() is None
    assert control.last().phase == MissionPhase.ABORTED
    assert "uav-02" in control.last().reason


def test_vehicle_dropping_out_is_replanned_without_it(setup):
    clock, bus, control = setup
    control.start("holding", {}, None, clock.now_s())
    wait_commands(control, clock, bus)
    assert control.tick(clock.now_s()).vehicles == 3
    bus.alive.remove("uav-03")
    assert control.tick(clock.now_s()).vehicles == 2


def test_parameter_update_applies_to_the_running_mission(setup):
    clock, bus, control = setup
    control.start("holding", {}, None, clock.now_s())
    wait_commands(control, clock, bus)
    control.update_parameters({"radius_m": 9.0})
    assert control.current().params.radius_m == 9.0
    assert control.tick(clock.now_s()) is not None
    assert control._slot.active.planner.cost.radius_m == 9.0
    with pytest.raises(ValueError, match="unknown parameter"):
        control.update_parameters({"nope": 1.0})


class RunawayPlanner:
    """A planner that asks for 10 m/s east: mission control must cut it."""

    def __init__(self, num_vehicles: int) -> None:
        self.m = num_vehicles
        self.config = SimpleNamespace(num_samples=1)

    def set_cost(self, cost) -> None:
        pass

    def plan(self, positions, velocities, num_samples=None):
        return SimpleNamespace(
            velocity_command_mps=np.tile([10.0, 0.0], (self.m, 1)),
            mean_path_m=np.zeros((self.m, 3, 2)),
            ess=1.0,
            state_cost=0.0,
            num_samples=1,
            horizon_steps=2,
            withheld_rows=(),
        )


def test_commands_beyond_the_agents_limit_are_cut_keeping_direction():
    clock = ManualClock(0.0)
    bus = FakeBus(["uav-01", "uav-02"], clock)
    control = make_control(
        bus,
        planner_factory=lambda config, m, cost: RunawayPlanner(m),
        max_command_speed_mps=4.0,
    )
    try:
        control.start("holding", {}, None, clock.now_s())
        wait_commands(control, clock, bus)
        control.tick(clock.now_s())
        setpoints = [
            m
            for m in bus.keys_published("swarm/v1/vehicle/")
            if isinstance(m, Setpoint)
        ]
        assert setpoints
        for s in setpoints:
            assert s.velocity_mps == pytest.approx((4.0, 0.0))
        assert control.commands_clamped >= 2
    finally:
        control.close()


class HalfPlanner(RunawayPlanner):
    """Plans only the first vehicle: the second's command is NaN, withheld on
    purpose (a planner shard that did not answer) or not (a planner fault)."""

    def __init__(self, num_vehicles: int, withheld: bool) -> None:
        super().__init__(num_vehicles)
        self.withheld = withheld

    def plan(self, positions, velocities, num_samples=None):
        out = super().plan(positions, velocities, num_samples)
        out.velocity_command_mps[:] = [1.0, 0.0]
        out.velocity_command_mps[1:] = np.nan
        out.withheld_rows = (1,) if self.withheld else ()
        return out


@pytest.mark.parametrize("withheld", [True, False])
def test_a_withheld_command_sends_nothing_and_is_no_planner_fault(withheld, caplog):
    clock = ManualClock(0.0)
    bus = FakeBus(["uav-01", "uav-02"], clock)
    control = make_control(
        bus, planner_factory=lambda config, m, cost: HalfPlanner(m, withheld)
    )
    try:
        control.start("holding", {}, None, clock.now_s())
        wait_commands(control, clock, bus)
        control.tick(clock.now_s())
        sent = {
            m.vehicle_id
            for m in bus.keys_published("swarm/v1/vehicle/")
            if isinstance(m, Setpoint)
        }
        assert sent == {"uav-01"}
        faults = [r for r in caplog.records if "non-finite command" in r.message]
        assert bool(faults) is not withheld
    finally:
        control.close()


def test_cat_and_mouse_flies_the_mouse_by_the_flee_law(setup):
    clock, bus, control = setup
    mission = control.start("cat_mouse", {"vmax_mouse_mps": 2.0}, None, clock.now_s())
    assert mission.scripted == ("uav-03",)
    assert mission.planned == ("uav-01", "uav-02")
    wait_commands(control, clock, bus)
    report = control.tick(clock.now_s())
    assert report is not None
    assert report.vehicles == 2
    mouse = [
        m
        for m in bus.keys_published("swarm/v1/vehicle/uav-03/setpoint")
        if isinstance(m, Setpoint)
    ]
    assert mouse, "the mouse gets setpoints"
    # cats at (0,0) and (3,0), mouse at (6,0): it flees east at its top speed
    assert mouse[-1].velocity_mps == pytest.approx((2.0, 0.0))
    worlds = [m for m in bus.keys_published("swarm/v1/world")]
    assert worlds[-1].mouse_id == "uav-03"


def test_drunken_quadrotor_world_and_vehicle_count(setup):
    clock, bus, control = setup
    with pytest.raises(ValueError, match="exactly 1 vehicle"):
        control.start("drunken", {}, None, clock.now_s())
    control.start("drunken", {"target_weight": 2.0}, ["uav-01"], clock.now_s())
    world = [m for m in bus.keys_published("swarm/v1/world")][-1]
    assert world.target_m == (20.0, 0.0)
    assert len(world.obstacles) == 2
    assert world.obstacles[0].min_m[:2] == (8.0, -4.0)


def test_planner_factory_modes():
    from groundstation.mission.control import planner_factory_for
    from groundstation.scenarios import get_scenario

    scenario = get_scenario("holding")
    planner = planner_factory_for("swarm")(
        scenario.planner_config(0), 3, scenario.cost(scenario.default_params(3), 3)
    )
    assert planner.config.mode == "swarm"
    with pytest.raises(ValueError, match="planner mode"):
        planner_factory_for("fast")  # type: ignore[arg-type]


def test_each_mission_plans_with_its_own_seed() -> None:
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02", "uav-03"], clock)
    seeds: list[int] = []

    def factory(
        config: PlannerConfig, num_vehicles: int, cost: CostParams
    ) -> PathIntegralPlanner:
        seeds.append(config.seed)
        return tiny_planner(config, num_vehicles, cost)

    control = make_control(bus, planner_factory=factory, seed=7)
    try:
        for expected in (7, 8):
            mission = control.start("holding", {}, None, clock.now_s())
            wait_commands(control, clock, bus)
            assert mission.seed == expected
            assert set(seeds) == {expected}, "every planner of the mission"
            seeds.clear()
            control.stop(clock.now_s())
            wait_commands(control, clock, bus)
            assert control.current() is None
    finally:
        control.close()
