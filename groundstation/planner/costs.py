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
COST_CAT_MOUSE = 2
"""Must equal kernels.COST_CAT_MOUSE (checked by the tests)."""
COST_DRUNKEN = 3
"""Must equal kernels.COST_DRUNKEN (checked by the tests)."""

Box = tuple[float, float, float, float]
"""An axis-aligned box (x_min, x_max, y_min, y_max), ENU metres."""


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


@dataclass(frozen=True)
class CatMouseParams:
    """r_CM = r_HP + w sum_i |p_i - p_mouse| (paper's cat and mouse, its values).

    The mouse flees at vmax_mouse_mps away from the cats, weighted by closeness, and
    the planner predicts it inside every rollout from the sampled cat positions.
    """

    vmin_mps: float = 1.0
    """Speed below which exp(vmin - |v|) grows [m/s]."""
    vmax_mps: float = 4.0
    """Speed above which exp(|v| - vmax) grows [m/s]."""
    radius_m: float = 30.0
    """d: the arena, distance from the origin beyond which exp(|p| - d) grows [m]."""
    c_hit: float = 20.0
    """C_hit: weight of the pairwise 1/distance term between cats [cost x m]."""
    min_distance_m: float = 0.01
    """Floor on pair distance in the 1/distance term [m]."""
    vmax_mouse_mps: float = 3.0
    """Speed of the fleeing mouse [m/s]."""
    mouse_weight: float = 1.0
    """w, weight of the cat-to-mouse distance [cost / (m s)]."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.vmin_mps < self.vmax_mps:
            raise ValueError("need 0 <= vmin_mps < vmax_mps")
        if self.radius_m <= 0.0 or self.c_hit < 0.0 or self.min_distance_m <= 0.0:
            raise ValueError("need radius_m > 0, c_hit >= 0, min_distance_m > 0")
        if self.vmax_mouse_mps < 0.0 or self.mouse_weight < 0.0:
            raise ValueError("need vmax_mouse_mps >= 0 and mouse_weight >= 0")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels."""
        return COST_CAT_MOUSE, np.array(
            [
                self.vmin_mps,
                self.vmax_mps,
                self.radius_m,
                self.c_hit,
                self.min_distance_m,
                self.vmax_mouse_mps,
                self.mouse_weight,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class DrunkenQuadrotorParams:
    """Reach a target past a building and a wall; touching either kills the sample.

    Geometry of DESIGN section 5: start (0, 0), target (20, 0), building x in
    [8, 12], y in [-4, 6], wall x in [9.5, 10.5], y in [-12, -5.5]: a 1.5 m gap.
    r = w |p - target| (+ infinite cost inside an obstacle).
    """

    target_m: tuple[float, float] = (20.0, 0.0)
    """Target position (east, north) [m]."""
    target_weight: float = 1.0
    """w, weight of the distance to the target [cost / (m s)]."""
    obstacles: tuple[Box, ...] = ((8.0, 12.0, -4.0, 6.0), (9.5, 10.5, -12.0, -5.5))
    """Boxes (x_min, x_max, y_min, y_max) [m]: the building, then the wall."""

    def __post_init__(self) -> None:
        if self.target_weight < 0.0:
            raise ValueError("target_weight must be >= 0")
        for x0, x1, y0, y1 in self.obstacles:
            if not (x0 < x1 and y0 < y1):
                raise ValueError("obstacle boxes need x_min < x_max and y_min < y_max")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels."""
        flat = [v for box in self.obstacles for v in box]
        return COST_DRUNKEN, np.array(
            [*self.target_m, self.target_weight, float(len(self.obstacles)), *flat],
            dtype=np.float64,
        )


CostParams = (
    HoldingPatternParams | QuadraticCostParams | CatMouseParams | DrunkenQuadrotorParams
)
