"""A shard that lies costs nothing but its own plan: the ground station refuses a
plan that does not answer its tick exactly and plans that shard's vehicles
itself; the other shards keep nothing of it that the tick does not allow."""

import itertools
import logging
from collections.abc import Callable

import msgspec
import numpy as np
import pytest

from groundstation.planner.costs import HoldingPatternParams, cost_to_wire
from groundstation.planner.mppi import PlannerConfig
from groundstation.protocol import ShardPlan, ShardPlanned, ShardTick, ShardVehicle
from groundstation.sharding.planner import (
    FALLBACK_SHARD,
    LocalShards,
    ShardedFactory,
    ShardedPlanner,
)
from groundstation.sharding.validate import RefusedPlan, validated_paths_m
from groundstation.sharding.worker import ShardWorker, config_to_wire

CONFIG = PlannerConfig(num_samples=256, horizon_steps=8, seed=3, temperature=0.2)
IDS = [f"uav-{i}" for i in range(6)]
BAD = "1"

Corrupt = Callable[[ShardPlan, ShardTick], ShardPlan]


def ring(m: int, radius_m: float) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    return np.stack([np.cos(a), np.sin(a)], axis=1) * radius_m


class Lying(LocalShards):
    """Two shards; shard BAD's plan is corrupted after every shard saw the honest
    ones (as if only the ground station heard the lie)."""

    def __init__(self, corrupt: Corrupt) -> None:
        super().__init__(["0", BAD])
        self._corrupt = corrupt

    def plan(self, tick: ShardTick) -> dict[str, ShardPlan]:
        plans = super().plan(tick)
        if BAD in plans:
            plans[BAD] = self._corrupt(plans[BAD], tick)
        return plans


def planner(backend: LocalShards) -> tuple[ShardedFactory, ShardedPlanner]:
    ticks = itertools.count()
    factory = ShardedFactory(
        backend,
        mission_id=lambda: "m",
        clock_s=lambda: 100.0 + next(ticks) / 15.0,  # the same ages in every run
    )
    sharded = factory.by_vehicle_ids(CONFIG, IDS, HoldingPatternParams())
    assert isinstance(sharded, ShardedPlanner)
    return factory, sharded


