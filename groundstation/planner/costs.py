"""State-cost parameters of the planner's scenarios, and their packing into arrays.

Each cost is a frozen dataclass with units and the paper's defaults; ``pack`` turns it
into the (kind, params) pair the kernels take (see ``kernels.state_cost``). Imports
nothing heavier than numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COST_HOLDING = 0
"""Must equal kernels.COST_HOLDING (checked by the tests)."""
COST_QUADRATIC = 1
"""Must equal kernels.COST_QUADRATIC (checked by the tests)."""


@dataclass(frozen=True)
class HoldingPatternParams:
    """r_HP of the paper (Eq. 4, as written in DESIGN section 5), paper defaults.

    r_HP = sum_i [exp(|v_i| - vmax) + exp(vmin - |v_i|) + exp(|p_i| - d)]
           + sum_{i<j} c_hit / max(|p_i - p_j|, min_distance_m)
    """

    vmin_mps: float = 1.0
    """Speed below which exp(vmin - |v|) grows [m/s]."""
    vmax_mps: float = 3.0
    """Speed above which exp(|v| - vmax) grows [m/s]."""
    radius_m: float = 7.0
    """d: distance from the origin beyond which exp(|p| - d) grows [m]."""
    c_hit: float = 20.0
    """C_hit: weight of the pairwise 1/distance collision-risk term [cost x m]."""
    min_distance_m: float = 0.01
    """Floor on pair distance in the 1/distance term, so it stays finite [m]."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.vmin_mps < self.vmax_mps:
            raise ValueError("need 0 <= vmin_mps < vmax_mps")
        if self.radius_m <= 0.0 or self.c_hit < 0.0 or self.min_distance_m <= 0.0:
            raise ValueError("need radius_m > 0, c_hit >= 0, min_distance_m > 0")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels."""
        return COST_HOLDING, np.array(
            [
                self.vmin_mps,
                self.vmax_mps,
                self.radius_m,
                self.c_hit,
                self.min_distance_m,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class QuadraticCostParams:
    """r = sum_i q_pos |p_i|^2 + q_vel |v_i|^2: the linear-quadratic test problem."""

    q_pos: float = 1.0
    """Weight of squared distance from the origin [1/(m^2 s)]."""
    q_vel: float = 0.0
    """Weight of squared speed [s/m^2]."""

    def __post_init__(self) -> None:
        if self.q_pos < 0.0 or self.q_vel < 0.0:
            raise ValueError("quadratic weights must be non-negative")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels."""
        return COST_QUADRATIC, np.array([self.q_pos, self.q_vel], dtype=np.float64)


CostParams = HoldingPatternParams | QuadraticCostParams
