"""The drunken quadrotor: one vehicle reaches a target past a building and a wall.

Geometry (docs/architecture.md, "Planner"; ``planner.costs.DrunkenQuadrotorParams``):
start at the origin, target (20, 0) m, a building and a wall with a 1.5 m gap
between them.
At low control noise the vehicle takes the gap, at high noise it goes around: the
noise alone decides, because the planner's temperature is R sigma_u^2 with R fixed
(``DRUNKEN_CONTROL_COST``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import numpy as np
from pydantic import Field

from groundstation.planner.costs import DrunkenQuadrotorParams
from groundstation.planner.mppi import PlannerConfig
from groundstation.scenarios.base import (
    FloatArray,
    Scenario,
    ScenarioParams,
    WorldGeometry,
    layout_extent_m,
)
from groundstation.scenarios.holding import holding_pattern_config

GEOMETRY = DrunkenQuadrotorParams()
"""The target and the boxes (building, then wall); not parameters of a mission."""

DRUNKEN_CONTROL_COST = 50.0
"""R of the drunken quadrotor: lambda = R sigma_u^2 (Sigma_u = lambda R^-1 with R
fixed, so that the noise level alone changes the problem, as in the paper, which
"set R quite high"). On the point masses R = 50 took the gap at sigma^2 = 1e-3 and
went around at sigma^2 = 1 on every seed; a lower R or a fixed lambda crashed or
stalled on some (docs/planner-tuning.md, "Scenario checks")."""


class DrunkenParams(ScenarioParams):
    """The distance term of the drunken quadrotor; the geometry is fixed."""

    target_weight: float = Field(
        default=1.0,
        ge=0.0,
        le=100.0,
        description="w: weight of the distance to the target [cost / (m s)].",
    )
    target_distance: Literal["geodesic", "euclidean"] = Field(
        default="geodesic",
        description=(
            "The path length round the boxes (geodesic), or the straight line, "
            "which meets a saddle at the building's face where the vehicle stops "
            "at low noise (docs/planner-tuning.md, 'Scenario checks')."
        ),
    )
    route_clearance_m: float = Field(
        default=0.7,
        ge=0.0,
        le=0.74,
        description=(
            "The geodesic route keeps this far from the boxes: with less the "
            "vehicle cuts the building's corner between two planner steps; 0.75 m "
            "or more closes the 1.5 m gap to the route."
        ),
    )


def drunken_config(
    seed: int = 0,
    noise_variance: float = 0.5,
    control_cost: float = DRUNKEN_CONTROL_COST,
) -> PlannerConfig:
    """Drunken quadrotor: N = 2000, H = 3 s, 15 Hz, u = 0 at start (paper).

    Args:
        seed: noise seed.
        noise_variance: sigma_u^2 [m^2/s^3]; 1e-3 takes the gap, 1 goes around.
        control_cost: R; the temperature is R sigma_u^2.
    """
    base = holding_pattern_config(seed, num_samples=2000)
    return dataclasses.replace(
        base,
        noise_variance=noise_variance,
        temperature=control_cost * noise_variance,
        horizon_steps=round(3.0 / base.dt_s),
        initial_swirl_mps2=0.0,
    )


def route_metrics(positions_m: FloatArray) -> dict[str, Any]:
    """``route``: ``gap`` when the vehicle first crosses the building's centre line
    between the wall and the building, ``around`` when elsewhere, ``none`` if it
    never crosses; ``final_distance_to_target_m``. positions_m (T, 2)."""
    building, wall = GEOMETRY.obstacles[0], GEOMETRY.obstacles[1]
    x_line = 0.5 * (building[0] + building[1])
    gap_lo, gap_hi = wall[3], building[2]
    x, y = positions_m[:, 0], positions_m[:, 1]
    crossing = np.nonzero((x[:-1] < x_line) & (x[1:] >= x_line))[0]
    if crossing.size == 0:
        route = "none"
    else:
        y_cross = float(y[crossing[0]])
        route = "gap" if gap_lo <= y_cross <= gap_hi else "around"
    tx, ty = GEOMETRY.target_m
    return {
        "route": route,
        "final_distance_to_target_m": float(np.hypot(x[-1] - tx, y[-1] - ty)),
    }


class DrunkenQuadrotor(Scenario[DrunkenParams]):
    """One planned vehicle, from the origin to the target."""

    name = "drunken"
    description = "Drunken quadrotor: the gap at low noise, around at high noise."
    params_type = DrunkenParams
    min_vehicles = 1
    max_vehicles = 1

    def layout_m(self, num_vehicles: int) -> FloatArray:
        return np.zeros((num_vehicles, 2))

    def planner_config(self, seed: int) -> PlannerConfig:
        return drunken_config(seed)

    def cost(
        self,
        params: DrunkenParams,
        num_planned: int,
        positions_m: FloatArray | None = None,
    ) -> DrunkenQuadrotorParams:
        return dataclasses.replace(GEOMETRY, **params.model_dump())

    def world(self, params: DrunkenParams, num_vehicles: int) -> WorldGeometry:
        corners = [
            (x, y)
            for x0, x1, y0, y1 in GEOMETRY.obstacles
            for x in (x0, x1)
            for y in (y0, y1)
        ]
        extent = layout_extent_m(
            self.layout_m(num_vehicles), GEOMETRY.target_m, *corners
        )
        return WorldGeometry(
            obstacles=GEOMETRY.obstacles, target_m=GEOMETRY.target_m, extent_m=extent
        )

    def metrics(
        self, params: DrunkenParams, vehicles: list[str], positions_m: FloatArray
    ) -> dict[str, Any]:
        """``route_metrics`` of the one vehicle."""
        p = np.asarray(positions_m, dtype=np.float64)
        if p.shape[0] == 0 or p.shape[1] != 1:
            return {}
        return route_metrics(p[:, 0, :])
