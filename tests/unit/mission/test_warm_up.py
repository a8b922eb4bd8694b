"""Every scenario's planner is compiled before the first mission."""

from typing import Any, cast

import pytest

from groundstation.cli import main
from groundstation.mission.planning import warm_up_planners
from groundstation.planner.costs import CostParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios import get_scenario, scenario_names


class _Planner:
    def __init__(self, calls: list[tuple[int, int]], vehicles: int) -> None:
        self._calls = calls
        self._vehicles = vehicles

    def warm_up(self) -> None:
        self._calls.append((self._vehicles, len(self._calls)))


def test_each_scenario_plans_once_at_a_count_it_allows() -> None:
    built: list[tuple[PlannerConfig, int, CostParams]] = []
    warmed: list[tuple[int, int]] = []

    def factory(config: PlannerConfig, m: int, cost: CostParams) -> Any:
        built.append((config, m, cost))
        return cast(PathIntegralPlanner, _Planner(warmed, m))

    warm_up_planners(factory)
    names = scenario_names()
    assert len(built) == len(warmed) == len(names)
    for name, (_, m, _) in zip(names, built, strict=True):
        scenario = get_scenario(name)
        count = max(scenario.min_vehicles, min(3, scenario.max_vehicles or 3))
        assert m == scenario.planned_count(count), name


def test_groundstation_compile_reports_both_modes(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["compile"]) == 0
    out = capsys.readouterr().out
    assert "exact mode" in out
    assert "swarm mode" in out
