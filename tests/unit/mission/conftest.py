"""Mission control on a manual clock over the in-memory bus, three vehicles."""

import dataclasses

import pytest

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import MissionControl, MissionTimeouts
from groundstation.mission.planning import InlineExecutor
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from tests.unit.mission.fakes import FakeBus


def tiny_planner(config: PlannerConfig, num_vehicles: int, cost) -> PathIntegralPlanner:
    """The scenario's planner at 64 samples and 5 steps (fast, same code)."""
    return PathIntegralPlanner(
        dataclasses.replace(config, num_samples=64, horizon_steps=5),
        num_vehicles,
        cost=cost,
    )


def make_control(bus: FakeBus, **kwargs) -> MissionControl:
    """Mission control whose planner rebuilds and commands run at once."""
    kwargs.setdefault("planner_factory", tiny_planner)
    kwargs.setdefault("timeouts", MissionTimeouts(takeoff_s=5.0))
    kwargs.setdefault("planner_executor", InlineExecutor())
    return MissionControl(bus, 1.0 / 15.0, **kwargs)


@pytest.fixture
def mission_setup():
    """(clock, bus, control) with uav-01..03 landed on the fake bus."""
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02", "uav-03"], clock)
    control = make_control(bus)
    yield clock, bus, control
    control.close()
