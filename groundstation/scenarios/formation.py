"""Formation transit: the swarm flies from the take-off ring to a goal in formation.

The vehicles take off on the holding pattern's circle and fly to the goal keeping
a line abreast or a wedge at the given heading (``planner.costs.
FormationTransitParams``): each vehicle is pulled towards its slot at the goal,
the formation-keeping term holds every vehicle at its slot relative to the
swarm's centroid on the way, a speed term caps the speed and the paper's pair
term c_hit / |p_i - p_j| keeps them apart.

Slots are assigned without crossing: vehicles and slots are both sorted by their
coordinate lateral to the heading (to its right) and matched in that order.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np
from pydantic import Field

from groundstation import metrics
from groundstation.planner.costs import FormationTransitParams
from groundstation.planner.mppi import PlannerConfig
from groundstation.scenarios.base import (
    FloatArray,
    Scenario,
    ScenarioParams,
    WorldGeometry,
    layout_extent_m,
)
from groundstation.scenarios.holding import holding_pattern_config, takeoff_layout_m

Formation = Literal["line", "wedge"]

LATERAL_TIE_M = 0.5
"""Vehicles closer than this laterally count as side by side (``assign_slots``)."""


class FormationParams(ScenarioParams):
    """Where to, in which formation, and the weights of r_FT."""

    goal_east_m: float = Field(
        default=40.0,
        ge=-500.0,
        le=500.0,
        description="Goal of the formation's centre, east.",
    )
    goal_north_m: float = Field(
        default=0.0,
        ge=-500.0,
        le=500.0,
        description="Goal of the formation's centre, north.",
    )
    heading_deg: float = Field(
        default=90.0,
        ge=0.0,
        le=360.0,
        description=(
            "The formation's heading at the goal, compass degrees clockwise from "
            "north (0 north, 90 east); the line abreast lies across it."
        ),
    )
    formation: Formation = Field(
        default="line",
        description=(
            "line: abreast, across the heading; wedge: a V with its apex ahead, "
            "arms 45 degrees back from the heading."
        ),
    )
    spacing_m: float = Field(
        default=6.0,
        ge=2.5,
        le=20.0,
        description=(
            "Distance between neighbouring slots (along a wedge's arm). Each "
            "vehicle wanders about its slot by some 0.5-1 m rms under the "
            "planner's noise, so neighbours 4 m apart met within 1.4 m; at 6 m they "
            "keep 3 m (docs/missions.md, formation)."
        ),
    )
    goal_weight: float = Field(
        default=20.0,
        ge=0.0,
        le=100.0,
        description=(
            "w_g: weight of each vehicle's distance to its slot at the goal "
            "[cost / (m s)]; at 5 the swarm crept at under 2 m/s, at 20 it flies "
            "near vmax and settles within a metre of the goal."
        ),
    )
    formation_weight: float = Field(
        default=2.0,
        ge=0.0,
        le=100.0,
        description="w_f: weight of the squared formation error [cost / (m^2 s)].",
    )
    vmax_mps: float = Field(
        default=3.0,
        gt=0.0,
        le=15.0,
        description="Speed above which exp(|v| - vmax) grows.",
    )
    c_hit: float = Field(
        default=20.0,
        ge=0.0,
        le=1000.0,
        description=(
            "C_hit: weight of the pairwise 1/distance term [cost x m] (the "
            "paper's 20; the goal term's stiffness keeps it from spreading the "
            "formation)."
        ),
    )


def heading_axes(heading_deg: float) -> tuple[FloatArray, FloatArray]:
    """(forward, right) unit vectors (east, north) of a compass heading."""
    h = math.radians(heading_deg)
    forward = np.array([math.sin(h), math.cos(h)])
    right = np.array([math.cos(h), -math.sin(h)])
    return forward, right


def formation_frame_m(
    formation: Formation, num_vehicles: int, spacing_m: float
) -> FloatArray:
    """(M, 2) slots as (lateral to the right, forward) [m], centred on their mean,
    sorted by the lateral coordinate."""
    k = np.arange(num_vehicles, dtype=np.float64)
    if formation == "line":
        slots = np.stack([(k - (num_vehicles - 1) / 2.0) * spacing_m, 0.0 * k], axis=1)
    else:
        rank = np.floor((k + 1.0) / 2.0)
        side = np.where(k % 2 == 1, -1.0, 1.0)
        arm = spacing_m / math.sqrt(2.0)
        slots = np.stack([side * rank * arm, -rank * arm], axis=1)
    slots = slots - slots.mean(axis=0)
    return np.asarray(slots[np.argsort(slots[:, 0], kind="stable")], dtype=np.float64)


def slot_offsets_m(params: FormationParams, num_vehicles: int) -> FloatArray:
    """(M, 2) slot offsets (east, north) from the goal, by lateral coordinate."""
    forward, right = heading_axes(params.heading_deg)
    frame = formation_frame_m(params.formation, num_vehicles, params.spacing_m)
    return np.asarray(frame[:, :1] * right + frame[:, 1:] * forward)


def assign_slots(params: FormationParams, positions_m: FloatArray) -> FloatArray:
    """(M, 2) each vehicle's slot offset: vehicles and slots matched in the order
    of their lateral coordinate, so that no two paths to the slots cross sideways.

    Vehicles whose lateral coordinates lie within LATERAL_TIE_M of each other
    (chained) share their slots by the forward coordinate instead, the one ahead
    taking the slot ahead: from the take-off ring, vehicles east and west of the
    centre have the same lateral coordinate, and the lateral order alone could send
    the one behind to the wedge's apex, through the one ahead.
    """
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 2)
    forward, right = heading_axes(params.heading_deg)
    lateral, ahead = p @ right, p @ forward
    order = np.argsort(lateral, kind="stable")
    slots = slot_offsets_m(params, p.shape[0])
    slot_ahead = slots @ forward
    assigned = np.empty_like(slots)
    breaks = np.nonzero(np.diff(lateral[order]) > LATERAL_TIE_M)[0] + 1
    for group in np.split(np.arange(p.shape[0]), breaks):
        vehicles = order[group]
        by_ahead = vehicles[np.argsort(-ahead[vehicles], kind="stable")]
        slots_ahead = group[np.argsort(-slot_ahead[group], kind="stable")]
        assigned[by_ahead] = slots[slots_ahead]
    return assigned


def formation_metrics(
    params: FormationParams, positions_m: FloatArray
) -> dict[str, float]:
    """Of the last sample of (T, M, 2): ``centroid_distance_to_goal_m``;
    ``formation_rms_error_m``, sqrt(mean_i |(p_i - c) - s_i|^2) with the slots
    assigned from those positions; and ``min_separation_m`` over every sample."""
    last = positions_m[-1]
    centroid = last.mean(axis=0)
    error = last - centroid - assign_slots(params, last)
    goal = np.array([params.goal_east_m, params.goal_north_m])
    return {
        "centroid_distance_to_goal_m": float(np.hypot(*(centroid - goal))),
        "formation_rms_error_m": float(np.sqrt(np.mean(np.sum(error**2, axis=1)))),
        "min_separation_m": metrics.min_separation_m(positions_m),
    }


def formation_config(seed: int = 0) -> PlannerConfig:
    """The holding pattern's settings without its initial swirl (a transit has no
    direction of rotation to break)."""
    return dataclasses.replace(holding_pattern_config(seed), initial_swirl_mps2=0.0)


class FormationTransit(Scenario[FormationParams]):
    """Every vehicle planned, from the take-off ring to its slot at the goal."""

    name = "formation"
    description = "Formation transit: from the take-off ring to a goal in formation."
    params_type = FormationParams
    min_vehicles = 2

    def layout_m(self, num_vehicles: int) -> FloatArray:
        return takeoff_layout_m(num_vehicles)

    def planner_config(self, seed: int) -> PlannerConfig:
        return formation_config(seed)

    def cost(
        self,
        params: FormationParams,
        num_planned: int,
        positions_m: FloatArray | None = None,
    ) -> FormationTransitParams:
        """Slots assigned from ``positions_m`` (None: the take-off layout)."""
        start = self.layout_m(num_planned) if positions_m is None else positions_m
        slots = assign_slots(params, start)
        return FormationTransitParams(
            goal_m=(params.goal_east_m, params.goal_north_m),
            slot_offsets_m=tuple((float(x), float(y)) for x, y in slots),
            goal_weight=params.goal_weight,
            formation_weight=params.formation_weight,
            vmax_mps=params.vmax_mps,
            c_hit=params.c_hit,
        )

    def world(self, params: FormationParams, num_vehicles: int) -> WorldGeometry:
        goal = (params.goal_east_m, params.goal_north_m)
        reach = math.hypot(*goal) + float(
            np.max(np.hypot(*slot_offsets_m(params, num_vehicles).T))
        )
        layout = layout_extent_m(self.layout_m(num_vehicles))
        return WorldGeometry(target_m=goal, extent_m=max(layout, reach))

    def metrics(
        self, params: FormationParams, vehicles: list[str], positions_m: FloatArray
    ) -> dict[str, Any]:
        """``formation_metrics``."""
        p = np.asarray(positions_m, dtype=np.float64)
        if p.shape[0] == 0:
            return {}
        return dict(formation_metrics(params, p))