def short_path(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    first = plan.vehicles[0]
    cut = msgspec.structs.replace(first, path_m=first.path_m[:3])
    return msgspec.structs.replace(plan, vehicles=[cut, *plan.vehicles[1:]])


def foreign_vehicle(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    victim = next(v for v in tick.vehicles if v.shard != BAD)
    fake = ShardPlanned(
        vehicle_id=victim.vehicle_id,
        command_mps=(3.0, 3.0),
        path_m=[(0.0, 0.0)] * (CONFIG.horizon_steps + 1),
    )
    return msgspec.structs.replace(plan, vehicles=[*plan.vehicles, fake])


def missing_vehicle(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    return msgspec.structs.replace(plan, vehicles=plan.vehicles[1:])


def twice(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    return msgspec.structs.replace(plan, vehicles=[*plan.vehicles, plan.vehicles[0]])


def other_mission(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    return msgspec.structs.replace(plan, mission_id="not-m")


def other_step(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    return msgspec.structs.replace(plan, dt_s=plan.dt_s * 2.0)


def thousand_ids(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    path = [(0.0, 0.0)] * (CONFIG.horizon_steps + 1)
    made_up = [
        ShardPlanned(vehicle_id=f"ghost-{i}", command_mps=(0.0, 0.0), path_m=path)
        for i in range(1024 - len(plan.vehicles))
    ]
    return msgspec.structs.replace(plan, vehicles=[*plan.vehicles, *made_up])


LIES: dict[str, tuple[Corrupt, str]] = {
    "short path": (short_path, "points, not 9"),
    "foreign vehicle": (foreign_vehicle, "not assigned to it"),
    "missing vehicle": (missing_vehicle, "leaves out"),
    "twice": (twice, "more than once"),
    "other mission": (other_mission, "mission 'not-m'"),
    "other step": (other_step, "its step is"),
    "1024 ids": (thousand_ids, "not assigned to it"),
}


@pytest.mark.parametrize("lie", list(LIES))
def test_a_bad_plan_costs_its_shard_the_tick_and_nothing_else(lie, caplog) -> None:
    corrupt, reason = LIES[lie]
    p, v = ring(6, 5.0), np.zeros((6, 2))
    _, honest = planner(LocalShards(["0", BAD]))
    factory, lied_to = planner(Lying(corrupt))
    caplog.set_level(logging.WARNING, logger="groundstation.sharding.planner")
    for _ in range(3):
        want = honest.plan(p, v)
        got = lied_to.plan(p, v)  # never raises
        stats = lied_to.last_stats
        assert set(stats.refused) == {BAD}
        assert reason in stats.refused[BAD]
        assert stats.missing == ()
        assert got.withheld_rows == ()
        assert np.isfinite(got.velocity_command_mps).all()
        assert np.isfinite(got.mean_path_m).all()
        # the good shard's vehicles fly the good shard's plan, untouched by the lie
        good = [i for i, vid in enumerate(IDS) if factory.assignment.of[vid] == "0"]
        np.testing.assert_array_equal(
            got.velocity_command_mps[good], want.velocity_command_mps[good]
        )
        assert set(stats.members) == {"0", FALLBACK_SHARD}
        assert stats.members[FALLBACK_SHARD] == len(IDS) - len(good)
    assert factory.refusals.by_shard() == {BAD: 3}
    said = [r for r in caplog.records if "refused shard 1's plan" in r.getMessage()]
    assert len(said) == 1, "a shard refused every tick is logged once"


def test_a_shard_that_answers_again_is_taken_again_and_said_so(caplog) -> None:
    lying = [True]

    def sometimes(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
        return short_path(plan, tick) if lying[0] else plan

    p, v = ring(6, 5.0), np.zeros((6, 2))
    factory, sharded = planner(Lying(sometimes))
    caplog.set_level(logging.WARNING, logger="groundstation.sharding.planner")
    sharded.plan(p, v)
    lying[0] = False
    sharded.plan(p, v)
    assert sharded.last_stats.refused == {}
    assert set(sharded.last_stats.members) == {"0", BAD}
    lying[0] = True
    sharded.plan(p, v)
    messages = [r.getMessage() for r in caplog.records]
    assert [m.split(": ", 1)[1][:22] for m in messages] == [
        "refused shard 1's plan",
        "shard 1's plan taken a",
        "refused shard 1's plan",
    ]
    assert factory.refusals.by_shard() == {BAD: 2}


def test_the_fallback_plans_against_the_good_shards_paths() -> None:
    p, v = ring(6, 5.0), np.zeros((6, 2))
    _, sharded = planner(Lying(short_path))
    for _ in range(2):
        sharded.plan(p, v)
    assert sharded.last_stats.neighbour_pairs[FALLBACK_SHARD] > 0


def test_a_good_plan_passes_and_its_paths_come_back_in_order() -> None:
    worker = ShardWorker("a")
    tick = _tick()
    plan = worker.plan(tick)
    assert plan is not None
    paths = validated_paths_m(
        plan, tick, "a", horizon_steps=CONFIG.horizon_steps, dt_s=CONFIG.dt_s
    )
    assert paths.shape == (2, CONFIG.horizon_steps + 1, 2)
    np.testing.assert_array_equal(paths[1], np.array(plan.vehicles[1].path_m))
    with pytest.raises(RefusedPlan, match="names shard 'a'"):
        validated_paths_m(
            plan, tick, "b", horizon_steps=CONFIG.horizon_steps, dt_s=CONFIG.dt_s
        )
    with pytest.raises(RefusedPlan, match="answers tick 0"):
        validated_paths_m(
            plan,
            msgspec.structs.replace(tick, tick=1),
            "a",
            horizon_steps=CONFIG.horizon_steps,
            dt_s=CONFIG.dt_s,
        )


# -- what a shard keeps of the plans it hears -----------------------------------


def _tick(n: int = 0, mission: str = "m") -> ShardTick:
    kind, cost = cost_to_wire(HoldingPatternParams())
    return ShardTick(
        seq=n,
        stamp_s=100.0 + n / 15.0,
        tick=n,
        mission_id=mission,
        shards=["a", "b"],
        num_samples=64,
        config=config_to_wire(CONFIG),
        cost_kind=kind,
        cost=cost,
        vehicles=[
            ShardVehicle(
                vehicle_id=f"uav-{i}",
                shard="a" if i < 2 else "b",
                position_m=(float(x), float(y)),
                velocity_mps=(0.0, 0.0),
            )
            for i, (x, y) in enumerate(ring(4, 5.0))
        ],
    )


def test_a_heard_plan_keeps_rows_only_for_its_shards_vehicles() -> None:
    tick = _tick()
    a, b = ShardWorker("a"), ShardWorker("b")
    honest = b.plan(tick)
    assert honest is not None
    a.plan(tick)
    theirs = {v.vehicle_id for v in tick.vehicles if v.shard == "b"}
    mine = next(v.vehicle_id for v in tick.vehicles if v.shard == "a")
    path = [(0.0, 0.0)] * (CONFIG.horizon_steps + 1)
    lie = msgspec.structs.replace(
        honest,
        vehicles=[
            *honest.vehicles,
            ShardPlanned(vehicle_id=mine, command_mps=(0.0, 0.0), path_m=path),
            *(
                ShardPlanned(
                    vehicle_id=f"ghost-{i}", command_mps=(0.0, 0.0), path_m=path
                )
                for i in range(1000)
            ),
        ],
    )
    a.observe(lie)
    assert len(a.neighbour_plans) == len(theirs)  # b's own two, nothing else
    assert a.rows_ignored == 1001


@pytest.mark.parametrize(
    "change",
    [
        {"mission_id": "wipe"},
        {"tick": 5},
        {"stamp_s": 1.0e6},
    ],
    ids=["another mission", "a later tick", "a later stamp"],
)
def test_a_heard_plan_the_tick_does_not_allow_changes_nothing(change) -> None:
    tick = _tick()
    a, b = ShardWorker("a"), ShardWorker("b")
    honest = b.plan(tick)
    assert honest is not None
    a.plan(tick)
    a.observe(honest)
    kept = len(a.neighbour_plans)
    assert kept == 2
    a.observe(msgspec.structs.replace(honest, **change))
    assert len(a.neighbour_plans) == kept
    assert a.rows_ignored == len(honest.vehicles)
    short = [msgspec.structs.replace(v, path_m=v.path_m[:2]) for v in honest.vehicles]
    a.observe(msgspec.structs.replace(honest, vehicles=short))  # another horizon
    assert len(a.neighbour_plans) == kept
