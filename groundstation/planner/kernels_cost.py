"""Numba kernels, part 2: the scenarios' state costs, evaluated on blocks of lanes.

A scenario's state cost is a ``*_block`` function that adds r(x) of each of LANES
sampled joint states to a lane accumulator, in float32, plus (if the scenario has a
world that moves inside the rollouts, as the mouse does) an ``advance_*`` function.
``block_state_cost`` and ``block_advance_world`` dispatch on the cost code; adding a
scenario adds a branch there and leaves the samplers untouched.

Block shapes: px, py, vx, vy (M, LANES) f32; world (W, LANES) f32; out (M, LANES) f32,
the cost of each vehicle. Pair terms come from a pair list (P, 2) int64 of (i, j):
``both = 0`` adds a pair's cost to vehicle i only (the exact mode: the sum over
vehicles is r), ``both = 1`` to both (the swarm mode's per-vehicle local costs).
A hard constraint adds KILL to a lane; the samplers turn a path cost at or above
KILLED into +inf (a killed particle, zero weight).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from groundstation.planner.kernels_math import LANES, exp32, rsqrt32

COST_HOLDING = 0
"""r_HP; params: (vmin_mps, vmax_mps, radius_m, c_hit, min_distance_m)."""
COST_QUADRATIC = 1
"""r = q_p |p|^2 + q_v |v|^2 summed over vehicles; params: (q_p, q_v)."""
COST_CAT_MOUSE = 2
"""r_CM = r_HP + w sum_i |p_i - p_mouse|; params: r_HP's five, vmax_mouse, w;
world rows: mouse east, north, and two scratch rows."""
COST_DRUNKEN = 3
"""w |p - target| + kill inside boxes; params: tx, ty, w, n_boxes, then per box
(x_min, x_max, y_min, y_max)."""

WORLD_ROWS = 4
"""Rows of the per-lane world state (the mouse needs four)."""
KILL = np.float32(1e30)
KILLED = 1e29

_F_TINY = np.float32(1e-30)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def holding_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
) -> None:
    """Add r_HP's terms to each vehicle's lane costs (see the module docstring)."""
    vmin = np.float32(params[0])
    vmax = np.float32(params[1])
    radius = np.float32(params[2])
    c_hit = np.float32(params[3])
    dmin2 = np.float32(params[4] * params[4])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            v2 = max(vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln], _F_TINY)
            p2 = max(px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln], _F_TINY)
            speed = v2 * rsqrt32(v2)
            dist = p2 * rsqrt32(p2)
            out[i, ln] += (
                exp32(speed - vmax) + exp32(vmin - speed) + exp32(dist - radius)
            )
    for q in range(n_pairs):
        i = pairs[q, 0]
        k = pairs[q, 1]
        for ln in range(LANES):
            dx = px[i, ln] - px[k, ln]
            dy = py[i, ln] - py[k, ln]
            d2 = max(dx * dx + dy * dy, dmin2)
            c = c_hit * rsqrt32(d2)
            out[i, ln] += c
            out[k, ln] += both * c


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def quadratic_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add q_p |p_i|^2 + q_v |v_i|^2 to each vehicle's lane costs."""
    q_p = np.float32(params[0])
    q_v = np.float32(params[1])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            out[i, ln] += q_p * (
                px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln]
            ) + q_v * (vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln])


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def mouse_distance_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    world: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add w |p_i - p_mouse| to each cat's lane costs."""
    w = np.float32(params[6])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            dx = px[i, ln] - world[0, ln]
            dy = py[i, ln] - world[1, ln]
            d2 = max(dx * dx + dy * dy, _F_TINY)
            out[i, ln] += w * d2 * rsqrt32(d2)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def advance_mouse(
    params: np.ndarray, px: np.ndarray, py: np.ndarray, world: np.ndarray, dt: float
) -> None:
    """Move the mouse of each lane one step by its flee law, from the sampled cats.

    v_mouse = vmax_mouse f / |f|, f = sum_i (p_mouse - p_i) / |p_mouse - p_i|^2: away
    from the cats, weighted by closeness (the paper's formula points towards them; a
    fleeing mouse needs this sign).
    """
    vm = np.float32(params[5] * dt)
    for ln in range(LANES):
        world[2, ln] = 0.0
        world[3, ln] = 0.0
    for i in range(px.shape[0]):
        for ln in range(LANES):
            dx = world[0, ln] - px[i, ln]
            dy = world[1, ln] - py[i, ln]
            inv = np.float32(1.0) / max(dx * dx + dy * dy, _F_TINY)
            world[2, ln] += dx * inv
            world[3, ln] += dy * inv
    for ln in range(LANES):
        f2 = max(world[2, ln] * world[2, ln] + world[3, ln] * world[3, ln], _F_TINY)
        g = vm * rsqrt32(f2)
        world[0, ln] += g * world[2, ln]
        world[1, ln] += g * world[3, ln]


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def drunken_block(
    params: np.ndarray, px: np.ndarray, py: np.ndarray, out: np.ndarray
) -> None:
    """Add w |p_i - target| and KILL for a vehicle inside any box."""
    tx = np.float32(params[0])
    ty = np.float32(params[1])
    w = np.float32(params[2])
    n_boxes = int(params[3])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            dx = px[i, ln] - tx
            dy = py[i, ln] - ty
            d2 = max(dx * dx + dy * dy, _F_TINY)
            out[i, ln] += w * d2 * rsqrt32(d2)
        for b in range(n_boxes):
            x0 = np.float32(params[4 + 4 * b])
            x1 = np.float32(params[5 + 4 * b])
            y0 = np.float32(params[6 + 4 * b])
            y1 = np.float32(params[7 + 4 * b])
            for ln in range(LANES):
                x = px[i, ln]
                y = py[i, ln]
                inside = (x > x0) & (x < x1) & (y > y0) & (y < y1)
                out[i, ln] += KILL * np.float32(inside)


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def block_state_cost(
    kind: int,
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    world: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
) -> None:
    """Add the state cost of every vehicle and lane to out: the scenario dispatch.

    kind: COST_*; params: (P,) packed f64; shapes in the module docstring.
    A new scenario adds a branch here; the samplers do not change.
    """
    if kind == COST_HOLDING:
        holding_block(params, px, py, vx, vy, pairs, n_pairs, both, out)
    elif kind == COST_CAT_MOUSE:
        holding_block(params, px, py, vx, vy, pairs, n_pairs, both, out)
        mouse_distance_block(params, px, py, world, out)
    elif kind == COST_DRUNKEN:
        drunken_block(params, px, py, out)
    else:
        quadratic_block(params, px, py, vx, vy, out)


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def block_advance_world(
    kind: int,
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    world: np.ndarray,
    dt: float,
) -> None:
    """Advance the scenario's moving world one step (the mouse); others: no-op."""
    if kind == COST_CAT_MOUSE:
        advance_mouse(params, px, py, world, dt)


