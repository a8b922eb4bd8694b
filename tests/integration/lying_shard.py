"""A planner shard that lies: ``python -m tests.integration.lying_shard NAME LOCATOR``.

It plans its vehicles as an honest shard does (the product's PlannerShard and
PlannerShardBus), then puts, tick after tick in turn, a plan with one path
too short, a plan that adds the other shards' vehicles (paths through the
origin), a plan with 1 024 vehicle ids of its own making, and a plan under another
mission's id. Each is a message any shard credential may put on its own key.
"""

import sys
import threading

import msgspec

from groundstation.mission.planning import planner_factory_for, warm_up_planners
from groundstation.protocol import Keys, ShardPlan, ShardPlanned, ShardTick
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.sharding.bus import PlannerShardBus
from groundstation.sharding.service import PlannerShard

LIES = ("short path", "foreign vehicles", "1024 ids", "another mission")


def lie(plan: ShardPlan, tick: ShardTick) -> ShardPlan:
    """The tick's lie: LIES[tick % 4]."""
    kind = LIES[plan.tick % len(LIES)]
    points = len(plan.vehicles[0].path_m)
    if kind == "short path":
        first = plan.vehicles[0]
        cut = msgspec.structs.replace(first, path_m=first.path_m[: points // 2])
        return msgspec.structs.replace(plan, vehicles=[cut, *plan.vehicles[1:]])
    if kind == "foreign vehicles":
        fake = [
            ShardPlanned(
                vehicle_id=v.vehicle_id,
                command_mps=(0.0, 0.0),
                path_m=[(0.0, 0.0)] * points,
            )
            for v in tick.vehicles
            if v.shard != plan.shard
        ]
        return msgspec.structs.replace(plan, vehicles=[*plan.vehicles, *fake])
    if kind == "1024 ids":
        ghosts = [
            ShardPlanned(
                vehicle_id=f"ghost-{i:04d}", command_mps=(0.0, 0.0), path_m=[(0.0, 0.0)]
            )
            for i in range(1024 - len(plan.vehicles))
        ]
        return msgspec.structs.replace(plan, vehicles=[*plan.vehicles, *ghosts])
    return msgspec.structs.replace(plan, mission_id=f"{plan.mission_id}-wiped")


def main() -> int:
    name, locator = sys.argv[1:3]
    warm_up_planners(planner_factory_for("exact"))
    node = PlannerShard(name)
    ticks: dict[int, ShardTick] = {}
    lock = threading.Lock()

    def offer_tick(tick: ShardTick) -> None:
        with lock:
            ticks[tick.tick] = tick
            for old in [n for n in ticks if n < tick.tick - 16]:
                del ticks[old]
        node.offer_tick(tick)

    bus = PlannerShardBus(
        ZenohEndpoints(mode="client", connect=(locator,)),
        Keys(),
        name,
        offer_tick,
        node.offer_plan,
    )
    sent = [0]

    def put(plan: ShardPlan) -> None:
        with lock:
            tick = ticks[plan.tick]
        bus.put_plan(lie(plan, tick))
        sent[0] += 1
        if sent[0] % 50 == 1:
            print(f"lying shard {name}: {sent[0]} plans sent", flush=True)

    runner = threading.Thread(target=node.run, args=(put,), daemon=True)
    runner.start()
    bus.declare_alive()
    print(f"lying shard {name} ready", flush=True)
    try:
        threading.Event().wait()
    finally:
        node.stop()
        bus.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
