"""ShardedPlanner: the planner mission control flies with, its vehicles planned in
shards.

Mission control's tick calls ``plan`` as it calls a PathIntegralPlanner's: the
joint state in, every vehicle's command and mean path out. Here that is one
ShardTick (every vehicle, the shard that plans it, the settings, the cost) sent to
the shards, which plan at once against the same tick, and their ShardPlans merged.
The shards are a ``ShardBackend``: ``LocalShards`` in this process (one after
another: the virtual-time bench), or ``remote.RemoteShards`` over Zenoh.

Warm starts live in the shards, by vehicle id (the planner slot copies none
between ShardedPlanners).

No shard's plan is taken on trust (``validate``): a plan that does not answer its
tick exactly is refused whole, counted and logged (once per shard), and that
shard's vehicles are planned for the tick by a shard of this process
(``FALLBACK_SHARD``), against the good shards' new paths. One bad shard never
costs the tick, or another shard's vehicles their setpoints.
"""

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import msgspec
import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import CostParams, cost_to_wire
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig, PlanOutput
from groundstation.protocol import ShardPlan, ShardTick, ShardVehicle, decode, encode
from groundstation.sharding.assign import Assignment
from groundstation.sharding.neighbours import plan_paths_m
from groundstation.sharding.validate import RefusedPlan, validated_paths_m
from groundstation.sharding.worker import ShardWorker, config_to_wire

FloatArray = npt.NDArray[np.float64]

_log = logging.getLogger(__name__)

FALLBACK_SHARD = "gs-fallback"
"""The shard of this process that plans the vehicles of a refused plan."""


class ShardBackend(Protocol):
    """Where the shards run."""

    def live_shards(self) -> list[str]:
        """The shards that can plan now."""
        ...

    def plan(self, tick: ShardTick) -> dict[str, ShardPlan]:
        """Send the tick to its shards; their plans, by shard, as they came back
        before the tick's deadline (a missing shard is missing)."""
        ...

    def reset(self) -> None:
        """A new mission: the shards forget their warm starts."""
        ...


@dataclass
class ShardStats:
    """What the shards of the last replan did."""

    replan_ms: dict[str, float] = field(default_factory=dict)
    """Each shard's own replan time [ms]."""
    ess: dict[str, float] = field(default_factory=dict)
    members: dict[str, int] = field(default_factory=dict)
    neighbour_pairs: dict[str, int] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    """Shards assigned vehicles that did not answer in time."""
    refused: dict[str, str] = field(default_factory=dict)
    """Shards whose plan was refused, with the reason (their vehicles were
    planned by FALLBACK_SHARD)."""