@njit(cache=True, nogil=True)
def state_cost(kind: int, params: np.ndarray, p: np.ndarray, v: np.ndarray) -> float:
    """State cost r(x) of one joint state.

    kind: COST_HOLDING or COST_QUADRATIC; params: (P,) packed (see costs.py)
    p, v: (M, 2) positions [m] and velocities [m/s]
    """
    m_count = p.shape[0]
    total = 0.0
    if kind == COST_HOLDING:
        vmin = params[0]
        vmax = params[1]
        radius = params[2]
        c_hit = params[3]
        dmin = params[4]
        for i in range(m_count):
            speed = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            dist = math.sqrt(p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1])
            total += math.exp(speed - vmax) + math.exp(vmin - speed)
            total += math.exp(dist - radius)
            for j in range(i + 1, m_count):
                dx = p[i, 0] - p[j, 0]
                dy = p[i, 1] - p[j, 1]
                d = max(math.sqrt(dx * dx + dy * dy), dmin)
                total += c_hit / d
    else:
        q_p = params[0]
        q_v = params[1]
        for i in range(m_count):
            total += q_p * (p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1])
            total += q_v * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
    return total


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def state_cost32(
    kind: int,
    params: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    world0: np.ndarray,
    pairs: np.ndarray,
    scratch_state: np.ndarray,
    scratch_world: np.ndarray,
    scratch_out: np.ndarray,
) -> float:
    """r(x) of one joint state through the samplers' float32 block code.

    p, v: (M, 2) f64; world0: (W,) f64 world state; pairs: (P, 2) all pairs;
    scratch_state (4, M, LANES), scratch_world (W, LANES), scratch_out (M, LANES) f32.
    Killed states return +inf.
    """
    m_count = p.shape[0]
    for m in range(m_count):
        for ln in range(LANES):
            scratch_state[0, m, ln] = p[m, 0]
            scratch_state[1, m, ln] = p[m, 1]
            scratch_state[2, m, ln] = v[m, 0]
            scratch_state[3, m, ln] = v[m, 1]
            scratch_out[m, ln] = 0.0
    for w in range(world0.shape[0]):
        for ln in range(LANES):
            scratch_world[w, ln] = world0[w]
    block_state_cost(
        kind,
        params,
        scratch_state[0],
        scratch_state[1],
        scratch_state[2],
        scratch_state[3],
        scratch_world,
        pairs,
        pairs.shape[0],
        np.float32(0.0),
        scratch_out,
    )
    total = 0.0
    for m in range(m_count):
        total += scratch_out[m, 0]
    return total if total < KILLED else np.inf
