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


def test_the_warm_up_loads_the_neighbour_kernels_of_a_planner_shard() -> None:
    """In a fresh process (as a shard or ``make compile`` starts), the warm-up
    compiles the kernels a shard's first tick calls: without them a clean clone's
    shards compiled on their first ticks, missed three deadlines and were left
    out of the mission's start."""
    import subprocess
    import sys

    script = (
        "from groundstation.mission.planning import planner_factory_for, "
        "warm_up_planners\n"
        "from groundstation.planner import kernels\n"
        "for mode in ('exact', 'swarm'):\n"
        "    warm_up_planners(planner_factory_for(mode))\n"
        "print(len(kernels.ghost_pairs_within.signatures), "
        "len(kernels.add_far_field_of_ghosts.signatures))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    pairs, far = (int(x) for x in out.stdout.split())
    assert pairs >= 1
    assert far >= 1
