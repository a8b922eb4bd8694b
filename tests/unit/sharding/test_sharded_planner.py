"""The sharded planner in one process: assignment, neighbours' paths, one shard as
the centralized planner, the pair cost across a shard border."""

import dataclasses

import numpy as np
import pytest

from groundstation.planner.costs import (
    FormationTransitParams,
    HoldingPatternParams,
    cost_from_wire,
    cost_to_wire,
)
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.protocol import ShardPlan, ShardPlanned
from groundstation.sharding.assign import Assignment, bisect
from groundstation.sharding.neighbours import NeighbourPlans
from groundstation.sharding.planner import LocalShards, ShardedFactory

CONFIG = PlannerConfig(num_samples=256, horizon_steps=8, seed=3, temperature=0.2)


def ring(m: int, radius_m: float) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    return np.stack([np.cos(a), np.sin(a)], axis=1) * radius_m


def test_bisection_balances_the_shards_and_keeps_neighbours_together():
    ids = [f"uav-{i:03d}" for i in range(100)]
    p = ring(100, 100.0)
    of = bisect(ids, p, ["a", "b", "c", "d", "e", "f", "g"])
    counts = sorted(list(of.values()).count(s) for s in "abcdefg")
    assert counts[-1] - counts[0] <= 1
    assert sum(counts) == 100
    # compact: ring neighbours share a shard except at the borders (one arc each)
    borders = sum(of[ids[i]] != of[ids[(i + 1) % 100]] for i in range(100))
    assert borders == 7
    assert bisect(ids, p, list("abcdefg")) == of  # deterministic


def test_bisection_refuses_what_it_cannot_assign():
    with pytest.raises(ValueError, match="no shard"):
        bisect(["a"], np.zeros((1, 2)), [])
    with pytest.raises(ValueError, match="repeated shard"):
        bisect(["a"], np.zeros((1, 2)), ["s", "s"])
    with pytest.raises(ValueError, match="positions"):
        bisect(["a", "b"], np.zeros((1, 2)), ["s"])


def test_the_assignment_is_redrawn_only_when_vehicles_or_shards_change():
    assignment = Assignment()
    ids = ["a", "b", "c", "d"]
    p = ring(4, 10.0)
    assert assignment.update(ids, p, ["1", "0"])
    assert not assignment.update(ids, p[::-1].copy(), ["0", "1"])  # moved: kept
    assert assignment.update(ids, p, ["0"])  # a shard went
    assert set(assignment.of.values()) == {"0"}
    assert assignment.update([*ids, "e"], ring(5, 10.0), ["0"])  # a vehicle came
    assert assignment.changes == 3


def test_a_neighbours_plan_is_moved_to_this_tick_and_anchored_where_it_is():
    plans = NeighbourPlans()
    path = [(float(t), 0.0) for t in range(9)]  # 1 m per step of 0.1 s: 10 m/s
    plans.observe(
        ShardPlan(
            seq=0,
            stamp_s=100.0,
            tick=0,
            mission_id="m",
            shard="0",
            dt_s=0.1,
            vehicles=[
                ShardPlanned(vehicle_id="a", command_mps=(10.0, 0.0), path_m=path)
            ],
            replan_ms=1.0,
            ess=10.0,
            state_cost=0.0,
            num_samples=10,
            neighbours=0,
            neighbour_pairs=0,
        )
    )
    now = 100.1  # one step later: the plan's index 1 is now
    got = plans.paths(
        ["a", "b"],
        np.array([[1.5, 2.0], [0.0, 0.0]]),
        np.array([[10.0, 0.0], [0.0, 1.0]]),
        now,
        0.0,
        8,
        0.1,
    )
    assert got.shape == (2, 9, 2)
    # a: the plan from index 1 on, shifted to start at its measured 1.5, 2.0
    np.testing.assert_allclose(got[0, :, 0], 1.5 + np.arange(9.0), atol=1e-9)
    np.testing.assert_allclose(got[0, :, 1], 2.0)
    # b has no plan: straight on at its velocity
    np.testing.assert_allclose(got[1, :, 1], 0.1 * np.arange(9.0), atol=1e-12)
    # a plan older than MAX_PLAN_AGE_S is not used
    stale = plans.paths(["a"], np.zeros((1, 2)), np.zeros((1, 2)), 101.0, 0.0, 8, 0.1)
    np.testing.assert_allclose(stale, 0.0)


