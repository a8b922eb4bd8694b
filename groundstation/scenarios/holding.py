"""The holding pattern: the swarm circles the origin on a ring of radius d.

The paper's r_HP (``planner.costs.HoldingPatternParams``) with the values chosen by
the closed-loop sweep of ``groundstation.benchmarks.tuning`` and the checks on the
simulated quadrotors (docs/planner-tuning.md): ten simulated vehicles form the ring
from the take-off circle below.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from groundstation import metrics
from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PlannerConfig
from groundstation.scenarios.base import (
    FloatArray,
    Scenario,
    ScenarioParams,
    WorldGeometry,
    layout_extent_m,
)

TAKEOFF_SPACING_M = 3.0
"""Neighbour spacing of the grid layout [m] (at least 2.5 m)."""

RING_EXP_UP_TO_M = 3.0
"""Beyond ten vehicles, the ring term grows linearly beyond this distance off the
ring (``ring_exp_up_to_m``) [m]."""

RING_TAKEOFF_SPACING_M = 4.5
"""Neighbour spacing of the take-off circle [m]: for ten vehicles a circle of 7.3 m,
the radius the ring settles at, so that no vehicle has to move outwards past its
neighbours while the ring forms (docs/planner-tuning.md, "On the simulated
quadrotors in wind")."""

PAPER_VEHICLES = 10
"""Up to this many vehicles the paper's parameters apply unchanged."""


class HoldingParams(ScenarioParams):
    """r_HP of the paper (Eq. 4), its defaults for up to ten vehicles."""

    vmin_mps: float = Field(
        default=1.0,
        ge=0.0,
        le=10.0,
        description="Speed below which exp(vmin - |v|) grows.",
    )
    vmax_mps: float = Field(
        default=3.0,
        gt=0.0,
        le=15.0,
        description="Speed above which exp(|v| - vmax) grows.",
    )
    radius_m: float = Field(
        default=7.0,
        ge=1.0,
        le=2000.0,
        description="d: the ring's radius; beyond ten vehicles d = M metres.",
    )
    c_hit: float = Field(
        default=20.0,
        ge=0.0,
        le=1000.0,
        description="C_hit: weight of the pairwise 1/distance term [cost x m].",
    )
    min_distance_m: float = Field(
        default=0.01,
        ge=0.001,
        le=1.0,
        description="Floor on the pair distance of the 1/distance term.",
    )
    two_sided: bool = Field(
        default=False,
        description=(
            "Penalise the inside of the ring too, exp(| |p| - d |): on beyond ten "
            "vehicles, where a large ring's inside is flat and a vehicle that "
            "falls in stays (docs/planner-tuning.md, 'Large swarms')."
        ),
    )
    ring_exp_up_to_m: float = Field(
        default=1e9,
        gt=0.0,
        le=1e9,
        description=(
            "With two_sided, the ring term grows linearly beyond this distance off "
            "the ring: a vehicle far off a large ring otherwise makes every "
            "sample's weight hang on its radial noise alone."
        ),
    )

    @model_validator(mode="after")
    def _speeds_ordered(self) -> HoldingParams:
        if not self.vmin_mps < self.vmax_mps:
            raise ValueError("vmin_mps must be below vmax_mps")
        return self


def holding_pattern_config(seed: int = 0, num_samples: int = 10_000) -> PlannerConfig:
    """The tuned planner configuration (paper N, sigma^2, H; lambda = 0.2).

    lambda = 0.2 rather than PlannerConfig's 0.1: on the simulated quadrotors in
    wind, 0.1 sometimes left a vehicle circling inside the ring; 0.2 formed it on
    every seed tried (docs/planner-tuning.md, "On the simulated quadrotors in wind").

    Args:
        seed: noise seed.
        num_samples: N (paper: 10^4).
    """
    return PlannerConfig(num_samples=num_samples, seed=seed, temperature=0.2)


def default_holding_params(num_vehicles: int) -> HoldingParams:
    """Paper parameters; beyond ten vehicles d = M metres (the paper's scaling run),
    the ring term two-sided with a linear tail, and a stronger pair term,
    c_hit = 20 (M / 10)^0.6: with the paper's 20 the vehicles of a d = M ring fly
    in bunches (docs/planner-tuning.md, "Large swarms")."""
    if num_vehicles <= PAPER_VEHICLES:
        return HoldingParams()
    return HoldingParams(
        radius_m=float(num_vehicles),
        c_hit=20.0 * (num_vehicles / PAPER_VEHICLES) ** 0.6,
        two_sided=True,
        ring_exp_up_to_m=RING_EXP_UP_TO_M,
    )


def holding_pattern_params(num_vehicles: int) -> HoldingPatternParams:
    """The planner's cost for ``num_vehicles`` at the defaults above."""
    return to_cost(default_holding_params(num_vehicles))


def to_cost(params: HoldingParams) -> HoldingPatternParams:
    """The planner's dataclass of ``params``."""
    return HoldingPatternParams(**params.model_dump())


def takeoff_layout_m(num_vehicles: int, spacing_m: float | None = None) -> FloatArray:
    """Start positions on a circle around the origin, spacing_m apart.

    A vehicle starting near the origin is often trapped inside the forming ring
    (the pairwise repulsion of the others holds it there), so the circle keeps the
    centre clear: M vehicles on radius spacing / (2 sin(pi / M)), the first on the
    east axis, counter-clockwise; one vehicle starts at the origin. The default
    spacing puts ten vehicles on the circle the ring settles at (7.3 m). Beyond ten
    vehicles, where d = M metres, the default puts them on the ring itself: from a
    smaller circle the expansion to the ring bunched them (docs/planner-tuning.md,
    "Large swarms").

    Args:
        num_vehicles: M >= 1.
        spacing_m: distance between neighbours on the circle [m]; None: the
            default above (RING_TAKEOFF_SPACING_M up to ten vehicles, the ring
            beyond).

    Returns:
        (M, 2) east, north positions [m].
    """
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    if num_vehicles == 1:
        return np.zeros((1, 2))
    chord = 2.0 * math.sin(math.pi / num_vehicles)
    if spacing_m is None and num_vehicles > PAPER_VEHICLES:
        radius = default_holding_params(num_vehicles).radius_m
    else:
        radius = (RING_TAKEOFF_SPACING_M if spacing_m is None else spacing_m) / chord
    ang = 2.0 * np.pi * np.arange(num_vehicles) / num_vehicles
    unit_circle: FloatArray = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return unit_circle * radius


def grid_layout_m(
    num_vehicles: int, spacing_m: float = TAKEOFF_SPACING_M
) -> FloatArray:
    """A centred grid, ceil(sqrt(M)) columns, row by row from the south-west [m]."""
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    cols = math.ceil(math.sqrt(num_vehicles))
    rows = math.ceil(num_vehicles / cols)
    idx = np.arange(num_vehicles)
    east = (idx % cols - (cols - 1) / 2.0) * spacing_m
    north = (idx // cols - (rows - 1) / 2.0) * spacing_m
    return np.stack([east, north], axis=1).astype(np.float64)


class HoldingPattern(Scenario[HoldingParams]):
    """Every vehicle planned; the ring's metrics judge it."""

    name = "holding"
    description = "Holding pattern: a circular formation around the origin."
    params_type = HoldingParams

    def default_params(self, num_vehicles: int) -> HoldingParams:
        return default_holding_params(num_vehicles)

    def layout_m(self, num_vehicles: int) -> FloatArray:
        return takeoff_layout_m(num_vehicles)

    def planner_config(self, seed: int) -> PlannerConfig:
        return holding_pattern_config(seed)

    def cost(
        self,
        params: HoldingParams,
        num_planned: int,
        positions_m: FloatArray | None = None,
    ) -> HoldingPatternParams:
        return to_cost(params)

    def world(self, params: HoldingParams, num_vehicles: int) -> WorldGeometry:
        layout = layout_extent_m(self.layout_m(num_vehicles))
        return WorldGeometry(extent_m=max(layout, params.radius_m))

    def metrics(
        self, params: HoldingParams, vehicles: list[str], positions_m: FloatArray
    ) -> dict[str, Any]:
        """``radius_mean_m``, ``radius_std_m``, ``angular_gap_cv`` over the
        positions given (the caller picks the window)."""
        if positions_m.shape[0] == 0:
            return {}
        return {
            "radius_mean_m": metrics.radius_mean_m(positions_m),
            "radius_std_m": metrics.radius_std_m(positions_m),
            "angular_gap_cv": metrics.angular_gap_cv(positions_m),
        }
