"""State-cost parameters of the planner's scenarios, and their packing into arrays.

Each cost is a frozen dataclass with units and the paper's defaults; ``pack`` turns it
into the (kind, params) pair the kernels take (see ``kernels.state_cost``). Imports
nothing heavier than numpy.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

COST_HOLDING = 0
"""Must equal kernels.COST_HOLDING (checked by the tests)."""
COST_QUADRATIC = 1
"""Must equal kernels.COST_QUADRATIC (checked by the tests)."""
COST_CAT_MOUSE = 2
"""Must equal kernels.COST_CAT_MOUSE (checked by the tests)."""
COST_DRUNKEN = 3
"""Must equal kernels.COST_DRUNKEN (checked by the tests)."""
COST_FORMATION = 4
"""Must equal kernels.COST_FORMATION (checked by the tests)."""

Box = tuple[float, float, float, float]
"""An axis-aligned box (x_min, x_max, y_min, y_max), ENU metres."""


@dataclass(frozen=True)
class HoldingPatternParams:
    """r_HP of the paper (Eq. 4; docs/architecture.md, "Planner"), paper defaults.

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
    two_sided: bool = False
    """Penalise the inside of the ring too: exp(| |p_i| - d |) instead of
    exp(|p_i| - d). Off for the paper's ten vehicles; holding_pattern_params turns
    it on beyond ten, where the one-sided wall leaves a large ring's inside flat
    and a vehicle that falls in stays (docs/planner-tuning.md, "Large swarms")."""
    ring_exp_up_to_m: float = 1e9
    """x0: with two_sided, the ring term grows linearly beyond x0 metres off the
    ring, exp(x0) (1 + | |p_i| - d | - x0), continuous with its slope [m]. A
    vehicle far off a large ring (100 m ring, take-off at 72 m: exp(28)) made
    every sample's weight hang on its radial noise alone, and the neighbours'
    spacing drifted at random (docs/planner-tuning.md, "Large swarms")."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.vmin_mps < self.vmax_mps:
            raise ValueError("need 0 <= vmin_mps < vmax_mps")
        if self.radius_m <= 0.0 or self.c_hit < 0.0 or self.min_distance_m <= 0.0:
            raise ValueError("need radius_m > 0, c_hit >= 0, min_distance_m > 0")
        if not 0.0 < self.ring_exp_up_to_m <= 1e9:
            raise ValueError("need 0 < ring_exp_up_to_m <= 1e9")

    def ring_cost(self, dist_m: np.ndarray) -> np.ndarray:
        """The ring term at distances dist_m from the origin (NumPy, float64)."""
        if not self.two_sided:
            return np.asarray(np.exp(dist_m - self.radius_m))
        off = np.abs(dist_m - self.radius_m)
        x0 = self.ring_exp_up_to_m
        tail = 1.0 + np.maximum(off - x0, 0.0)
        return np.asarray(np.exp(np.minimum(off, x0)) * tail)

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels."""
        return COST_HOLDING, np.array(
            [
                self.vmin_mps,
                self.vmax_mps,
                self.radius_m,
                self.c_hit,
                self.min_distance_m,
                1.0 if self.two_sided else 0.0,
                self.ring_exp_up_to_m,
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
    """r_CM = r_HP + sum_i (w |p_i - p_mouse| + c_mouse / |p_i - p_mouse|).

    The paper's cat and mouse with its values, plus the c_mouse term. The mouse
    flees at vmax_mouse_mps away from the cats, weighted by closeness, and the
    planner predicts it inside every rollout from the sampled cat positions.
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
    mouse_c_hit: float = 40.0
    """c_mouse: weight of a 1/distance term between each cat and the mouse, like
    C_hit between cats, so that the cats surround the mouse without touching it
    (the paper: they surround it "to prevent collision"; its r_CM writes no such
    term). Without it the cats fly onto the mouse and lose it; the value was chosen
    by the closed-loop scenario checks (docs/planner-tuning.md, "Scenario checks")
    [cost x m]."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.vmin_mps < self.vmax_mps:
            raise ValueError("need 0 <= vmin_mps < vmax_mps")
        if self.radius_m <= 0.0 or self.c_hit < 0.0 or self.min_distance_m <= 0.0:
            raise ValueError("need radius_m > 0, c_hit >= 0, min_distance_m > 0")
        if self.vmax_mouse_mps < 0.0 or self.mouse_weight < 0.0:
            raise ValueError("need vmax_mouse_mps >= 0 and mouse_weight >= 0")
        if self.mouse_c_hit < 0.0:
            raise ValueError("need mouse_c_hit >= 0")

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
                self.mouse_c_hit,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class FormationTransitParams:
    """Fly to a goal keeping a formation; the paper's pair term against collisions.

    r_FT = sum_i [ w_g huber(|p_i - (g + s_i)|) + w_f |(p_i - c) - s_i|^2
                   + exp(|v_i| - vmax) ]
           + sum_{i<j} c_hit / max(|p_i - p_j|, min_distance_m)

    with g the goal, s_i vehicle i's slot offset (already rotated to the heading,
    centred so that the slots' mean is zero), c the vehicles' centroid and
    huber(x) = sqrt(x^2 + delta^2) - delta (delta = goal_soft_m): linear far from
    the goal, so the pull does not grow with the distance, quadratic near it, so
    the vehicles settle instead of dithering round a kink.
    """

    goal_m: tuple[float, float] = (40.0, 0.0)
    """g, the formation's centre at the goal (east, north) [m]."""
    slot_offsets_m: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    """s_i per planned vehicle (east, north) [m], in the planner's vehicle order."""
    goal_weight: float = 20.0
    """w_g, weight of each vehicle's distance to its slot at the goal [cost/(m s)]."""
    formation_weight: float = 2.0
    """w_f, weight of the squared formation error [cost/(m^2 s)]."""
    vmax_mps: float = 3.0
    """Speed above which exp(|v| - vmax) grows [m/s]."""
    c_hit: float = 20.0
    """C_hit: weight of the pairwise 1/distance term [cost x m]."""
    min_distance_m: float = 0.01
    """Floor on pair distance in the 1/distance term [m]."""
    goal_soft_m: float = 1.0
    """delta of the goal term's huber [m]."""

    def __post_init__(self) -> None:
        if not self.slot_offsets_m:
            raise ValueError("need at least one slot")
        values = [*self.goal_m, *(v for s in self.slot_offsets_m for v in s)]
        if not all(math.isfinite(v) for v in values):
            raise ValueError("goal and slots must be finite")
        if self.goal_weight < 0.0 or self.formation_weight < 0.0:
            raise ValueError("need goal_weight >= 0 and formation_weight >= 0")
        if self.vmax_mps <= 0.0 or self.c_hit < 0.0 or self.min_distance_m <= 0.0:
            raise ValueError("need vmax_mps > 0, c_hit >= 0, min_distance_m > 0")
        if self.goal_soft_m <= 0.0:
            raise ValueError("need goal_soft_m > 0")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels.

        Layout: gx, gy, w_g, w_f, vmax, c_hit, min_distance, delta, n_slots, then
        (s_x, s_y) per slot. A vehicle past the last slot gets the offset zero.
        """
        flat = [v for s in self.slot_offsets_m for v in s]
        return COST_FORMATION, np.array(
            [
                *self.goal_m,
                self.goal_weight,
                self.formation_weight,
                self.vmax_mps,
                self.c_hit,
                self.min_distance_m,
                self.goal_soft_m,
                float(len(self.slot_offsets_m)),
                *flat,
            ],
            dtype=np.float64,
        )


DISTANCE_EUCLIDEAN = 0
"""Packed flag of ``DrunkenQuadrotorParams``: straight-line distance to the target."""
DISTANCE_GEODESIC = 1
"""Packed flag: shortest obstacle-free path length to the target, from a grid."""
GEODESIC_GRID_STEP_M = 0.25
"""Spacing of the geodesic distance grid, interpolated bilinearly [m]; the
default boxes' faces lie on its lines. Not a scenario parameter: the REST API
must not be able to ask for a grid of millions of points."""
GEODESIC_GRID_MARGIN_M = 12.0
"""The grid covers the boxes, the target and the origin plus this margin [m];
beyond it the distance grows by the straight line to the grid's edge."""


@dataclass(frozen=True)
class DrunkenQuadrotorParams:
    """Reach a target past a building and a wall; touching either kills the sample.

    Geometry (docs/architecture.md, "Planner"): start (0, 0), target (20, 0),
    building x in [8, 12], y in [-4, 6], wall x in [9.5, 10.5], y in [-12, -5.5]:
    a 1.5 m gap.
    r = w dist(p, target) (+ infinite cost inside an obstacle).

    ``dist`` is the length of the shortest path to the target that goes round the
    boxes (``target_distance="geodesic"``, the default) or the straight line
    (``"euclidean"``). The paper gives only the hard constraints. With the straight
    line the receding 3 s horizon meets a saddle at the building's face: the target
    lies straight ahead, through the building, and north and south are equally bad,
    so at low noise the vehicle stops there (docs/planner-tuning.md, "Scenario
    checks"). The path length is what the deterministic optimum (and iLQG in the
    paper) minimises, so with it the gap is the noise-free choice and the noise
    alone decides whether to take it.
    """

    target_m: tuple[float, float] = (20.0, 0.0)
    """Target position (east, north) [m]."""
    target_weight: float = 1.0
    """w, weight of the distance to the target [cost / (m s)]."""
    obstacles: tuple[Box, ...] = ((8.0, 12.0, -4.0, 6.0), (9.5, 10.5, -12.0, -5.5))
    """Boxes (x_min, x_max, y_min, y_max) [m]: the building, then the wall."""
    target_distance: Literal["geodesic", "euclidean"] = "geodesic"
    """How the distance to the target is measured (see the class docstring)."""
    route_clearance_m: float = 0.7
    """The geodesic distance is that of the shortest path keeping this far from
    the boxes [m]. With none the route hugs the building's face, and a fast
    vehicle cuts its corner between two planner steps (the planner kills samples
    only at its steps). 0.7 m is the smallest clearance the scenario checks found
    safe (docs/planner-tuning.md, "Scenario checks"); it leaves a 0.1 m lane in the
    middle of the 1.5 m gap, and 0.75 m or more closes the gap to the route."""

    def __post_init__(self) -> None:
        if self.target_weight < 0.0:
            raise ValueError("target_weight must be >= 0")
        for x0, x1, y0, y1 in self.obstacles:
            if not (x0 < x1 and y0 < y1):
                raise ValueError("obstacle boxes need x_min < x_max and y_min < y_max")
        if self.target_distance not in ("geodesic", "euclidean"):
            raise ValueError("target_distance: 'geodesic' or 'euclidean'")
        if not 0.0 <= self.route_clearance_m <= 5.0:
            raise ValueError("route_clearance_m must be in [0, 5]")

    def pack(self) -> tuple[int, np.ndarray]:
        """(kind, params) for the kernels.

        Layout: tx, ty, w, n_boxes, 4 numbers per box, then the distance flag
        (DISTANCE_*) and, for the geodesic distance, x_0, y_0, 1 / step, n_x, n_y
        and the n_x * n_y grid values, x-major.
        """
        flat = [v for box in self.obstacles for v in box]
        head = [*self.target_m, self.target_weight, float(len(self.obstacles)), *flat]
        if self.target_distance == "euclidean":
            return COST_DRUNKEN, np.array([*head, DISTANCE_EUCLIDEAN], dtype=np.float64)
        x0, y0, nx, ny, grid = _geodesic_grid(
            self.target_m,
            self.obstacles,
            self.route_clearance_m,
            GEODESIC_GRID_STEP_M,
            GEODESIC_GRID_MARGIN_M,
        )
        return COST_DRUNKEN, np.concatenate(
            [
                np.array(
                    [
                        *head,
                        DISTANCE_GEODESIC,
                        x0,
                        y0,
                        1.0 / GEODESIC_GRID_STEP_M,
                        nx,
                        ny,
                    ]
                ),
                grid.ravel(),
            ]
        )

    def distance_m(self, points_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """dist(p, target) of (..., 2) points, exact (no grid) [m]."""
        pts = np.asarray(points_m, dtype=np.float64)
        if self.target_distance == "euclidean":
            return np.asarray(
                np.hypot(pts[..., 0] - self.target_m[0], pts[..., 1] - self.target_m[1])
            )
        return _geodesic_distance(
            pts, self.target_m, self.obstacles, self.route_clearance_m
        )


_VISIBILITY_SHRINK_M = 1e-6
"""Boxes shrink by this for the visibility test, so that a segment along a face or
through a corner is not blocked by rounding [m]."""


def _blocked(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], box: Box
) -> npt.NDArray[np.bool_]:
    """Whether segments a -> b ((..., 2) each) cross the open box (Liang-Barsky)."""
    e = _VISIBILITY_SHRINK_M
    x0, x1, y0, y1 = box[0] + e, box[1] - e, box[2] + e, box[3] - e
    d = b - a
    t0 = np.zeros(np.broadcast_shapes(a.shape[:-1], b.shape[:-1]))
    t1 = np.ones_like(t0)
    outside = np.zeros(t0.shape, dtype=bool)
    for p, q in (
        (-d[..., 0], a[..., 0] - x0),
        (d[..., 0], x1 - a[..., 0]),
        (-d[..., 1], a[..., 1] - y0),
        (d[..., 1], y1 - a[..., 1]),
    ):
        p, q = np.broadcast_arrays(p, q)
        flat = np.abs(p) < 1e-12
        outside |= flat & (q <= 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(flat, 0.0, q / np.where(flat, 1.0, p))
        t0 = np.where(~flat & (p < 0.0), np.maximum(t0, r), t0)
        t1 = np.where(~flat & (p > 0.0), np.minimum(t1, r), t1)
    return np.asarray(~outside & (t0 < t1))


def _inside_box(p: npt.NDArray[np.float64], box: Box) -> npt.NDArray[np.bool_]:
    x, y = p[..., 0], p[..., 1]
    return np.asarray((x > box[0]) & (x < box[1]) & (y > box[2]) & (y < box[3]))


def _route_nodes(
    target_m: tuple[float, float], obstacles: tuple[Box, ...]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The visibility graph's nodes (target, then the free box corners) and each
    node's shortest obstacle-free path length to the target (Dijkstra)."""
    corners = [
        (x, y) for x0, x1, y0, y1 in obstacles for x in (x0, x1) for y in (y0, y1)
    ]
    nodes = [tuple(target_m)] + [
        c for c in corners if not any(_inside_box(np.array(c), b) for b in obstacles)
    ]
    pts = np.array(nodes, dtype=np.float64)
    n = len(pts)
    seen = np.ones((n, n), dtype=bool)
    for box in obstacles:
        seen &= ~_blocked(pts[:, None, :], pts[None, :, :], box)
    edge = np.where(seen, np.hypot(*(pts[:, None, :] - pts[None, :, :]).T).T, np.inf)
    dist = np.full(n, np.inf)
    dist[0] = 0.0
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        k = int(np.argmin(np.where(done, np.inf, dist)))
        if not np.isfinite(dist[k]):
            break
        done[k] = True
        dist = np.minimum(dist, dist[k] + edge[k])
    return pts, dist


CLEARANCE_SLOPE = 4.0
"""Inside the clearance of a box, the geodesic distance grows by this many metres
per metre towards the box."""


def _inflate(obstacles: tuple[Box, ...], clearance_m: float) -> tuple[Box, ...]:
    c = clearance_m
    return tuple((x0 - c, x1 + c, y0 - c, y1 + c) for x0, x1, y0, y1 in obstacles)


def _geodesic_distance(
    points_m: npt.NDArray[np.float64],
    target_m: tuple[float, float],
    obstacles: tuple[Box, ...],
    clearance_m: float = 0.0,
) -> npt.NDArray[np.float64]:
    """Length of the shortest path from each point to the target that keeps
    ``clearance_m`` from every box [m].

    The path runs through the free corners of the boxes grown by the clearance.
    A point inside a grown box is first moved to the nearest point of its edge,
    and each metre of that step counts CLEARANCE_SLOPE metres: the distance rises
    steeply towards a wall, so that the planner does not cut the corners (with
    a slope of 1 it did, by 0.5 m: the vehicle grazed the building), and the
    kernels' bilinear grid stays continuous at the faces. If no node can be
    seen (grown boxes that overlap round a point) the straight line is used.
    """
    grown = _inflate(obstacles, clearance_m)
    nodes, node_dist = _route_nodes(target_m, grown)
    pts = np.array(points_m, dtype=np.float64)
    step = np.zeros(pts.shape[:-1])
    for x0, x1, y0, y1 in grown:
        inside = _inside_box(pts, (x0, x1, y0, y1))
        x, y = pts[..., 0], pts[..., 1]
        gaps = np.stack([x - x0, x1 - x, y - y0, y1 - y], axis=-1)
        face = np.argmin(gaps, axis=-1)
        moved = pts.copy()
        moved[..., 0] = np.where(face == 0, x0, np.where(face == 1, x1, x))
        moved[..., 1] = np.where(face == 2, y0, np.where(face == 3, y1, y))
        step = np.where(inside, step + CLEARANCE_SLOPE * np.min(gaps, axis=-1), step)
        pts = np.where(inside[..., None], moved, pts)
    ends = pts[..., None, :]
    seen = np.ones((*pts.shape[:-1], len(nodes)), dtype=bool)
    for box in grown:
        seen &= ~_blocked(ends, nodes, box)
    length = np.hypot(ends[..., 0] - nodes[:, 0], ends[..., 1] - nodes[:, 1])
    best = np.min(np.where(seen, length + node_dist, np.inf), axis=-1)
    straight = np.hypot(pts[..., 0] - target_m[0], pts[..., 1] - target_m[1])
    return np.asarray(step + np.where(np.isfinite(best), best, straight))


@functools.lru_cache(maxsize=8)
def _geodesic_grid(
    target_m: tuple[float, float],
    obstacles: tuple[Box, ...],
    clearance_m: float,
    step_m: float,
    margin_m: float,
) -> tuple[float, float, int, int, npt.NDArray[np.float64]]:
    """(x_0, y_0, n_x, n_y, values (n_x, n_y)) of the geodesic distance on a grid
    whose lines are multiples of step_m (so the default boxes' faces lie on them)."""
    xs = [0.0, target_m[0], *(v for b in obstacles for v in b[:2])]
    ys = [0.0, target_m[1], *(v for b in obstacles for v in b[2:])]
    x0 = math.floor((min(xs) - margin_m) / step_m) * step_m
    y0 = math.floor((min(ys) - margin_m) / step_m) * step_m
    nx = math.ceil((max(xs) + margin_m - x0) / step_m) + 1
    ny = math.ceil((max(ys) + margin_m - y0) / step_m) + 1
    gx, gy = np.meshgrid(
        x0 + step_m * np.arange(nx), y0 + step_m * np.arange(ny), indexing="ij"
    )
    grid = _geodesic_distance(
        np.stack([gx, gy], axis=-1), target_m, obstacles, clearance_m
    )
    grid.setflags(write=False)
    return x0, y0, nx, ny, grid


CostParams = (
    HoldingPatternParams
    | QuadraticCostParams
    | CatMouseParams
    | DrunkenQuadrotorParams
    | FormationTransitParams
)


SHARDABLE_COSTS: dict[
    str, type[HoldingPatternParams | QuadraticCostParams | CatMouseParams]
] = {
    "holding": HoldingPatternParams,
    "quadratic": QuadraticCostParams,
    "cat_mouse": CatMouseParams,
}
"""The costs whose every term is the same function of each vehicle (and of pairs),
so that a subset of the vehicles can be planned with them: planner shards. The
formation's slots and the drunken quadrotor's route are per vehicle."""


def cost_to_wire(
    cost: CostParams,
) -> tuple[str, dict[str, bool | int | float | str | None]]:
    """(kind name, fields) of a shardable cost, for a ShardTick.

    Raises:
        ValueError: the cost is not one of SHARDABLE_COSTS.
    """
    for name, cls in SHARDABLE_COSTS.items():
        if type(cost) is cls:
            return name, {
                f.name: getattr(cost, f.name) for f in dataclasses.fields(cost)
            }
    raise ValueError(
        f"{type(cost).__name__} cannot be planned in shards: its terms are per "
        f"vehicle (shardable: {', '.join(SHARDABLE_COSTS)})"
    )


def cost_from_wire(kind: str, fields: Mapping[str, object]) -> CostParams:
    """The cost of ``cost_to_wire``'s output; ValueError on an unknown kind or field,
    a wrong type or a value the cost refuses."""
    cls = SHARDABLE_COSTS.get(kind)
    if cls is None:
        raise ValueError(f"unknown shardable cost {kind!r}")
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(fields) - set(known)
    if unknown:
        raise ValueError(f"{kind} cost: unknown fields {sorted(unknown)}")
    for name, value in fields.items():
        wants_bool = known[name].type in (bool, "bool")
        if isinstance(value, bool) != wants_bool or not isinstance(value, int | float):
            raise ValueError(
                f"{kind} cost: {name} must be a {'bool' if wants_bool else 'number'}"
            )
    return cls(**fields)  # type: ignore[arg-type]
