"""The scenarios mission control can fly, registered by name.

A mission scenario ties a planner cost (a frozen parameter dataclass with the
paper's defaults) to the planner configuration it was tuned for and the heights and
geometry the mission needs. Parameters arrive from the REST API as a flat
``{name: number}`` mapping and are validated here, once, into the dataclass.
"""

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PlannerConfig
from groundstation.planner.scenarios import holding_pattern_config


@dataclass(frozen=True)
class MissionScenario:
    name: str
    description: str
    params_type: type[Any]
    planner_config: Callable[[int], PlannerConfig]
    """Planner configuration for a given number of vehicles."""
    base_height_m: float = 2.0
    """Height of the lowest vehicle; the others are stacked above it."""
    height_step_m: float = 0.5
    """Vertical spacing between assigned heights (as in the paper's real flights)."""
    height_levels: int = 16
    """Heights cycle after this many vehicles, to keep large swarms low."""

    def parse_parameters(self, raw: Mapping[str, Any]) -> Any:
        """Validate ``raw`` into ``params_type``; missing fields keep defaults.

        Raises:
            ValueError: unknown names, non-numeric or non-finite values, or values
                the dataclass rejects.
        """
        fields = {f.name: f for f in dataclasses.fields(self.params_type)}
        unknown = sorted(set(raw) - set(fields))
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {unknown} for scenario {self.name!r}; "
                f"known: {sorted(fields)}"
            )
        values: dict[str, float] = {}
        for name, value in raw.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"parameter {name!r} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"parameter {name!r} must be finite")
            values[name] = float(value)
        return self.params_type(**values)

    def parameter_schema(self) -> dict[str, dict[str, Any]]:
        """Name → {default, doc} for every parameter (for ``GET /scenarios``)."""
        defaults = self.params_type()
        return {
            f.name: {"type": "number", "default": getattr(defaults, f.name)}
            for f in dataclasses.fields(self.params_type)
        }

    def heights_m(self, num_vehicles: int) -> list[float]:
        """Distinct take-off heights, lowest first."""
        return [
            self.base_height_m + self.height_step_m * (i % self.height_levels)
            for i in range(num_vehicles)
        ]


def _holding_config(num_vehicles: int) -> PlannerConfig:
    return holding_pattern_config()


SCENARIOS: dict[str, MissionScenario] = {
    "holding": MissionScenario(
        name="holding",
        description=(
            "Holding pattern: the vehicles settle into an equidistant circular "
            "formation around the origin without colliding."
        ),
        params_type=HoldingPatternParams,
        planner_config=_holding_config,
    ),
}


def get_scenario(name: str) -> MissionScenario:
    """The registered scenario called ``name``.

    Raises:
        KeyError: no such scenario (the message lists the known ones).
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(
            f"unknown scenario {name!r}; known: {sorted(SCENARIOS)}"
        ) from None