class Refusals:
    """The shard plans refused, counted by shard over the process's life. A shard
    is logged when its plans start being refused and when one is taken again, not
    at every tick it is refused. Shared by the ShardedPlanners of one factory."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count: dict[str, int] = {}
        self._refusing: set[str] = set()

    def refused(self, shard: str, tick: int, reason: str) -> None:
        with self._lock:
            self._count[shard] = self._count.get(shard, 0) + 1
            first = shard not in self._refusing
            self._refusing.add(shard)
        if first:
            _log.warning(
                "tick %d: refused shard %s's plan: %s; this process plans its "
                "vehicles until it sends a plan that answers its tick",
                tick,
                shard,
                reason,
            )

    def accepted(self, shard: str, tick: int) -> None:
        with self._lock:
            if shard not in self._refusing:
                return
            self._refusing.discard(shard)
            count = self._count[shard]
        _log.warning(
            "tick %d: shard %s's plan taken again (%d refused so far)",
            tick,
            shard,
            count,
        )

    def by_shard(self) -> dict[str, int]:
        """Plans refused so far, by shard."""
        with self._lock:
            return dict(self._count)


class ShardedPlanner:
    """A planner over shards, with the PathIntegralPlanner interface mission
    control uses (``mission.planning.Planner``)."""

    def __init__(
        self,
        config: PlannerConfig,
        vehicle_ids: Sequence[str],
        cost: CostParams,
        backend: ShardBackend,
        assignment: Assignment,
        mission_id: Callable[[], str] = lambda: "",
        clock_s: Callable[[], float] = time.time,
        fence: Callable[[], tuple[int, str]] = lambda: (0, ""),
        on_stats: Callable[[ShardStats], None] | None = None,
        refusals: Refusals | None = None,
    ) -> None:
        cost_to_wire(cost)  # refuses a cost that cannot be sharded, now
        self.refusals = refusals or Refusals()
        self._fallback = ShardWorker(FALLBACK_SHARD)
        self._on_stats = on_stats
        self._config = config
        self._ids = list(vehicle_ids)
        self._cost = cost
        self._backend = backend
        self._assignment = assignment
        self._mission_id = mission_id
        self._clock_s = clock_s
        self._fence = fence
        self._world: list[float] = []
        self._tick = 0
        self.last_stats = ShardStats()
        self._path = np.zeros((len(self._ids), config.horizon_steps + 1, 2))
        self._command = np.zeros((len(self._ids), 2))

    # -- the PathIntegralPlanner interface mission control uses ------------------

    @property
    def config(self) -> PlannerConfig:
        return self._config

    @property
    def num_vehicles(self) -> int:
        return len(self._ids)

    @property
    def cost(self) -> CostParams:
        return self._cost

    def set_cost(self, cost: CostParams) -> None:
        cost_to_wire(cost)
        self._cost = cost

    def set_world_state(self, world: npt.ArrayLike) -> None:
        arr = np.asarray(world, dtype=np.float64).ravel()
        if not np.isfinite(arr).all():
            raise ValueError("world state must be finite")
        self._world = [float(x) for x in arr]

    def reset(self) -> None:
        self._tick = 0
        self._backend.reset()
        self._fallback.reset()

    def warm_up(self) -> None:
        """Load the kernels here too (the shards warm up their own): this process
        plans when no shard is alive."""
        PathIntegralPlanner(self._config, len(self._ids), cost=self._cost).warm_up()

    def plan(
        self,
        positions_m: npt.ArrayLike,
        velocities_mps: npt.ArrayLike,
        num_samples: int | None = None,
    ) -> PlanOutput:
        """One replan of every vehicle, in its shard; a vehicle whose shard did
        not answer gets a NaN command (mission control sends it nothing)."""
        started = time.perf_counter()
        p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 2)
        v = np.asarray(velocities_mps, dtype=np.float64).reshape(-1, 2)
        if p.shape[0] != len(self._ids) or v.shape != p.shape:
            raise ValueError(f"need ({len(self._ids)}, 2) positions and velocities")
        if not (np.isfinite(p).all() and np.isfinite(v).all()):
            raise ValueError("positions and velocities must be finite")
        n = self._config.num_samples if num_samples is None else int(num_samples)
        if not 1 <= n <= self._config.num_samples:
            raise ValueError(f"num_samples must be in [1, {self._config.num_samples}]")
        live = self._backend.live_shards()
        if not live:
            raise RuntimeError("no planner shard is alive")
        self._assignment.update(self._ids, p, live)
        tick = self._tick_message(p, v, n)
        plans = self._backend.plan(tick)
        self._tick += 1
        return self._merge(tick, plans, p, started)

    # -- internals -----------------------------------------------------------------

    def _tick_message(self, p: FloatArray, v: FloatArray, n: int) -> ShardTick:
        of = self._assignment.of
        kind, cost = cost_to_wire(self._cost)
        epoch, leader = self._fence()
        return ShardTick(
            seq=self._tick,
            stamp_s=self._clock_s(),
            tick=self._tick,
            mission_id=self._mission_id(),
            leader_epoch=epoch,
            leader_id=leader,
            shards=list(self._assignment.shards),
            num_samples=n,
            config=config_to_wire(self._config),
            cost_kind=kind,
            cost=cost,
            world=self._world,
            vehicles=[
                ShardVehicle(
                    vehicle_id=vehicle_id,
                    shard=of[vehicle_id],
                    position_m=(float(p[i, 0]), float(p[i, 1])),
                    velocity_mps=(float(v[i, 0]), float(v[i, 1])),
                )
                for i, vehicle_id in enumerate(self._ids)
            ],
        )

    def _merge(
        self,
        tick: ShardTick,
        plans: Mapping[str, ShardPlan],
        p: FloatArray,
        started: float,
    ) -> PlanOutput:
        row = {vehicle_id: i for i, vehicle_id in enumerate(self._ids)}
        self._command[:] = math.nan
        self._path[:] = p[:, None, :]
        answered = np.zeros(len(self._ids), dtype=bool)
        stats = ShardStats()
        ess: list[float] = []
        state_cost = 0.0
        good: list[tuple[ShardPlan, FloatArray]] = []
        for shard, plan in plans.items():
            try:
                paths_m = validated_paths_m(
                    plan,
                    tick,
                    shard,
                    horizon_steps=self._config.horizon_steps,
                    dt_s=self._config.dt_s,
                )
            except RefusedPlan as exc:
                stats.refused[shard] = str(exc)
                self.refusals.refused(shard, tick.tick, str(exc))
                continue
            self.refusals.accepted(shard, tick.tick)
            good.append((plan, paths_m))
        if stats.refused:
            fallback = self._fallback_plan(tick, set(stats.refused), good)
            if fallback is not None:
                good.append(fallback)
        for plan, paths_m in good:
            for planned, path_m in zip(plan.vehicles, paths_m, strict=True):
                i = row[planned.vehicle_id]  # validated: one of this tick's
                self._command[i] = planned.command_mps
                self._path[i] = path_m
                answered[i] = True
            stats.replan_ms[plan.shard] = plan.replan_ms
            stats.ess[plan.shard] = plan.ess
            stats.members[plan.shard] = len(plan.vehicles)
            stats.neighbour_pairs[plan.shard] = plan.neighbour_pairs
            ess.append(plan.ess)
            state_cost += plan.state_cost
        assigned = set(self._assignment.of.values())
        stats.missing = tuple(
            sorted(assigned - set(stats.replan_ms) - set(stats.refused))
        )
        if stats.missing:
            _log.warning(
                "tick %d: no plan in time from shard(s) %s: %d vehicles get no "
                "setpoint this tick",
                tick.tick,
                ", ".join(stats.missing),
                int(np.count_nonzero(~answered)),
            )
        self.last_stats = stats
        if self._on_stats is not None:
            self._on_stats(stats)
        return PlanOutput(
            velocity_command_mps=self._command.copy(),
            mean_path_m=self._path.copy(),
            first_control_mps2=np.zeros((len(self._ids), 2)),
            ess=float(np.median(ess)) if ess else 0.0,
            cost_min=math.nan,
            state_cost=state_cost,
            num_samples=tick.num_samples,
            horizon_steps=self._config.horizon_steps,
            tick=tick.tick,
            compute_time_s=time.perf_counter() - started,
            withheld_rows=tuple(int(i) for i in np.flatnonzero(~answered)),
        )

    def _fallback_plan(
        self,
        tick: ShardTick,
        refused: set[str],
        good: Sequence[tuple[ShardPlan, FloatArray]],
    ) -> tuple[ShardPlan, FloatArray] | None:
        """The refused shards' vehicles planned here, against the good plans of
        this tick; None if that failed too (they then get no setpoint)."""
        theirs = msgspec.structs.replace(
            tick,
            shards=[*tick.shards, FALLBACK_SHARD],
            vehicles=[
                msgspec.structs.replace(v, shard=FALLBACK_SHARD)
                if v.shard in refused
                else v
                for v in tick.vehicles
            ],
        )
        worker = self._fallback
        worker.expect(theirs)
        for plan, paths_m in good:
            worker.observe(plan, paths_m)
        try:
            mine = worker.plan(theirs)
        except ValueError as exc:
            _log.error("tick %d: the fallback shard cannot plan: %s", tick.tick, exc)
            return None
        if mine is None:
            return None
        return mine, plan_paths_m(mine)


class LocalShards:
    """Shards in this process, planned one after another; every plan goes through
    the wire encoding (so its bytes are those a network would carry, and counted)."""

    def __init__(self, shards: Sequence[str]) -> None:
        if not shards:
            raise ValueError("need at least one shard")
        self._workers = {s: ShardWorker(s) for s in shards}
        self.bytes_sent = 0
        """Bytes of every ShardTick (once: it is put once) and ShardPlan."""
        self.cpu_ms: dict[str, list[float]] = {s: [] for s in shards}
        """Each shard's CPU time per tick [ms]: the process's, all its threads,
        while the shard planned (nothing else runs meanwhile)."""

    @property
    def workers(self) -> Mapping[str, ShardWorker]:
        return self._workers

    def live_shards(self) -> list[str]:
        return list(self._workers)

    def plan(self, tick: ShardTick) -> dict[str, ShardPlan]:
        payload = encode(tick)
        self.bytes_sent += len(payload)
        received = decode(payload, ShardTick)
        plans: dict[str, ShardPlan] = {}
        for shard, worker in self._workers.items():
            cpu_s = time.process_time()
            plan = worker.plan(received)
            if plan is None:
                continue
            self.cpu_ms[shard].append((time.process_time() - cpu_s) * 1e3)
            try:
                out = encode(plan)
            except ValueError as exc:
                raise ValueError(
                    f"shard {shard} cannot send its plan of {len(plan.vehicles)} "
                    f"vehicles ({exc}): plan them in more shards"
                ) from None
            self.bytes_sent += len(out)
            plans[shard] = decode(out, ShardPlan)
        for plan in plans.values():  # every shard subscribes to every plan
            one_horizon = len({len(v.path_m) for v in plan.vehicles}) == 1
            paths_m = plan_paths_m(plan) if one_horizon else None
            for worker in self._workers.values():
                worker.observe(plan, paths_m)
        return plans

    def reset(self) -> None:
        for worker in self._workers.values():
            worker.reset()


class ShardedFactory:
    """A planner factory for mission control: ShardedPlanners over one backend,
    sharing one assignment. Mission control builds them with the vehicles' ids
    (``by_vehicle_ids``: the shards keep state by id); called like any factory,
    with a count, it plans for anonymous ids (the warm-up)."""

    def __init__(
        self,
        backend: ShardBackend,
        mission_id: Callable[[], str] = lambda: "",
        clock_s: Callable[[], float] = time.time,
        fence: Callable[[], tuple[int, str]] = lambda: (0, ""),
        mode: Literal["exact", "swarm"] | None = None,
        keep_history: bool = False,
    ) -> None:
        self.backend = backend
        self.assignment = Assignment()
        self.refusals = Refusals()
        """The shard plans its planners refused, by shard."""
        self.history: list[ShardStats] = []
        """With keep_history, every replan's ShardStats, oldest first (benches)."""
        self._keep_history = keep_history
        self._mode = mode
        self._mission_id = mission_id
        self._clock_s = clock_s
        self._fence = fence

    def by_vehicle_ids(
        self, config: PlannerConfig, vehicle_ids: Sequence[str], cost: CostParams
    ) -> ShardedPlanner | PathIntegralPlanner:
        """A ShardedPlanner; for a cost that cannot be sharded (per-vehicle terms:
        the formation, the drunken quadrotor), a PathIntegralPlanner here."""
        if self._mode is not None:
            config = dataclasses.replace(config, mode=self._mode)
        try:
            cost_to_wire(cost)
        except ValueError as exc:
            _log.info("planning in this process: %s", exc)
            return PathIntegralPlanner(config, len(vehicle_ids), cost=cost)
        return ShardedPlanner(
            config,
            vehicle_ids,
            cost,
            self.backend,
            self.assignment,
            mission_id=self._mission_id,
            clock_s=self._clock_s,
            fence=self._fence,
            on_stats=self.history.append if self._keep_history else None,
            refusals=self.refusals,
        )

    def __call__(
        self, config: PlannerConfig, num_vehicles: int, cost: CostParams
    ) -> ShardedPlanner | PathIntegralPlanner:
        return self.by_vehicle_ids(config, [f"v{i}" for i in range(num_vehicles)], cost)
