"""Mission control on a manual clock over the in-memory bus, three vehicles."""

import pytest

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import MissionControl, MissionTimeouts
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from tests.unit.mission.fakes import FakeBus


def tiny_planner(scenario, params, num_vehicles: int) -> PathIntegralPlanner:
    return PathIntegralPlanner(
        PlannerConfig(num_samples=64, horizon_steps=5), num_vehicles, cost=params
    )


@pytest.fixture
def mission_setup():
    """(clock, bus, control) with uav-01..03 landed on the fake bus."""
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02", "uav-03"], clock)
    control = MissionControl(
        bus,
        1.0 / 15.0,
        planner_factory=tiny_planner,
        timeouts=MissionTimeouts(takeoff_s=5.0),
    )
    yield clock, bus, control
    control.close()