def test_one_shard_is_the_centralized_planner_exactly():
    cost = HoldingPatternParams()
    p = ring(6, 5.0)
    v = np.zeros((6, 2))
    central = PathIntegralPlanner(CONFIG, 6, cost=cost)
    factory = ShardedFactory(LocalShards(["0"]), mission_id=lambda: "m")
    sharded = factory.by_vehicle_ids(CONFIG, [f"uav-{i}" for i in range(6)], cost)
    for _ in range(3):
        a = central.plan(p, v)
        b = sharded.plan(p, v)
        np.testing.assert_array_equal(a.velocity_command_mps, b.velocity_command_mps)
        np.testing.assert_array_equal(a.mean_path_m, b.mean_path_m)
        assert a.ess == b.ess
        p = p + a.velocity_command_mps * CONFIG.replan_period_s
        v = a.velocity_command_mps


def test_a_vehicle_pays_the_pair_cost_against_the_other_shards_plan():
    """Two vehicles head for each other across a shard border: with the other's
    plan as a neighbour, each turns off the collision course; without any
    neighbour (each alone) they fly straight on."""
    cost = HoldingPatternParams(c_hit=40.0, radius_m=50.0, vmin_mps=0.0)
    config = dataclasses.replace(CONFIG, num_samples=2048, initial_swirl_mps2=0.0)
    p = np.array([[-2.0, 0.0], [2.0, 0.0]])
    v = np.array([[1.5, 0.0], [-1.5, 0.0]])
    ids = ["west", "east"]

    def approach(shards: LocalShards) -> np.ndarray:
        sharded = ShardedFactory(shards, mission_id=lambda: "m").by_vehicle_ids(
            config, ids, cost
        )
        for _ in range(3):  # the first tick has no plan of the other yet
            out = sharded.plan(p, v)
        return out.velocity_command_mps

    two = LocalShards(["0", "1"])
    together = approach(two)
    assert {w.members for w in two.workers.values()} == {("west",), ("east",)}
    assert all(w.neighbour_plans for w in two.workers.values())
    alone_p = PathIntegralPlanner(config, 1, cost=cost)
    alone = alone_p.plan(p[:1], v[:1]).velocity_command_mps
    # the pair term pushes the west vehicle back west (its x velocity drops)
    assert together[0, 0] < alone[0, 0] - 0.1
    assert together[1, 0] > -alone[0, 0] + 0.1


def test_a_cost_with_per_vehicle_terms_cannot_be_sharded():
    name, fields = cost_to_wire(HoldingPatternParams(two_sided=True))
    assert cost_from_wire(name, fields) == HoldingPatternParams(two_sided=True)
    with pytest.raises(ValueError, match="cannot be planned in shards"):
        cost_to_wire(FormationTransitParams.__new__(FormationTransitParams))
    with pytest.raises(ValueError, match="must be a bool"):
        cost_from_wire("holding", {"two_sided": 1.0})
    with pytest.raises(ValueError, match="unknown fields"):
        cost_from_wire("holding", {"radius": 1.0})


def test_a_cost_that_cannot_be_sharded_is_planned_in_this_process():
    from groundstation.scenarios import get_scenario

    scenario = get_scenario("drunken")
    cost = scenario.cost(scenario.default_params(1), 1)
    factory = ShardedFactory(LocalShards(["0", "1"]))
    planner = factory.by_vehicle_ids(CONFIG, ["uav-01"], cost)
    assert isinstance(planner, PathIntegralPlanner)
    holding = factory.by_vehicle_ids(CONFIG, ["uav-01"], HoldingPatternParams())
    assert not isinstance(holding, PathIntegralPlanner)


def test_a_shard_that_did_not_answer_leaves_its_vehicles_without_a_command():
    class Silent(LocalShards):
        def plan(self, tick):
            plans = super().plan(tick)
            plans.pop("1", None)
            return plans

    ids = [f"uav-{i}" for i in range(4)]
    factory = ShardedFactory(Silent(["0", "1"]), mission_id=lambda: "m")
    planner = factory.by_vehicle_ids(CONFIG, ids, HoldingPatternParams())
    out = planner.plan(ring(4, 5.0), np.zeros((4, 2)))
    silent = [v for v in ids if factory.assignment.of[v] == "1"]
    rows = [ids.index(v) for v in silent]
    assert np.isnan(out.velocity_command_mps[rows]).all()
    others = [i for i in range(4) if i not in rows]
    assert np.isfinite(out.velocity_command_mps[others]).all()
    assert planner.last_stats.missing == ("1",)
    assert out.withheld_rows == tuple(sorted(rows))
