"""The other shards' latest plans, turned into paths for this tick's rollouts.

A shard plans its own vehicles against every other vehicle's path over the
horizon. That path is the vehicle's latest published plan (normally the previous
tick's), moved to this tick's times and anchored at where the vehicle is now; a
vehicle with no recent plan is taken to fly on at its measured velocity. The
plans are kept in arrays, one row per vehicle, so that a tick's paths of a
thousand neighbours are a few array operations.
"""

import numpy as np
import numpy.typing as npt

from groundstation.protocol import DecodeError, DecodeFailure, Keys, ShardPlan, decode

FloatArray = npt.NDArray[np.float64]

MAX_PLAN_AGE_S = 0.5
"""A plan older than this is not used: the vehicle flies on at its velocity [s]."""


class NeighbourPlans:
    """Each vehicle's latest planned path, from the shards' ShardPlans."""

    def __init__(self) -> None:
        self._mission_id = ""
        self._clear(1)

    def _clear(self, steps: int) -> None:
        self._row: dict[str, int] = {}
        self._stamp_s = np.zeros(0)
        self._dt_s = np.ones(0)
        self._path_m = np.zeros((0, steps, 2))

    def __len__(self) -> int:
        return len(self._row)

    def observe(self, plan: ShardPlan, paths_m: FloatArray | None = None) -> None:
        """Keep the plan's paths (a newer mission forgets the older one's).

        paths_m: (n, T + 1, 2) the plan's paths as an array, if the caller has
        them already (one conversion for every shard of a process)."""
        if not plan.vehicles:
            return
        steps = len(plan.vehicles[0].path_m)
        if plan.mission_id != self._mission_id or self._path_m.shape[1] != steps:
            self._clear(steps)  # another mission or another horizon
            self._mission_id = plan.mission_id
        new = [v.vehicle_id for v in plan.vehicles if v.vehicle_id not in self._row]
        if new:
            start = len(self._row)
            self._row.update({v: start + i for i, v in enumerate(new)})
            grow = len(new)
            self._stamp_s = np.concatenate([self._stamp_s, np.full(grow, -np.inf)])
            self._dt_s = np.concatenate([self._dt_s, np.ones(grow)])
            self._path_m = np.concatenate(
                [self._path_m, np.zeros((grow, steps, 2))], axis=0
            )
        if any(len(v.path_m) != steps for v in plan.vehicles):
            return  # paths of different lengths: not one plan's
        rows = np.array([self._row[v.vehicle_id] for v in plan.vehicles])
        newer = self._stamp_s[rows] <= plan.stamp_s  # not a late plan of an older tick
        rows = rows[newer]
        self._stamp_s[rows] = plan.stamp_s
        self._dt_s[rows] = plan.dt_s
        if paths_m is None:
            paths_m = plan_paths_m(plan)
        self._path_m[rows] = paths_m[newer]

    def paths(
        self,
        vehicle_ids: list[str],
        positions_m: FloatArray,
        velocities_mps: FloatArray,
        now_s: float,
        lead_s: float,
        horizon_steps: int,
        dt_s: float,
    ) -> FloatArray:
        """(G, T + 1, 2) paths of these vehicles at now + lead_s + j dt_s, j = 0..T.

        positions_m, velocities_mps: (G, 2) where they are now; lead_s: the
        planner's latency (its plan starts then). A stored plan is resampled at
        those times (linearly, continued along its last step past its end) and
        shifted so that it starts at the vehicle's position predicted over lead_s.
        """
        steps = np.arange(horizon_steps + 1, dtype=np.float64)
        start = positions_m + velocities_mps * lead_s
        out = start[:, None, :] + velocities_mps[:, None, :] * (steps * dt_s)[:, None]
        rows = np.array([self._row.get(v, -1) for v in vehicle_ids], dtype=np.int64)
        known = rows >= 0
        if not known.any():
            return out
        age_s = np.full(len(vehicle_ids), np.inf)
        age_s[known] = now_s - self._stamp_s[rows[known]]
        use = known & (age_s >= 0.0) & (age_s <= MAX_PLAN_AGE_S)
        if not use.any():
            return out
        r = rows[use]
        taus = (age_s[use, None] + steps[None, :] * dt_s) / self._dt_s[r, None]
        resampled = _resample(self._path_m[r], taus)
        out[use] = resampled - resampled[:, :1] + start[use, None, :]
        return out


def decode_plan(keys: Keys, key: str, payload: bytes) -> ShardPlan:
    """The ShardPlan put on ``key``.

    Raises:
        DecodeError: the payload is not a ShardPlan, or names another shard than
            its key (``invalid``).
    """
    plan = decode(payload, ShardPlan)
    shard = keys.shard_of(key)
    if plan.shard != shard:
        raise DecodeError(
            DecodeFailure.INVALID, f"shard {plan.shard!r}'s plan put on {key}"
        )
    return plan


def plan_paths_m(plan: ShardPlan) -> FloatArray:
    """(n, T + 1, 2) the plan's paths (every path of a plan has T + 1 points)."""
    return np.array([v.path_m for v in plan.vehicles], dtype=np.float64)


def _resample(paths_m: FloatArray, taus: FloatArray) -> FloatArray:
    """paths_m (G, S, 2) at fractional step indices taus (G, J): linear, and
    continued along the last step past the end."""
    last = paths_m.shape[1] - 1
    if last == 0:
        return np.repeat(paths_m, taus.shape[1], axis=1)
    lo = np.clip(np.floor(taus).astype(np.int64), 0, last - 1)
    frac = (taus - lo)[..., None]
    g = np.arange(paths_m.shape[0])[:, None]
    a = paths_m[g, lo]
    b = paths_m[g, lo + 1]
    return a + (b - a) * frac
