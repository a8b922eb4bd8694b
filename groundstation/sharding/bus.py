"""The planner shard's Zenoh session: the only sharding module importing zenoh.

A shard hears the leader's ShardTicks and every shard's ShardPlans, puts its own
plans and holds its liveliness token (declared last: it means "ready"). The
callbacks decode and hand over; none plans.
"""

import logging
from collections.abc import Callable
from typing import Any

import zenoh

from groundstation.protocol import (
    DecodeError,
    Keys,
    ShardPlan,
    ShardTick,
    decode,
    encode,
)
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.protocol.zenoh_config import zenoh_config
from groundstation.sharding.neighbours import decode_plan

_log = logging.getLogger(__name__)


class PlannerShardBus:
    """Zenoh I/O of one planner shard."""

    def __init__(
        self,
        endpoints: ZenohEndpoints,
        keys: Keys,
        shard: str,
        on_tick: Callable[[ShardTick], None],
        on_plan: Callable[[ShardPlan], None],
    ) -> None:
        self.keys = keys
        self.shard = shard
        self.rejected = 0
        """Ticks and plans that did not decode, or came on another shard's key."""
        self._on_tick = on_tick
        self._on_plan = on_plan
        self._session = zenoh.open(zenoh_config(endpoints))
        self._publisher = self._session.declare_publisher(keys.shard_plan(shard))
        self._subscribers = [
            self._session.declare_subscriber(keys.shard_tick, self._tick),
            self._session.declare_subscriber(keys.all_shard_plans, self._plan),
        ]
        self._token: Any = None

    def declare_alive(self) -> None:
        """The shard's liveliness token: mission control assigns it vehicles."""
        if self._token is None:
            self._token = self._session.liveliness().declare_token(
                self.keys.shard_alive(self.shard)
            )

    def put_plan(self, plan: ShardPlan) -> int:
        """Put the plan; returns its size [bytes]."""
        payload = encode(plan)
        self._publisher.put(payload)
        return len(payload)

    def _tick(self, sample: Any) -> None:
        try:
            tick = decode(sample.payload.to_bytes(), ShardTick)
        except DecodeError as exc:
            self.rejected += 1
            _log.warning("rejected a shard tick: %s", exc)
            return
        self._on_tick(tick)

    def _plan(self, sample: Any) -> None:
        try:
            plan = decode_plan(
                self.keys, str(sample.key_expr), sample.payload.to_bytes()
            )
        except DecodeError as exc:
            self.rejected += 1
            _log.warning("rejected a shard plan: %s", exc)
            return
        self._on_plan(plan)

    def close(self) -> None:
        if self._token is not None:
            self._token.undeclare()
            self._token = None
        for subscriber in self._subscribers:
            subscriber.undeclare()
        self._publisher.undeclare()
        self._session.close()
