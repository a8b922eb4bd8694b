"""The mission's planner, rebuilt off the tick when its set of vehicles changes.

A vehicle that leaves the flying set (it landed, went to a failsafe, lost its link)
or joins it needs a planner of another size. ``PlannerSlot`` builds that planner on
its own thread and swaps it in at the start of a tick, copying the importance
control (the warm start) of every vehicle that stays; until then the tick keeps
planning with the planner it has (``PlanTick`` stands a departed vehicle in at its
last state). Only the planner loop's thread calls ``acquire``, so the planner is
never touched by two threads.
"""

import concurrent.futures
import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import CostParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig, PlanOutput
from groundstation.scenarios import get_scenario, scenario_names

_log = logging.getLogger(__name__)


class Planner(Protocol):
    """What a mission flies with: a PathIntegralPlanner, or the sharded planner
    (``groundstation.sharding``) with the same interface."""

    @property
    def config(self) -> PlannerConfig: ...

    @property
    def num_vehicles(self) -> int: ...

    def plan(
        self,
        positions_m: npt.ArrayLike,
        velocities_mps: npt.ArrayLike,
        num_samples: int | None = None,
    ) -> PlanOutput: ...

    def set_cost(self, cost: CostParams) -> None: ...

    def set_world_state(self, world: npt.ArrayLike) -> None: ...

    def warm_up(self) -> None: ...


PlannerFactory = Callable[[PlannerConfig, int, CostParams], Planner]
"""(the scenario's tuned config, number of vehicles, cost) → an unwarmed planner."""


def planner_factory_for(mode: Literal["exact", "swarm"] = "exact") -> PlannerFactory:
    """Planners with the scenario's own settings in ``exact`` or ``swarm`` mode."""
    if mode not in ("exact", "swarm"):
        raise ValueError(f"unknown planner mode {mode!r}: exact or swarm")

    def factory(
        config: PlannerConfig, num_vehicles: int, cost: CostParams
    ) -> PathIntegralPlanner:
        return PathIntegralPlanner(
            dataclasses.replace(config, mode=mode), num_vehicles, cost=cost
        )

    return factory


default_planner_factory = planner_factory_for("exact")


def build_planner(
    factory: PlannerFactory,
    config: PlannerConfig,
    members: tuple[str, ...],
    cost: CostParams,
) -> Planner:
    """The factory's planner for these vehicles: with their ids where the factory
    takes them (``by_vehicle_ids``: the sharded planner keeps state by id), else
    with their count."""
    by_ids = getattr(factory, "by_vehicle_ids", None)
    if by_ids is not None:
        return by_ids(config, members, cost)  # type: ignore[no-any-return]
    return factory(config, len(members), cost)


def warm_up_planners(factory: PlannerFactory = default_planner_factory) -> None:
    """Compile (or load from numba's cache) the kernels of every scenario's planner.

    Each scenario plans once on dummy data at its smallest vehicle count (at least
    three where it allows them), so that the first mission does not compile.
    """
    for name in scenario_names():
        scenario = get_scenario(name)
        count = max(scenario.min_vehicles, min(3, scenario.max_vehicles or 3))
        params = scenario.default_params(count)
        planned = scenario.planned_count(count)
        planner = factory(
            scenario.planner_config(0), planned, scenario.cost(params, planned)
        )
        planner.warm_up()


@dataclass(frozen=True)
class ActivePlanner:
    planner: Planner
    members: tuple[str, ...]
    """The vehicles of its rows, in order."""
    cost_version: int
    """The mission parameters' version its cost was made from."""


Build = Callable[[], Planner]


class InlineExecutor(concurrent.futures.Executor):
    """Runs each job at once on the caller's thread: for virtual time, where there
    is no wall time to wait (planner rebuilds, command queries)."""

    def submit(
        self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any
    ) -> "concurrent.futures.Future[Any]":
        future: concurrent.futures.Future[Any] = concurrent.futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


class PlannerSlot:
    """One mission's current planner and, at most, one being built."""

    def __init__(self, executor: concurrent.futures.Executor | None = None) -> None:
        self._executor: concurrent.futures.Executor = (
            executor
            if executor is not None
            else concurrent.futures.ThreadPoolExecutor(
                max_workers=1, thread_name_prefix="planner-build"
            )
        )
        self._active: ActivePlanner | None = None
        self._pending: (
            tuple[tuple[str, ...], int, concurrent.futures.Future[Planner]] | None
        ) = None
        self.swaps = 0
        """Planners swapped in since the last reset."""

    def reset(self) -> None:
        """Forget the planner (a new mission); a build in flight is dropped."""
        self._active = None
        self._pending = None
        self.swaps = 0

    @property
    def active(self) -> ActivePlanner | None:
        return self._active

    def acquire(
        self, members: tuple[str, ...], cost_version: int, build: Build
    ) -> ActivePlanner | None:
        """The planner to plan with at this tick boundary.

        Swaps in a finished build; asks for a build when ``members`` differ from
        the active planner's and none is under way for them. Returns the active
        planner (perhaps for other members: the caller stands in or leaves out
        the difference), or None before the mission's first planner is ready.
        """
        pending = self._pending
        if pending is not None and pending[2].done():
            self._pending = None
            self._swap_in(*pending)
        active = self._active
        if (active is None or active.members != members) and (
            self._pending is None or self._pending[0] != members
        ):
            self._pending = (members, cost_version, self._executor.submit(build))
            pending = self._pending
            if pending[2].done():  # an executor that runs at once (virtual time)
                self._pending = None
                self._swap_in(*pending)
        return self._active

    def set_cost(self, cost: CostParams, cost_version: int) -> None:
        """Swap the active planner's cost (takes effect at its next plan)."""
        active = self._active
        if active is None:
            return
        active.planner.set_cost(cost)
        self._active = dataclasses.replace(active, cost_version=cost_version)

    def close(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)

    def _swap_in(
        self,
        members: tuple[str, ...],
        cost_version: int,
        future: concurrent.futures.Future[Planner],
    ) -> None:
        try:
            planner = future.result()
        except Exception:
            _log.exception("planner build for %d vehicles failed", len(members))
            return
        old = self._active
        if old is not None:
            carry_warm_start(old.planner, old.members, planner, members)
        self._active = ActivePlanner(planner, members, cost_version)
        self.swaps += 1


def carry_warm_start(
    old: Planner,
    old_members: tuple[str, ...],
    new: Planner,
    new_members: tuple[str, ...],
) -> int:
    """Copy the importance control of the vehicles in both; returns how many.

    Nothing is copied when the horizons differ or no vehicle stays (the new
    planner then starts from its configured prior), nor between planners that
    are not PathIntegralPlanners (the sharded planner's shards keep each
    vehicle's warm start themselves).
    """
    if not (
        isinstance(old, PathIntegralPlanner) and isinstance(new, PathIntegralPlanner)
    ):
        return 0
    u_old = old.importance_control
    u_new = new.importance_control
    if u_old.shape[0] != u_new.shape[0]:
        return 0
    index = {v: i for i, v in enumerate(old_members)}
    kept = [(j, index[v]) for j, v in enumerate(new_members) if v in index]
    if not kept:
        return 0
    rows_new = np.array([j for j, _ in kept])
    rows_old = np.array([i for _, i in kept])
    u_new[:, rows_new] = u_old[:, rows_old]
    new.set_importance_control(u_new)
    return len(kept)
