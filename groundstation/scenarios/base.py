"""The scenario plug-in type: everything mission control needs to fly one scenario.

A scenario is one module of this package with one subclass of ``Scenario`` and one
line in ``registry.py``. It owns its parameters (a pydantic model, whose JSON schema
the REST API serves and whose validation is the only check), its state cost (the
planner's packed cost), its tuned planner settings, its world (obstacles, target,
how far it flies), its vehicles' roles (a vehicle flown by a law of the scenario
rather than by the planner, such as the fleeing mouse) and the metrics its report
is judged by. Mission control dispatches on none of their names.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, ValidationError

from groundstation.planner.costs import Box, CostParams
from groundstation.planner.mppi import PlannerConfig

FloatArray = npt.NDArray[np.float64]


class ScenarioParams(BaseModel):
    """Base of every scenario's parameters: immutable, unknown names refused."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


P = TypeVar("P", bound=ScenarioParams)


@dataclass(frozen=True)
class WorldGeometry:
    """What the scenario puts in the world, for the World message and the fence."""

    obstacles: tuple[Box, ...] = ()
    """Boxes (x_min, x_max, y_min, y_max) [m] that the vehicles must not enter."""
    target_m: tuple[float, float] | None = None
    """The goal (east, north) [m], if the scenario has one."""
    extent_m: float = 0.0
    """The farthest the scenario flies from the origin by design [m]."""


@dataclass(frozen=True)
class Roles:
    """Which mission vehicles the planner flies and which a scenario law flies."""

    planned: tuple[str, ...]
    scripted: tuple[str, ...] = ()
    """Flown by ``Scenario.scripted_velocities_mps`` (the mouse), last in the
    mission's vehicle order."""


class Scenario(ABC, Generic[P]):
    """One scenario. Subclasses set the class variables and the abstract methods."""

    name: ClassVar[str]
    """Registry key, as in ``groundstation demo --scenario NAME``."""
    description: ClassVar[str]
    params_type: ClassVar[type[ScenarioParams]]
    min_vehicles: ClassVar[int] = 1
    max_vehicles: ClassVar[int | None] = None
    base_height_m: ClassVar[float] = 5.0
    """Height of the lowest vehicle; the others are stacked above it. Five metres
    keeps the lowest vehicle clear of the ground through the barometer's drift
    (about 1.6 m after a minute in the simulated world, 2.6 m stationary)."""
    height_step_m: ClassVar[float] = 0.5
    """Vertical spacing between assigned heights (as in the paper's real flights)."""
    height_levels: ClassVar[int] = 16
    """Heights cycle after this many vehicles, to keep large swarms low."""

    # -- parameters ---------------------------------------------------------

    def default_params(self, num_vehicles: int) -> P:
        """The parameters for ``num_vehicles`` mission vehicles (paper defaults);
        by default the model's own defaults, whatever the count."""
        return self.params_type()  # type: ignore[return-value]

    def parameters_schema(self) -> dict[str, Any]:
        """The JSON schema of the parameters (``GET /api/v1/scenarios``)."""
        return self.params_type.model_json_schema()

    def parse_parameters(
        self, raw: Mapping[str, Any], num_vehicles: int, base: P | None = None
    ) -> P:
        """``raw`` over ``base`` (default: the defaults for this many vehicles).

        Raises:
            ValueError: unknown names, wrong types, values out of range; the
                message names each field.
        """
        start = base if base is not None else self.default_params(num_vehicles)
        merged = {**start.model_dump(), **dict(raw)}
        try:
            return self.params_type.model_validate(merged)  # type: ignore[return-value]
        except ValidationError as exc:
            raise ValueError(_validation_text(self.name, exc)) from None

    def parameter_values(self, params: P) -> dict[str, Any]:
        """The parameters as JSON values (MissionState, the REST API)."""
        return params.model_dump(mode="json")

    # -- vehicles -----------------------------------------------------------

    def check_vehicle_count(self, num_vehicles: int) -> None:
        """Raises ValueError when the scenario cannot fly this many vehicles."""
        low, high = self.min_vehicles, self.max_vehicles
        if num_vehicles < low or (high is not None and num_vehicles > high):
            wanted = (
                f"exactly {low}"
                if high == low
                else f"at least {low}"
                if high is None
                else f"{low} to {high}"
            )
            raise ValueError(
                f"{self.name} flies {wanted} vehicle(s), not {num_vehicles}"
            )

    def roles(self, vehicles: list[str]) -> Roles:
        """Default: the planner flies every vehicle."""
        return Roles(planned=tuple(vehicles))

    def planned_count(self, num_vehicles: int) -> int:
        """How many of ``num_vehicles`` the planner flies."""
        ids = [str(i) for i in range(num_vehicles)]
        return len(self.roles(ids).planned)

    @abstractmethod
    def layout_m(self, num_vehicles: int) -> FloatArray:
        """Start positions (M, 2) [m], in the mission's vehicle order (scripted
        vehicles last)."""

    def heights_m(self, num_vehicles: int) -> list[float]:
        """Distinct take-off heights, lowest first."""
        return [
            self.base_height_m + self.height_step_m * (i % self.height_levels)
            for i in range(num_vehicles)
        ]

    # -- planning -----------------------------------------------------------

    @abstractmethod
    def planner_config(self, seed: int) -> PlannerConfig:
        """The planner settings tuned for this scenario."""

    @abstractmethod
    def cost(
        self, params: P, num_planned: int, positions_m: FloatArray | None = None
    ) -> CostParams:
        """The planner's state cost for ``num_planned`` vehicles.

        positions_m: (num_planned, 2) where they are now, for scenarios that
        assign places by position (formation slots); None: from ``layout_m``.
        """

    def world_state(
        self, params: P, scripted_positions_m: FloatArray
    ) -> FloatArray | None:
        """The planner's moving world (``set_world_state``) from the scripted
        vehicles' latency-compensated positions (S, 2); None: no moving world."""
        return None

    def scripted_velocities_mps(
        self,
        params: P,
        planned_positions_m: FloatArray,
        scripted_positions_m: FloatArray,
    ) -> FloatArray:
        """(S, 2) velocity commands of the scripted vehicles [m/s]."""
        return np.zeros((scripted_positions_m.shape[0], 2))

    # -- world and judgement --------------------------------------------------

    @abstractmethod
    def world(self, params: P, num_vehicles: int) -> WorldGeometry:
        """Obstacles, target and extent of this mission."""

    def metrics(
        self, params: P, vehicles: list[str], positions_m: FloatArray
    ) -> dict[str, Any]:
        """What the scenario is judged by, from running positions (T, M, 2) in
        ``vehicles`` order (scripted last). Default: nothing of its own."""
        return {}


def layout_extent_m(points_m: FloatArray, *more: tuple[float, float]) -> float:
    """The farthest of ``points_m`` (N, 2) and ``more`` from the origin [m]."""
    pts = [np.asarray(points_m, dtype=np.float64).reshape(-1, 2)]
    if more:
        pts.append(np.asarray(more, dtype=np.float64).reshape(-1, 2))
    stacked = np.vstack(pts)
    return float(np.max(np.hypot(stacked[:, 0], stacked[:, 1]), initial=0.0))


def _validation_text(name: str, exc: ValidationError) -> str:
    parts = []
    for err in exc.errors():
        field = ".".join(str(p) for p in err["loc"]) or "parameters"
        if err["type"] == "extra_forbidden":
            parts.append(f"unknown parameter {field!r}")
        else:
            parts.append(f"{field}: {err['msg']}")
    return f"invalid parameters for scenario {name!r}: " + "; ".join(parts)
