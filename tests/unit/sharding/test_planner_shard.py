"""The planner-shard process's core, without Zenoh: the newest tick wins, a lower
leader fence is refused, every shard's plan feeds the next tick's neighbours."""

import threading

import numpy as np

from groundstation.planner.costs import HoldingPatternParams, cost_to_wire
from groundstation.planner.mppi import PlannerConfig
from groundstation.protocol import ShardPlan, ShardTick, ShardVehicle
from groundstation.sharding.service import PlannerShard
from groundstation.sharding.worker import config_to_wire

CONFIG = PlannerConfig(num_samples=128, horizon_steps=6, seed=1)


def tick(n: int, epoch: int, leader: str = "gs-a") -> ShardTick:
    kind, cost = cost_to_wire(HoldingPatternParams())
    angles = np.linspace(0.0, 2.0 * np.pi, 4, endpoint=False)
    return ShardTick(
        seq=n,
        stamp_s=100.0 + n / 15.0,
        tick=n,
        mission_id="m",
        leader_epoch=epoch,
        leader_id=leader,
        shards=["a", "b"],
        num_samples=64,
        config=config_to_wire(CONFIG),
        cost_kind=kind,
        cost=cost,
        vehicles=[
            ShardVehicle(
                vehicle_id=f"uav-{i}",
                shard="a" if i < 2 else "b",
                position_m=(5.0 * np.cos(a), 5.0 * np.sin(a)),
                velocity_mps=(0.0, 0.0),
            )
            for i, a in enumerate(angles)
        ],
    )


def test_the_newest_tick_of_the_highest_fence_is_planned():
    shard = PlannerShard("a")
    shard.offer_tick(tick(1, epoch=5))
    shard.offer_tick(tick(2, epoch=5))  # replaces tick 1 before it was planned
    shard.offer_tick(tick(3, epoch=4))  # a deposed leader's
    assert (shard.dropped, shard.refused) == (1, 1)
    put: list[ShardPlan] = []
    runner = threading.Thread(target=shard.run, args=(put.append,))
    runner.start()
    try:
        deadline = threading.Event()
        for _ in range(100):
            if put:
                break
            deadline.wait(0.05)
    finally:
        shard.stop()
        runner.join(5.0)
    assert not runner.is_alive()
    assert [p.tick for p in put] == [2]
    assert {v.vehicle_id for v in put[0].vehicles} == {"uav-0", "uav-1"}
    assert put[0].neighbours == 2


def test_other_shards_plans_become_the_neighbours_paths():
    shard = PlannerShard("a")
    other = PlannerShard("b")
    first_b = other.worker.plan(tick(1, epoch=5))
    assert first_b is not None
    shard.offer_plan(first_b)
    shard.offer_tick(tick(2, epoch=5))
    put: list[ShardPlan] = []
    runner = threading.Thread(target=shard.run, args=(put.append,))
    runner.start()
    for _ in range(100):
        if put:
            break
        threading.Event().wait(0.05)
    shard.stop()
    runner.join(5.0)
    assert len(shard.worker.neighbour_plans) == 2  # uav-2 and uav-3, from b
    assert put
    assert put[0].tick == 2


def test_a_plan_that_cannot_be_sent_is_counted_and_the_shard_plans_on():
    shard = PlannerShard("a")

    def refuse(plan: ShardPlan) -> None:
        raise ValueError("oversized: 717891 bytes > 262144 bytes")

    runner = threading.Thread(target=shard.run, args=(refuse,))
    runner.start()
    for n in (1, 2):
        shard.offer_tick(tick(n, epoch=5))
        for _ in range(100):
            if shard.failed == n:
                break
            threading.Event().wait(0.05)
    shard.stop()
    runner.join(5.0)
    assert not runner.is_alive()
    assert (shard.failed, shard.planned) == (2, 0)


def test_a_forged_tick_far_ahead_of_the_clock_never_locks_the_leader_out():
    now_s = [1.8e9]
    shard = PlannerShard("a", wall_clock=lambda: now_s[0])
    leader = int(now_s[0] * 1000) - 10_000
    shard.offer_tick(tick(1, epoch=leader))
    shard.offer_tick(tick(2, epoch=2**53, leader="gs-x"))  # forged: refused
    assert shard.refused == 1
    shard.offer_tick(tick(3, epoch=leader))
    assert (shard.refused, shard.dropped) == (1, 1)
    # forged just inside the limit: taken, the leader out for the hold only
    shard.offer_tick(tick(4, epoch=int(now_s[0] * 1000) + 1_500, leader="gs-x"))
    shard.offer_tick(tick(5, epoch=leader))
    assert shard.refused == 2
    now_s[0] += 3.5
    shard.offer_tick(tick(6, epoch=leader))
    assert shard.refused == 2
