"""Verdicts on flown paths: the drunken route, the cat-and-mouse outcome, the ring.

Pure numpy on recorded positions, reusing the mission report's metrics
(``metrics.ring_metrics``, the scenarios' ``metrics``), so that a bench run and a
live mission are judged alike. Used by ``scenario_checks``; tested on hand-made
paths.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import DrunkenQuadrotorParams
from groundstation.scenarios.cat_mouse import surround_metrics
from groundstation.scenarios.drunken import route_metrics

FloatArray = npt.NDArray[np.float64]

ESCAPE_DISTANCE_M = 15.0
"""The mouse has escaped once the mean cat-to-mouse distance exceeds this [m]
(held, the cats keep it at about 7.7 m)."""
ARRIVED_WITHIN_M = 1.5
"""A drunken-quadrotor run has arrived within this of the target [m]."""


def _densify(path_m: FloatArray, step_m: float = 0.05) -> FloatArray:
    """The path's samples and points every step_m along each segment between them."""
    if path_m.shape[0] < 2:
        return path_m
    pieces = []
    for a, b in itertools.pairwise(path_m):
        steps = max(1, math.ceil(float(np.hypot(*(b - a))) / step_m))
        pieces.append(
            a + np.linspace(0.0, 1.0, steps, endpoint=False)[:, None] * (b - a)
        )
    pieces.append(path_m[-1:])
    return np.concatenate(pieces)


def classify_route(
    path_m: npt.ArrayLike,
    params: DrunkenQuadrotorParams | None = None,
    period_s: float = 1.0 / 15.0,
) -> dict[str, Any]:
    """The drunken quadrotor's route from its flown path.

    ``crashed`` if the path enters an obstacle (the segments between samples are
    checked every 5 cm); else the scenario's route (``drunken.route_metrics``): ``gap``
    if it first crosses the wall's line x = 10 m between the wall and the
    building, ``around`` if elsewhere, and ``stalled`` if it never crosses.

    Args:
        path_m: (T, 2) positions [m].
        params: the scenario (default geometry).
        period_s: time between samples [s].

    Returns:
        ``route``; ``arrived`` (within ARRIVED_WITHIN_M of the target at the end,
        not crashed); ``final_distance_to_target_m``; ``min_clearance_m`` (closest
        approach to an obstacle, 0 inside one); ``side`` (``north`` or ``south``
        of the target where it crossed x = 10 m, None if it did not).
    """
    geometry = params or DrunkenQuadrotorParams()
    p = np.asarray(path_m, dtype=np.float64).reshape(-1, 2)
    target = np.asarray(geometry.target_m)
    final = float(np.hypot(*(p[-1] - target)))
    dense = _densify(p)
    clearance = math.inf
    for x0, x1, y0, y1 in geometry.obstacles:
        dx = np.maximum(np.maximum(x0 - dense[:, 0], dense[:, 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - dense[:, 1], dense[:, 1] - y1), 0.0)
        clearance = min(clearance, float(np.min(np.hypot(dx, dy))))
    crashed = clearance <= 0.0
    route = str(route_metrics(p)["route"])
    crossing = np.nonzero((p[:-1, 0] < 10.0) & (p[1:, 0] >= 10.0))[0]
    side = None
    if crossing.size:
        side = "north" if p[crossing[0], 1] > target[1] else "south"
    return {
        "route": "crashed" if crashed else {"none": "stalled"}.get(route, route),
        "arrived": bool(final <= ARRIVED_WITHIN_M and not crashed),
        "final_distance_to_target_m": final,
        "min_clearance_m": clearance,
        "side": side,
    }


def classify_surround(
    cats_m: npt.ArrayLike, mouse_m: npt.ArrayLike, period_s: float = 1.0 / 15.0
) -> dict[str, Any]:
    """Whether the cats held the mouse, from their paths.

    ``mouse_inside_fraction`` and ``mean_cat_mouse_distance_m`` are the
    scenario's (``cat_mouse.surround_metrics``: inside = no angular gap of pi or
    more between the cats seen from the mouse). ``escaped``: the mean
    cat-to-mouse distance exceeded ESCAPE_DISTANCE_M at some time;
    ``surrounded``: not escaped and inside most of the time (fraction >= 0.5);
    else ``chased``.

    Args:
        cats_m: (T, M, 2) cat positions [m]; mouse_m: (T, 2) mouse positions [m].
        period_s: time between samples [s].
    """
    cats = np.asarray(cats_m, dtype=np.float64)
    mouse = np.asarray(mouse_m, dtype=np.float64).reshape(-1, 1, 2)
    report = surround_metrics(cats, mouse[:, 0, :])
    distance = np.mean(np.hypot(*np.moveaxis(cats - mouse, -1, 0)), axis=1)
    over = np.nonzero(distance > ESCAPE_DISTANCE_M)[0]
    escaped = bool(over.size)
    inside = float(report["mouse_inside_fraction"])
    outcome = "escaped" if escaped else ("surrounded" if inside >= 0.5 else "chased")
    return {
        "outcome": outcome,
        "mouse_inside_fraction": inside,
        "mean_cat_mouse_distance_m": float(report["mean_cat_mouse_distance_m"]),
        "max_mean_cat_mouse_distance_m": float(np.max(distance)),
        "escaped_at_s": float(over[0] * period_s) if escaped else None,
    }


def ring_limits(radius_m: float) -> dict[str, tuple[float, float]]:
    """The holding pattern's ring band, scaled with d: radius in [6/7, 10/7] d,
    radius std below d / 7, gap CV below 0.35, separation at least 1.5 m (d = 7: the
    band of ``tuning.RING_LIMITS``)."""
    return {
        "radius_mean_m": (radius_m * 6.0 / 7.0, radius_m * 10.0 / 7.0),
        "radius_std_m": (0.0, radius_m / 7.0),
        "angular_gap_cv": (0.0, 0.35),
        "min_separation_m": (1.5, math.inf),
    }


def is_ring(values: dict[str, float], radius_m: float) -> bool:
    """Every ring metric inside ``ring_limits(radius_m)`` (NaN fails)."""
    return all(
        lo <= values.get(name, math.nan) <= hi
        for name, (lo, hi) in ring_limits(radius_m).items()
    )
