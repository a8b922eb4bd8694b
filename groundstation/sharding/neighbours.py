"""The other shards' latest plans, turned into paths for this tick's rollouts.

A shard plans its own vehicles against every other vehicle's path over the
horizon. That path is the vehicle's latest published plan (normally the previous
tick's), moved to this tick's times and anchored at where the vehicle is now; a
vehicle with no recent plan is taken to fly on at its measured velocity.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from groundstation.protocol import ShardPlan

FloatArray = npt.NDArray[np.float64]

MAX_PLAN_AGE_S = 0.5
"""A plan older than this is not used: the vehicle flies on at its velocity [s]."""


@dataclass(frozen=True)
class _Stored:
    stamp_s: float
    dt_s: float
    path_m: FloatArray
    """(T + 1, 2) from the plan's start."""


class NeighbourPlans:
    """Each vehicle's latest planned path, from the shards' ShardPlans."""

    def __init__(self) -> None:
        self._plans: dict[str, _Stored] = {}
        self._mission_id = ""

    def __len__(self) -> int:
        return len(self._plans)

    def observe(self, plan: ShardPlan) -> None:
        """Keep the plan's paths (a newer mission forgets the older one's)."""
        if plan.mission_id != self._mission_id:
            self._plans.clear()
            self._mission_id = plan.mission_id
        for planned in plan.vehicles:
            old = self._plans.get(planned.vehicle_id)
            if old is not None and old.stamp_s > plan.stamp_s:
                continue  # a late plan of an older tick
            self._plans[planned.vehicle_id] = _Stored(
                plan.stamp_s, plan.dt_s, np.asarray(planned.path_m, dtype=np.float64)
            )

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
        g = len(vehicle_ids)
        steps = np.arange(horizon_steps + 1, dtype=np.float64)
        start = positions_m + velocities_mps * lead_s
        out = start[:, None, :] + velocities_mps[:, None, :] * (steps * dt_s)[:, None]
        for row, vehicle_id in enumerate(vehicle_ids):
            stored = self._plans.get(vehicle_id)
            if stored is None or not 0.0 <= now_s - stored.stamp_s <= MAX_PLAN_AGE_S:
                continue
            taus = ((now_s - stored.stamp_s) + steps * dt_s) / stored.dt_s
            path = _resample(stored.path_m, taus)
            out[row] = path - path[0] + start[row]
        return out.reshape(g, horizon_steps + 1, 2)


def _resample(path_m: FloatArray, taus: FloatArray) -> FloatArray:
    """path_m (T + 1, 2) at fractional step indices taus (linear, extrapolated)."""
    last = path_m.shape[0] - 1
    if last == 0:
        return np.repeat(path_m, taus.shape[0], axis=0)
    lo = np.clip(np.floor(taus).astype(np.int64), 0, last - 1)
    frac = (taus - lo)[:, None]
    return path_m[lo] + (path_m[lo + 1] - path_m[lo]) * frac
