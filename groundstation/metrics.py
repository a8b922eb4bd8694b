"""Ring metrics of a holding pattern, for the demo report, the tuning and the tests.

Pure numpy. Every function takes a time series of horizontal positions of shape
(T, M, 2) (T samples in time, M vehicles, east and north in metres, origin at the
holding point) and reduces it to one float. Pick the window (for example the last
20 s) by slicing the time axis before calling.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = [
    "angular_gap_cv",
    "min_separation_m",
    "radius_mean_m",
    "radius_std_m",
    "ring_metrics",
]


def _as_series(positions_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
    arr = np.asarray(positions_m, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"positions must have shape (T, M, 2), got {arr.shape}")
    return arr


def radius_mean_m(positions_m: npt.ArrayLike) -> float:
    """Mean distance from the origin, over every vehicle and every time sample [m].

    ``mean_{t,i} |p_i(t)|``.
    """
    arr = _as_series(positions_m)
    return float(np.mean(np.hypot(arr[..., 0], arr[..., 1])))


def radius_std_m(positions_m: npt.ArrayLike) -> float:
    """Std of the distance from the origin, pooled over vehicles and time [m].

    ``std_{t,i} |p_i(t)|`` (population std): it is small only if every vehicle stays
    at the same radius as every other, all the time [m].
    """
    arr = _as_series(positions_m)
    return float(np.std(np.hypot(arr[..., 0], arr[..., 1])))


def angular_gap_cv(positions_m: npt.ArrayLike) -> float:
    """Coefficient of variation of the angular gaps between neighbours, time-averaged.

    At each time sample the M bearings ``atan2(north, east)`` around the origin are
    sorted; the M gaps between consecutive bearings (the last one wrapping around,
    so they sum to 2 pi) have a population standard deviation ``s`` and a mean
    ``2 pi / M``; the CV at that time is ``s / (2 pi / M)``. Returns the mean CV over
    time: 0 for vehicles equally spaced around the origin, about 1 for random
    bearings. 0 for a single vehicle.
    """
    arr = _as_series(positions_m)
    m = arr.shape[1]
    if m == 1:
        return 0.0
    bearings = np.sort(np.arctan2(arr[..., 1], arr[..., 0]), axis=1)
    gaps = np.diff(bearings, axis=1, append=bearings[:, :1] + 2.0 * np.pi)
    cv = np.std(gaps, axis=1) / (2.0 * np.pi / m)
    return float(np.mean(cv))


def min_separation_m(
    positions_m: npt.ArrayLike, groups: npt.ArrayLike | None = None
) -> float:
    """Smallest horizontal distance between any two vehicles at any time sample [m].

    ``min_{t, i<j} |p_i(t) - p_j(t)|``; ``inf`` for a single vehicle. groups: (M,)
    a label per vehicle (a planner shard); only pairs of different labels count
    (the separation across shard borders). Computed a few time samples at a
    time, so a thousand vehicles need tens of MB, not the whole (T, M^2) array.
    """
    arr = _as_series(positions_m)
    m = arr.shape[1]
    i, j = np.triu_indices(m, k=1)
    if groups is not None:
        labels = np.asarray(groups)
        apart = labels[i] != labels[j]
        i, j = i[apart], j[apart]
    if i.size == 0:
        return float("inf")
    step = max(1, _PAIR_BLOCK // i.size)
    best = float("inf")
    for t0 in range(0, arr.shape[0], step):
        block = arr[t0 : t0 + step]
        diff = block[:, i, :] - block[:, j, :]
        best = min(best, float(np.min(np.hypot(diff[..., 0], diff[..., 1]))))
    return best


_PAIR_BLOCK = 2_000_000
"""Pair distances computed at once by min_separation_m (32 MB of differences)."""


def ring_metrics(
    positions_m: npt.ArrayLike, window_samples: int | None = None
) -> dict[str, float]:
    """The four ring metrics; the radius and gap metrics over the last window.

    Args:
        positions_m: (T, M, 2) positions [m].
        window_samples: how many of the last time samples the radius and gap
            metrics use (None: all); ``min_separation_m`` always uses every sample.

    Returns:
        ``radius_mean_m``, ``radius_std_m``, ``angular_gap_cv``, ``min_separation_m``.
    """
    arr = _as_series(positions_m)
    window = arr if window_samples is None else arr[-max(1, window_samples) :]
    return {
        "radius_mean_m": radius_mean_m(window),
        "radius_std_m": radius_std_m(window),
        "angular_gap_cv": angular_gap_cv(window),
        "min_separation_m": min_separation_m(arr),
    }
