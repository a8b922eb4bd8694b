"""Cat and mouse: the planned cats surround a mouse that flees by a scripted law.

The last mission vehicle is the mouse, flown by ``mouse_flee_velocity_mps`` (the
paper's flee law, the same one the planner predicts inside its rollouts,
``kernels.advance_mouse``); the others are the cats, planned with r_CM
(``planner.costs.CatMouseParams``). With H = 2 s the cats keep the mouse
surrounded; with H = 1 s it escapes (docs/planner-tuning.md, "Scenario checks").
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from groundstation.planner.costs import CatMouseParams
from groundstation.planner.mppi import PlannerConfig
from groundstation.scenarios.base import (
    FloatArray,
    Roles,
    Scenario,
    ScenarioParams,
    WorldGeometry,
    layout_extent_m,
)
from groundstation.scenarios.holding import holding_pattern_config

CAT_START_RADIUS_M = 6.0
"""The cats start on a circle of this radius around the mouse [m], near the
distance they hold (about 7.7 m): from a row far off, the mouse outran them out of
the arena; from 4.5 m the cats often lost it while they spread out
(docs/planner-tuning.md, "Scenario checks")."""


class CatMouseScenarioParams(ScenarioParams):
    """r_CM = r_HP + sum_i (w |p_i - p_mouse| + c_mouse / |p_i - p_mouse|)."""

    vmin_mps: float = Field(
        default=1.0,
        ge=0.0,
        le=10.0,
        description="Speed below which exp(vmin - |v|) grows.",
    )
    vmax_mps: float = Field(
        default=4.0,
        gt=0.0,
        le=15.0,
        description="Speed above which exp(|v| - vmax) grows.",
    )
    radius_m: float = Field(
        default=30.0,
        ge=1.0,
        le=500.0,
        description="d: the arena, distance from the origin beyond which "
        "exp(|p| - d) grows.",
    )
    c_hit: float = Field(
        default=20.0,
        ge=0.0,
        le=1000.0,
        description="C_hit: weight of the 1/distance term between cats [cost x m].",
    )
    min_distance_m: float = Field(
        default=0.01,
        ge=0.001,
        le=1.0,
        description="Floor on pair distance in 1/distance.",
    )
    vmax_mouse_mps: float = Field(
        default=3.0, ge=0.0, le=10.0, description="Speed of the fleeing mouse."
    )
    mouse_weight: float = Field(
        default=1.0,
        ge=0.0,
        le=100.0,
        description="w: weight of the cat-to-mouse distance [cost / (m s)].",
    )
    mouse_c_hit: float = Field(
        default=40.0,
        ge=0.0,
        le=1000.0,
        description=(
            "c_mouse: weight of a 1/distance term between each cat and the mouse, "
            "so that the cats surround it without touching it (the paper's cats "
            "surround it 'to prevent collision'; without the term a cat flew into "
            "the mouse on the simulated vehicles; 40 held it best, "
            "docs/planner-tuning.md, 'Scenario checks') [cost x m]."
        ),
    )

    @model_validator(mode="after")
    def _speeds_ordered(self) -> CatMouseScenarioParams:
        if not self.vmin_mps < self.vmax_mps:
            raise ValueError("vmin_mps must be below vmax_mps")
        return self


def cat_mouse_config(seed: int = 0, horizon_s: float = 2.0) -> PlannerConfig:
    """Cat and mouse: N = 10^4, sigma^2 = 0.5, H = 2 s (1 s: the mouse escapes)."""
    base = holding_pattern_config(seed)
    return dataclasses.replace(
        base,
        noise_variance=0.5,
        temperature=0.1,
        horizon_steps=round(horizon_s / base.dt_s),
        initial_swirl_mps2=0.0,
    )


def cat_mouse_layout_m(num_cats: int) -> FloatArray:
    """Cats evenly on a circle of CAT_START_RADIUS_M around the mouse (at 0), the
    first at 45 degrees, counter-clockwise: the paper's two dynamical states then
    emerge from one start (surrounded at H = 2 s, lost at H = 1 s)."""
    if num_cats < 1:
        raise ValueError("num_cats must be >= 1")
    angles = np.pi / 4.0 + 2.0 * np.pi * np.arange(num_cats) / num_cats
    unit_circle: FloatArray = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return unit_circle * CAT_START_RADIUS_M


def mouse_flee_velocity_mps(
    cats_m: npt.ArrayLike, mouse_m: npt.ArrayLike, vmax_mouse_mps: float
) -> FloatArray:
    """The mouse's velocity command from live cat positions (the paper's flee law).

    ``vmax f / |f|`` with ``f = sum_i (p_mouse - p_i) / |p_mouse - p_i|^2``, the same
    law the planner predicts inside its rollouts (kernels.advance_mouse).

    Args:
        cats_m: (M, 2) cat positions [m]; mouse_m: (2,) mouse position [m].
        vmax_mouse_mps: mouse speed [m/s].

    Returns:
        (2,) velocity (east, north) [m/s]; zero if the cats pull equally every way.
    """
    cats = np.asarray(cats_m, dtype=np.float64).reshape(-1, 2)
    mouse = np.asarray(mouse_m, dtype=np.float64).reshape(2)
    d = mouse[None, :] - cats
    f = np.sum(d / np.maximum(np.sum(d * d, axis=1), 1e-30)[:, None], axis=0)
    norm = float(np.hypot(f[0], f[1]))
    if norm < 1e-12:
        return np.zeros(2)
    return np.asarray(vmax_mouse_mps * f / norm, dtype=np.float64)


def surround_metrics(cats_m: FloatArray, mouse_m: FloatArray) -> dict[str, float]:
    """``mouse_inside_fraction``: share of samples in which the mouse is inside the
    cats' polygon (no angular gap of pi or more between the cats seen from the
    mouse); ``mean_cat_mouse_distance_m``. cats_m (T, C, 2), mouse_m (T, 2)."""
    rel = cats_m - mouse_m[:, None, :]
    angles = np.sort(np.arctan2(rel[..., 1], rel[..., 0]), axis=1)
    gaps = np.diff(np.concatenate([angles, angles[:, :1] + 2 * np.pi], axis=1))
    inside = np.max(gaps, axis=1) < np.pi
    return {
        "mouse_inside_fraction": float(np.mean(inside)),
        "mean_cat_mouse_distance_m": float(np.mean(np.hypot(rel[..., 0], rel[..., 1]))),
    }


class CatAndMouse(Scenario[CatMouseScenarioParams]):
    """The cats planned, the mouse (the last vehicle) scripted."""

    name = "cat_mouse"
    description = "Cat and mouse: the cats surround a fleeing mouse (H = 2 s)."
    params_type = CatMouseScenarioParams
    min_vehicles = 2

    def roles(self, vehicles: list[str]) -> Roles:
        """The last vehicle is the mouse."""
        return Roles(planned=tuple(vehicles[:-1]), scripted=tuple(vehicles[-1:]))

    def layout_m(self, num_vehicles: int) -> FloatArray:
        """The cats round the mouse, the mouse last, at the origin."""
        cats = cat_mouse_layout_m(max(num_vehicles - 1, 1))[: num_vehicles - 1]
        return np.vstack([cats, np.zeros((1, 2))])

    def planner_config(self, seed: int) -> PlannerConfig:
        return cat_mouse_config(seed)

    def cost(
        self,
        params: CatMouseScenarioParams,
        num_planned: int,
        positions_m: FloatArray | None = None,
    ) -> CatMouseParams:
        return CatMouseParams(**params.model_dump())

    def world_state(
        self, params: CatMouseScenarioParams, scripted_positions_m: FloatArray
    ) -> FloatArray:
        """The mouse's (east, north) position [m]."""
        mouse = np.asarray(scripted_positions_m, dtype=np.float64).reshape(-1, 2)
        return np.array(mouse[0], dtype=np.float64)

    def scripted_velocities_mps(
        self,
        params: CatMouseScenarioParams,
        planned_positions_m: FloatArray,
        scripted_positions_m: FloatArray,
    ) -> FloatArray:
        """The mouse flees the cats (``mouse_flee_velocity_mps``)."""
        mouse = np.asarray(scripted_positions_m, dtype=np.float64).reshape(-1, 2)[0]
        v = mouse_flee_velocity_mps(planned_positions_m, mouse, params.vmax_mouse_mps)
        return v[None, :]

    def world(self, params: CatMouseScenarioParams, num_vehicles: int) -> WorldGeometry:
        layout = layout_extent_m(self.layout_m(num_vehicles))
        return WorldGeometry(extent_m=max(layout, params.radius_m))

    def metrics(
        self,
        params: CatMouseScenarioParams,
        vehicles: list[str],
        positions_m: FloatArray,
    ) -> dict[str, Any]:
        """``surround_metrics`` of the cats and the mouse (the last vehicle)."""
        p = np.asarray(positions_m, dtype=np.float64)
        if p.shape[0] == 0 or p.shape[1] < 2:
            return {}
        return dict(surround_metrics(p[:, :-1, :], p[:, -1, :]))
