"""One planner shard: a ShardTick in, the ShardPlan of its vehicles out.

Pure: no I/O, no threads. The shard keeps a PathIntegralPlanner for its current
vehicles, rebuilt when they change (the warm start of each vehicle that stays is
carried over, by id) or when the planner settings change; every other vehicle of
the tick is a neighbour, planned against by its latest published plan
(``NeighbourPlans``, fed with every shard's ShardPlan, this one's included).
"""

import dataclasses
import time
from typing import Any

import numpy as np
import numpy.typing as npt

from groundstation.mission.planning import carry_warm_start
from groundstation.planner.costs import CostParams, cost_from_wire
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.protocol import ShardPlan, ShardPlanned, ShardTick
from groundstation.sharding.neighbours import NeighbourPlans

_SEED_STRIDE = 1_000_003
"""Shard i plans with seed + i * this: the shards draw independent noise, and
shard 0 draws the centralized planner's."""


def planner_config_of(tick: ShardTick, shard_index: int) -> PlannerConfig:
    """The tick's PlannerConfig, seeded for the shard; ValueError if invalid."""
    fields = dict(tick.config)
    known = {f.name for f in dataclasses.fields(PlannerConfig)}
    unknown = set(fields) - known
    if unknown:
        raise ValueError(f"unknown planner settings {sorted(unknown)}")
    config = PlannerConfig(**fields)  # type: ignore[arg-type]
    seed = (config.seed + shard_index * _SEED_STRIDE) % 2**63
    return dataclasses.replace(config, seed=seed)


def config_to_wire(config: PlannerConfig) -> dict[str, Any]:
    return dataclasses.asdict(config)


class ShardWorker:
    """The planner of one shard."""

    def __init__(self, shard: str) -> None:
        self.shard = shard
        self.neighbour_plans = NeighbourPlans()
        self._planner: PathIntegralPlanner | None = None
        self._members: tuple[str, ...] = ()
        self._config: PlannerConfig | None = None
        self._cost: CostParams | None = None
        self._mission_id = ""

    @property
    def members(self) -> tuple[str, ...]:
        return self._members

    def observe(
        self, plan: ShardPlan, paths_m: npt.NDArray[np.float64] | None = None
    ) -> None:
        """A shard's plan (any shard's): the neighbours' paths of later ticks
        (paths_m: its paths as an array, when the caller has converted them)."""
        self.neighbour_plans.observe(plan, paths_m)

    def reset(self) -> None:
        """Forget the planner and the plans (a new mission)."""
        self._planner = None
        self._members = ()
        self.neighbour_plans = NeighbourPlans()

    def plan(self, tick: ShardTick) -> ShardPlan | None:
        """Plan this shard's vehicles of the tick; None if it has none.

        Raises:
            ValueError: the tick's settings or cost are invalid, or it names this
                shard twice.
        """
        started = time.perf_counter()
        if self.shard not in tick.shards:
            return None
        if tick.mission_id != self._mission_id:
            # a new mission starts cold (the neighbours' plans keep to their own
            # mission: NeighbourPlans drops another mission's)
            self._planner = None
            self._members = ()
            self._mission_id = tick.mission_id
        members = [v for v in tick.vehicles if v.shard == self.shard]
        if not members:
            return None
        config = planner_config_of(tick, tick.shards.index(self.shard))
        cost = cost_from_wire(tick.cost_kind, tick.cost)
        planner = self._planner_for(tuple(v.vehicle_id for v in members), config, cost)
        planner.set_world_state(tick.world)
        others = [v for v in tick.vehicles if v.shard != self.shard]
        if others:
            planner.set_neighbours(
                self.neighbour_plans.paths(
                    [v.vehicle_id for v in others],
                    np.array([v.position_m for v in others], dtype=np.float64),
                    np.array([v.velocity_mps for v in others], dtype=np.float64),
                    tick.stamp_s,
                    config.latency_s,
                    config.horizon_steps,
                    config.dt_s,
                )
            )
        else:
            planner.set_neighbours(None)
        out = planner.plan(
            np.array([v.position_m for v in members], dtype=np.float64),
            np.array([v.velocity_mps for v in members], dtype=np.float64),
            num_samples=max(1, min(tick.num_samples, config.num_samples)),
        )
        commands = out.velocity_command_mps
        paths = out.mean_path_m
        return ShardPlan(
            seq=tick.tick,
            stamp_s=tick.stamp_s,
            tick=tick.tick,
            mission_id=tick.mission_id,
            shard=self.shard,
            dt_s=config.dt_s,
            vehicles=[
                ShardPlanned(
                    vehicle_id=v.vehicle_id,
                    command_mps=(float(commands[i, 0]), float(commands[i, 1])),
                    path_m=list(map(tuple, paths[i].tolist())),
                )
                for i, v in enumerate(members)
            ],
            replan_ms=(time.perf_counter() - started) * 1e3,
            ess=float(out.ess),
            state_cost=float(np.clip(out.state_cost, -1e9, 1e9)),
            num_samples=out.num_samples,
            neighbours=len(others),
            neighbour_pairs=planner.num_neighbour_pairs,
        )

    def _planner_for(
        self, members: tuple[str, ...], config: PlannerConfig, cost: CostParams
    ) -> PathIntegralPlanner:
        planner = self._planner
        if planner is None or members != self._members or config != self._config:
            fresh = PathIntegralPlanner(config, len(members), cost=cost)
            if planner is not None and config == self._config:
                carry_warm_start(planner, self._members, fresh, members)
            self._planner, self._members, self._config = fresh, members, config
            self._cost = cost
            return fresh
        if cost != self._cost:
            planner.set_cost(cost)
            self._cost = cost
        return planner
