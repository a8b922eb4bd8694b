"""What a shard's plan must be before anything of it is used.

A shard process holds a credential that lets it put plans on its own key, and
nothing more: the ground station and the other shards take none of its plan on
trust. A plan is used only when it answers the tick it names, plans exactly the
vehicles that tick assigned to its shard (each once), and every path has the
tick's horizon + 1 points at its step (every number of a ShardPlan is finite and
bounded, or it does not decode). Anything else is refused whole, with
the reason: the ground station then plans that shard's vehicles itself for the
tick (``planner.ShardedPlanner``), and the other shards keep none of it as a
neighbour's path (``worker.ShardWorker.observe``).
"""

import math
from collections import Counter

import numpy as np
import numpy.typing as npt

from groundstation.protocol import ShardPlan, ShardTick

__all__ = ["RefusedPlan", "shard_members", "validated_paths_m"]


class RefusedPlan(ValueError):
    """A shard's plan that cannot be used; the message says why."""


def shard_members(tick: ShardTick, shard: str) -> set[str]:
    """The vehicles the tick assigns to the shard."""
    return {v.vehicle_id for v in tick.vehicles if v.shard == shard}


def validated_paths_m(
    plan: ShardPlan, tick: ShardTick, shard: str, *, horizon_steps: int, dt_s: float
) -> npt.NDArray[np.float64]:
    """The (n, horizon_steps + 1, 2) paths of the shard's plan of this tick, in
    the plan's order, once it is found fit to use.

    horizon_steps, dt_s: the planner's settings the tick was sent with.

    Raises:
        RefusedPlan: why the plan cannot be used.
    """
    if plan.shard != shard:
        raise RefusedPlan(f"it names shard {plan.shard!r}")
    if plan.mission_id != tick.mission_id or plan.tick != tick.tick:
        raise RefusedPlan(
            f"it answers tick {plan.tick} of mission {plan.mission_id!r}, not tick "
            f"{tick.tick} of {tick.mission_id!r}"
        )
    if not math.isclose(plan.dt_s, dt_s, rel_tol=1e-9):
        raise RefusedPlan(f"its step is {plan.dt_s} s, not {dt_s} s")
    ids = [v.vehicle_id for v in plan.vehicles]
    twice = sorted(v for v, n in Counter(ids).items() if n > 1)
    if twice:
        raise RefusedPlan(f"it plans {_few(twice)} more than once")
    expected = shard_members(tick, shard)
    foreign = sorted(set(ids) - expected)
    if foreign:
        raise RefusedPlan(f"it plans {_few(foreign)}, not assigned to it")
    missing = sorted(expected - set(ids))
    if missing:
        raise RefusedPlan(f"it leaves out {_few(missing)}")
    points = horizon_steps + 1
    for planned in plan.vehicles:
        if len(planned.path_m) != points:
            raise RefusedPlan(
                f"{planned.vehicle_id}'s path has {len(planned.path_m)} points, "
                f"not {points}"
            )
    paths_m = np.array([v.path_m for v in plan.vehicles], dtype=np.float64)
    return paths_m.reshape(len(ids), points, 2)


def _few(ids: list[str], shown: int = 3) -> str:
    head = ", ".join(ids[:shown])
    return head if len(ids) <= shown else f"{head} and {len(ids) - shown} more"
