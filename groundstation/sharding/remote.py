"""RemoteShards: the ShardBackend of mission control over planner-shard processes.

Each tick is one ShardTick put on ``Keys.shard_tick``; every shard plans its part
and puts a ShardPlan on ``Keys.shard_plan(shard)``; this waits for the plans of
the tick's shards until its deadline. Shards are found by their liveliness tokens
(``Keys.shard_alive``): when one comes or goes the assignment is redrawn at the
next tick. A shard whose token stays but that misses ``MISS_LIMIT`` ticks in a row
(hung, or too slow) is left out for ``SUSPECT_S``. With no shard alive the
vehicles are planned here, by one shard of our own: today's centralized planner.
"""

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from groundstation.protocol import DecodeError, Keys, ShardPlan, ShardTick
from groundstation.sharding.neighbours import decode_plan
from groundstation.sharding.worker import ShardWorker

_log = logging.getLogger(__name__)

MISS_LIMIT = 3
"""Ticks in a row a shard may miss before it is left out [ticks]."""
SUSPECT_S = 5.0
"""How long a shard that missed MISS_LIMIT ticks is left out [s]."""
LOCAL_SHARD = "local"
"""The shard of this process, planning when no remote shard is alive."""


class ShardBus(Protocol):
    """What RemoteShards needs of the ground station's bus (GroundstationBus)."""

    keys: Keys

    def subscribe(self, key_expr: str, callback: Callable[[Any], None]) -> None: ...

    def watch_liveliness(
        self, key_expr: str, callback: Callable[[str, bool], None]
    ) -> None: ...

    def put(self, key: str, message: Any) -> None: ...


class RemoteShards:
    """Shards in other processes, reached over the ground station's bus."""

    def __init__(
        self,
        bus: ShardBus,
        deadline_s: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """deadline_s: how long a tick waits for the shards' plans [s]."""
        if not deadline_s > 0.0:
            raise ValueError("deadline_s must be > 0")
        self._bus = bus
        self._keys = bus.keys
        self._deadline_s = deadline_s
        self._clock = clock
        self._cond = threading.Condition()
        self._alive: set[str] = set()
        self._misses: dict[str, int] = {}
        self._suspect_until: dict[str, float] = {}
        self._waiting: tuple[int, str] | None = None
        self._got: dict[str, ShardPlan] = {}
        self._local = ShardWorker(LOCAL_SHARD)
        self.plans_rejected = 0
        """ShardPlans that did not decode, or came from a key of another shard."""
        self.late_plans = 0
        """Plans that came after their tick's deadline."""
        bus.watch_liveliness(self._keys.all_shards_alive, self._on_alive)
        bus.subscribe(self._keys.all_shard_plans, self._on_plan)

    # -- Zenoh's threads ---------------------------------------------------------

    def _on_alive(self, key: str, present: bool) -> None:
        shard = self._keys.shard_of(key)
        if shard is None or shard == LOCAL_SHARD:
            return
        with self._cond:
            if present:
                self._alive.add(shard)
                self._suspect_until.pop(shard, None)
                self._misses.pop(shard, None)
            else:
                self._alive.discard(shard)
            self._cond.notify_all()
        _log.info("planner shard %s %s", shard, "joined" if present else "left")

    def _on_plan(self, sample: Any) -> None:
        try:
            plan = decode_plan(
                self._keys, str(sample.key_expr), sample.payload.to_bytes()
            )
        except DecodeError as exc:
            self.plans_rejected += 1
            _log.warning("rejected a shard plan: %s", exc)
            return
        with self._cond:
            # a plan numbered for the tick waited for is its shard's answer, even
            # one of another mission: the merge refuses it and plans that shard's
            # vehicles here, rather than waiting out the deadline for them
            if self._waiting is not None and plan.tick == self._waiting[0]:
                self._got[plan.shard] = plan
                self._cond.notify_all()
            else:
                self.late_plans += 1

    # -- ShardBackend ---------------------------------------------------------------

    def remote_shards(self) -> list[str]:
        """The shard processes alive and not left out, by name."""
        now = self._clock()
        with self._cond:
            return sorted(
                s for s in self._alive if self._suspect_until.get(s, 0.0) <= now
            )

    def live_shards(self) -> list[str]:
        return self.remote_shards() or [LOCAL_SHARD]

    def plan(self, tick: ShardTick) -> dict[str, ShardPlan]:
        if tick.shards == [LOCAL_SHARD]:
            plan = self._local.plan(tick)
            return {} if plan is None else {LOCAL_SHARD: plan}
        expected = {v.shard for v in tick.vehicles}
        with self._cond:
            self._waiting = (tick.tick, tick.mission_id)
            self._got = {}
        self._bus.put(self._keys.shard_tick, tick)
        until = self._clock() + self._deadline_s
        with self._cond:
            while not expected <= set(self._got):
                left = until - self._clock()
                if left <= 0.0 or not self._cond.wait(left):
                    break
            got, self._got, self._waiting = self._got, {}, None
        self._count_misses(expected, got)
        return got

    def reset(self) -> None:
        self._local.reset()

    def _count_misses(self, expected: set[str], got: dict[str, ShardPlan]) -> None:
        now = self._clock()
        with self._cond:
            for shard in expected:
                if shard in got:
                    self._misses.pop(shard, None)
                    continue
                misses = self._misses.get(shard, 0) + 1
                self._misses[shard] = misses
                if misses >= MISS_LIMIT and shard in self._alive:
                    self._suspect_until[shard] = now + SUSPECT_S
                    self._misses.pop(shard, None)
                    _log.warning(
                        "planner shard %s missed %d ticks in a row: its vehicles "
                        "go to the others for %.0f s",
                        shard,
                        misses,
                        SUSPECT_S,
                    )
