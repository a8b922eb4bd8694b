"""Scenario plug-ins: one module per scenario, one registry line each."""

from groundstation.scenarios.base import (
    Roles,
    Scenario,
    ScenarioParams,
    WorldGeometry,
    layout_extent_m,
)
from groundstation.scenarios.registry import get_scenario, scenario_names

__all__ = [
    "Roles",
    "Scenario",
    "ScenarioParams",
    "WorldGeometry",
    "get_scenario",
    "layout_extent_m",
    "scenario_names",
]
