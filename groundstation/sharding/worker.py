"""One planner shard: a ShardTick in, the ShardPlan of its vehicles out.

Pure: no I/O, no threads. The shard keeps a PathIntegralPlanner for its current
vehicles, rebuilt when they change (the warm start of each vehicle that stays is
carried over, by id) or when the planner settings change; every other vehicle of
the tick is a neighbour, planned against by its latest published plan
(``NeighbourPlans``, fed with every shard's ShardPlan, this one's included).

A plan heard from another shard is kept only as far as the newest tick allows:
its mission, no later tick or stamp, rows only for the vehicles that tick assigns
to the shard that sent it, paths of the tick's horizon. So a shard that lies
cannot wipe the table (another mission, another horizon), grow it with ids of its
own making, or put paths on the other shards' vehicles.
"""

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import msgspec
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


@dataclass(frozen=True)
class _Expected:
    """What the newest tick allows of a heard plan."""

    mission_id: str
    tick: int
    stamp_s: float
    points: int
    shard_of: dict[str, str]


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
        self._expected: _Expected | None = None
        self.rows_ignored = 0
        """Rows of heard plans not kept: another mission, a later tick, a vehicle
        not assigned to the plan's shard, a path of another horizon."""

    @property
    def members(self) -> tuple[str, ...]:
        return self._members

    def expect(self, tick: ShardTick) -> None:
        """The newest tick: what ``observe`` keeps of the plans heard after it
        (``plan`` calls it; the shard's process calls it before it hands over the
        plans it heard meanwhile)."""
        try:
            points = planner_config_of(tick, 0).horizon_steps + 1
        except (TypeError, ValueError):
            return  # plan() refuses this tick, and says why
        self._expected = _Expected(
            tick.mission_id,
            tick.tick,
            tick.stamp_s,
            points,
            {v.vehicle_id: v.shard for v in tick.vehicles},
        )

    def observe(
        self, plan: ShardPlan, paths_m: npt.NDArray[np.float64] | None = None
    ) -> None:
        """A shard's plan (any shard's): the neighbours' paths of later ticks, as
        far as the newest tick allows (module docstring). paths_m: its paths as
        an array, when the caller has converted them."""
        expected = self._expected
        if (
            expected is None
            or plan.mission_id != expected.mission_id
            or plan.tick > expected.tick
            or plan.stamp_s > expected.stamp_s
        ):
            self.rows_ignored += len(plan.vehicles)
            return
        keep = [
            i
            for i, v in enumerate(plan.vehicles)
            if expected.shard_of.get(v.vehicle_id) == plan.shard
            and len(v.path_m) == expected.points
        ]
        self.rows_ignored += len(plan.vehicles) - len(keep)
        if not keep:
            return
        if len(keep) < len(plan.vehicles):
            plan = msgspec.structs.replace(
                plan, vehicles=[plan.vehicles[i] for i in keep]
            )
            paths_m = None if paths_m is None else paths_m[keep]
        self.neighbour_plans.observe(plan, paths_m)

    def reset(self) -> None:
        """Forget the planner and the plans (a new mission)."""
        self._planner = None
        self._members = ()
        self._expected = None
        self.neighbour_plans = NeighbourPlans()

    def plan(self, tick: ShardTick) -> ShardPlan | None:
        """Plan this shard's vehicles of the tick; None if it has none.

        Raises:
            ValueError: the tick's settings or cost are invalid, or it names this
                shard twice.
        """
        started = time.perf_counter()
        self.expect(tick)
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
