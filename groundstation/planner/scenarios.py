"""Planner settings and start layouts chosen for each scenario.

``holding_pattern_config()`` and ``takeoff_layout_m()`` are the values chosen by the
closed-loop sweep of ``groundstation.planner.tuning`` (see docs/planner-tuning.md):
the ground station uses them so that ten real simulated quadrotors form the ring.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PlannerConfig

TAKEOFF_SPACING_M = 3.0
"""Grid spacing of the take-off layout [m] (>= 2.5 m, the brief's floor)."""


def holding_pattern_config(seed: int = 0, num_samples: int = 10_000) -> PlannerConfig:
    """The tuned planner configuration of the holding pattern (paper N, sigma^2, H).

    Args:
        seed: noise seed.
        num_samples: N (paper: 10^4).
    """
    return PlannerConfig(num_samples=num_samples, seed=seed)


def holding_pattern_params(num_vehicles: int) -> HoldingPatternParams:
    """Paper parameters; beyond ten vehicles d = M metres (the paper's scaling run)."""
    return HoldingPatternParams(radius_m=max(7.0, float(num_vehicles)))


def takeoff_layout_m(
    num_vehicles: int, spacing_m: float = TAKEOFF_SPACING_M
) -> npt.NDArray[np.float64]:
    """Recommended start positions: a centred grid, ``ceil(sqrt(M))`` columns.

    Args:
        num_vehicles: M >= 1.
        spacing_m: distance between grid neighbours [m].

    Returns:
        (M, 2) east, north positions [m], row by row from the south-west corner,
        centred on the origin.
    """
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    cols = math.ceil(math.sqrt(num_vehicles))
    rows = math.ceil(num_vehicles / cols)
    idx = np.arange(num_vehicles)
    east = (idx % cols - (cols - 1) / 2.0) * spacing_m
    north = (idx // cols - (rows - 1) / 2.0) * spacing_m
    return np.stack([east, north], axis=1).astype(np.float64)
