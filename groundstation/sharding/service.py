"""``groundstation planner-shard``: one planner shard as a process.

The shard warms up its kernels, declares its liveliness token and plans each
ShardTick it hears for the vehicles assigned to it, on a thread of its own: the
newest tick wins (a tick that waited while the last one was planned is dropped,
and counted). It follows the leader fence as the agents do
(``protocol.fence.FenceFollower``), so a deposed ground station's ticks are not
planned, and a forged one far ahead of the clock never is.
"""

import collections
import logging
import signal
import threading
import time
from collections.abc import Callable
from types import FrameType

from groundstation.mission.planning import planner_factory_for, warm_up_planners
from groundstation.protocol import Keys, ShardPlan, ShardTick
from groundstation.protocol.fence import MAX_EPOCH_AHEAD_S, FenceFollower
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.sharding.bus import PlannerShardBus
from groundstation.sharding.worker import ShardWorker

_log = logging.getLogger(__name__)


class PlannerShard:
    """A shard's worker fed by its bus: ticks and plans queued by Zenoh's threads,
    planned on the thread that calls ``run``."""

    def __init__(self, shard: str, wall_clock: Callable[[], float] = time.time) -> None:
        self.worker = ShardWorker(shard)
        self._wall_clock = wall_clock
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._pending: ShardTick | None = None
        self._plans: collections.deque[ShardPlan] = collections.deque(maxlen=4096)
        self._fences = FenceFollower(max_ahead_s=MAX_EPOCH_AHEAD_S)
        self._stop = False
        self.planned = 0
        self.dropped = 0
        """Ticks replaced by a newer one before they were planned."""
        self.refused = 0
        """Ticks of a deposed leader's fence, or of one too far ahead (forged)."""
        self.failed = 0

    def offer_tick(self, tick: ShardTick) -> None:
        """Zenoh's thread: keep the newest tick of the current leader."""
        fence = (tick.leader_epoch, tick.leader_id)
        now_s = self._wall_clock()
        with self._wake:
            refusal = self._fences.refusal(fence, now_s)
            if refusal is not None:
                self.refused += 1
                if self.refused == 1 or self._fences.ahead == 1:
                    _log.warning("tick %d refused: %s", tick.tick, refusal)
                return
            self._fences.take(fence, now_s)
            if self._pending is not None:
                self.dropped += 1
            self._pending = tick
            self._wake.notify()

    def offer_plan(self, plan: ShardPlan) -> None:
        """Zenoh's thread: queue a shard's plan for the next tick's neighbours."""
        with self._lock:
            self._plans.append(plan)

    def stop(self) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify()

    def run(self, put: Callable[[ShardPlan], object]) -> None:
        """Plan ticks until stop()."""
        while True:
            with self._wake:
                while self._pending is None and not self._stop:
                    self._wake.wait()
                tick = self._pending
                if self._stop or tick is None:
                    return
                self._pending = None
                plans = list(self._plans)
                self._plans.clear()
            self.worker.expect(tick)
            for plan in plans:
                self.worker.observe(plan)
            try:
                mine = self.worker.plan(tick)
            except ValueError as exc:
                self.failed += 1
                _log.error("tick %d not planned: %s", tick.tick, exc)
                continue
            if mine is None:
                continue
            try:
                put(mine)
            except ValueError as exc:  # e.g. more vehicles than a message holds
                self.failed += 1
                _log.error("tick %d: plan not sent: %s", tick.tick, exc)
                continue
            self.planned += 1


def run_shard(
    shard: str,
    endpoints: ZenohEndpoints,
    keys: Keys,
    stop: threading.Event | None = None,
) -> int:
    """Run the shard until SIGINT/SIGTERM (or ``stop``); returns the exit code."""
    started = time.perf_counter()
    for mode in ("exact", "swarm"):
        warm_up_planners(planner_factory_for(mode))
    _log.info("shard %s: planner warm-up %.1f s", shard, time.perf_counter() - started)
    node = PlannerShard(shard)
    bus = PlannerShardBus(endpoints, keys, shard, node.offer_tick, node.offer_plan)
    stopping = stop or threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stopping.set()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)
    planner = threading.Thread(
        target=node.run, args=(bus.put_plan,), name=f"shard-{shard}", daemon=True
    )
    planner.start()
    bus.declare_alive()
    print(f"planner shard {shard} ready on {keys.root}", flush=True)
    try:
        while not stopping.wait(5.0):
            _log.info(
                "shard %s: %d ticks planned, %d dropped, %d refused, %d failed",
                shard,
                node.planned,
                node.dropped,
                node.refused,
                node.failed,
            )
    finally:
        node.stop()
        planner.join(timeout=2.0)
        bus.close()
    return 0
