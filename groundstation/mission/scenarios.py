"""The scenarios mission control can fly: the planner's registry, seen as missions.

A planner scenario (``groundstation.planner.scenarios``) is a cost, its tuned
planner settings, a start layout and a world. Mission control adds what flying it
needs: distinct heights, which vehicle is the mouse, and the validation of the
flat ``{name: number}`` parameters that arrive from the REST API.
"""

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from groundstation.planner import scenarios as planner_scenarios
from groundstation.planner.mppi import PlannerConfig

_OBSTACLE_HEIGHT_M = 20.0
"""Height of the scenario's boxes in the World message (the planner's are 2D)."""


def _numeric_fields(params_type: type[Any]) -> list[str]:
    defaults = params_type()
    return [
        f.name
        for f in dataclasses.fields(params_type)
        if isinstance(getattr(defaults, f.name), (int, float))
        and not isinstance(getattr(defaults, f.name), bool)
    ]


@dataclass(frozen=True)
class MissionScenario:
    planner: planner_scenarios.Scenario
    base_height_m: float = 5.0
    """Height of the lowest vehicle; the others are stacked above it. Five metres
    keeps the lowest vehicle clear of the ground through the barometer's drift
    (about 1.6 m after a minute in the simulated world, 2.6 m stationary): from
    2 m, low vehicles touched down while their estimate said they flew."""
    height_step_m: float = 0.5
    """Vertical spacing between assigned heights (as in the paper's real flights)."""
    height_levels: int = 16
    """Heights cycle after this many vehicles, to keep large swarms low."""

    @property
    def name(self) -> str:
        return self.planner.name

    @property
    def description(self) -> str:
        return self.planner.description

    @property
    def has_mouse(self) -> bool:
        return self.planner.has_mouse

    @property
    def obstacles(self) -> tuple[tuple[float, float, float, float], ...]:
        return self.planner.obstacles

    @property
    def target_m(self) -> tuple[float, float] | None:
        return self.planner.target_m

    def planned_count(self, num_vehicles: int) -> int:
        """Vehicles the planner controls: all but the mouse."""
        return num_vehicles - 1 if self.has_mouse else num_vehicles

    def check_vehicle_count(self, num_vehicles: int) -> None:
        """Raises ValueError when the scenario cannot fly this many vehicles."""
        if self.has_mouse and num_vehicles < 2:
            raise ValueError(f"{self.name} needs at least one cat and the mouse")
        if self.name == "drunken" and num_vehicles != 1:
            raise ValueError("the drunken quadrotor flies exactly one vehicle")

    def planner_config(self, num_vehicles: int) -> PlannerConfig:
        return self.planner.config(0)

    def default_params(self, num_vehicles: int) -> Any:
        return self.planner.params(self.planned_count(num_vehicles))

    def parse_parameters(self, raw: Mapping[str, Any], num_vehicles: int) -> Any:
        """Validate ``raw`` over the scenario's defaults for this many vehicles.

        Raises:
            ValueError: unknown names, non-numeric or non-finite values, or values
                the cost's own checks reject.
        """
        defaults = self.default_params(num_vehicles)
        known = _numeric_fields(type(defaults))
        unknown = sorted(set(raw) - set(known))
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {unknown} for scenario {self.name!r}; "
                f"known: {known}"
            )
        values: dict[str, float] = {}
        for name, value in raw.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"parameter {name!r} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"parameter {name!r} must be finite")
            values[name] = float(value)
        return dataclasses.replace(defaults, **values)

    def parameter_values(self, params: Any) -> dict[str, float]:
        return {k: float(getattr(params, k)) for k in _numeric_fields(type(params))}

    def parameter_schema(self) -> dict[str, dict[str, Any]]:
        """Name → {type, default} of every numeric parameter (``GET /scenarios``)."""
        defaults = self.planner.params(10)
        return {
            name: {"type": "number", "default": float(getattr(defaults, name))}
            for name in _numeric_fields(type(defaults))
        }

    def layout_m(self, num_vehicles: int) -> npt.NDArray[np.float64]:
        """Start positions (M, 2) for the vehicles, the mouse (if any) last, at 0."""
        cats = self.planner.layout(self.planned_count(num_vehicles))
        if self.has_mouse:
            return np.vstack([cats, np.zeros((1, 2))])
        return np.asarray(cats, dtype=np.float64)

    def heights_m(self, num_vehicles: int) -> list[float]:
        """Distinct take-off heights, lowest first."""
        return [
            self.base_height_m + self.height_step_m * (i % self.height_levels)
            for i in range(num_vehicles)
        ]

    def extent_m(self, params: Any, num_vehicles: int) -> float:
        """The farthest the scenario flies from the origin by design [m].

        The largest of: the take-off layout, the cost's ring or arena distance d
        (``radius_m`` of the holding pattern and of cat and mouse), the target and
        the obstacles' corners (the drunken quadrotor).
        """
        points = [np.asarray(self.layout_m(num_vehicles), dtype=np.float64)]
        if self.target_m is not None:
            points.append(np.asarray([self.target_m], dtype=np.float64))
        for x0, x1, y0, y1 in self.obstacles:
            points.append(np.asarray([[x0, y0], [x0, y1], [x1, y0], [x1, y1]]))
        corners = np.vstack(points)
        extent = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
        return max(extent, float(getattr(params, "radius_m", 0.0)))

    def obstacle_boxes_m(
        self,
    ) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
        """The world's boxes as (min ENU, max ENU) corners [m]."""
        return [
            ((x0, y0, 0.0), (x1, y1, _OBSTACLE_HEIGHT_M))
            for x0, x1, y0, y1 in self.obstacles
        ]


def get_scenario(name: str) -> MissionScenario:
    """The mission scenario called ``name``.

    Raises:
        KeyError: no such scenario (the message lists the known ones).
    """
    return MissionScenario(planner_scenarios.get_scenario(name))


def scenario_names() -> list[str]:
    return planner_scenarios.scenario_names()
