"""Collisions: vehicle against vehicle, against box obstacles, and hard landings.

A collision is a crash. The kernels here only detect and record; the swarm kernel
turns a crash into a fall (motors off) and the ground into the resting place.
"""

from __future__ import annotations

import math

from simulator.kernels.jit import F64, I64, kernel
from simulator.kernels.layout import (
    EV_KIND,
    EV_OTHER,
    EV_PD,
    EV_PE,
    EV_PN,
    EV_SPEED,
    EV_TIME,
    EV_VEHICLE,
    PX,
    PY,
    PZ,
)


@kernel
def record_event(
    ev_int: I64,
    ev_float: F64,
    ev_count: I64,
    kind: int,
    vehicle: int,
    other: int,
    t_s: float,
    x: F64,
    speed_mps: float,
) -> None:
    """Append one event to the buffers; events beyond their capacity are dropped.

    ev_int: (E, 3) kind, vehicle, other. ev_float: (E, 5) time, NED position, speed.
    ev_count: (2,) events written, events dropped.
    """
    k = ev_count[0]
    if k >= ev_int.shape[0]:
        ev_count[1] += 1
        return
    ev_int[k, EV_KIND] = kind
    ev_int[k, EV_VEHICLE] = vehicle
    ev_int[k, EV_OTHER] = other
    ev_float[k, EV_TIME] = t_s
    ev_float[k, EV_PN] = x[PX]
    ev_float[k, EV_PE] = x[PY]
    ev_float[k, EV_PD] = x[PZ]
    ev_float[k, EV_SPEED] = speed_mps
    ev_count[0] = k + 1


@kernel
def box_hit(x: F64, boxes: F64, radius_m: float) -> int:
    """Index of the first box within ``radius_m`` of the vehicle, or -1.

    x: (13,) state row. boxes: (B, 6) NED ``min_n, min_e, min_d, max_n, max_e,
    max_d`` [m].
    """
    r2 = radius_m * radius_m
    for b in range(boxes.shape[0]):
        d2 = 0.0
        for j in range(3):
            c = x[PX + j]
            lo = boxes[b, j]
            hi = boxes[b, 3 + j]
            if c < lo:
                d2 += (lo - c) * (lo - c)
            elif c > hi:
                d2 += (c - hi) * (c - hi)
        if d2 < r2:
            return b
    return -1


@kernel
def distance_sq(state: F64, i: int, j: int) -> float:
    """Squared distance between vehicles ``i`` and ``j`` [m²]."""
    dn = state[i, PX] - state[j, PX]
    de = state[i, PY] - state[j, PY]
    dd = state[i, PZ] - state[j, PZ]
    d2: float = dn * dn + de * de + dd * dd
    return d2


@kernel
def speed_of(x: F64) -> float:
    """Ground speed of a state row: the norm of the body velocity [m/s]."""
    return math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8])


@kernel
def sort_by_north(order: I64, state: F64) -> None:
    """Insertion-sort the vehicle indices ``order`` (N,) by north position.

    Between two steps the order barely changes, so this is close to O(N).
    """
    for a in range(1, order.shape[0]):
        k = order[a]
        key = state[k, PX]
        b = a - 1
        while b >= 0 and state[order[b], PX] > key:
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = k
