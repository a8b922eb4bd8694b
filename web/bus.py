"""The UI's Zenoh session: subscribe to the swarm, feed the fleet view, publish nothing.

The only module of ``web`` that imports zenoh. Each subscriber callback runs on a
Zenoh thread and does what ``protocol.inbox`` prescribes: decode (microseconds),
store under a short lock, count rejections, never block, never raise. The UI has
no publisher and no queryable on purpose: operators act through the REST API.
"""

import logging
from collections.abc import Callable
from typing import Any, TypeVar

import msgspec
import zenoh

from groundstation.protocol import (
    Keys,
    MissionState,
    Plan,
    PlannerStats,
    VehicleState,
    World,
)
from groundstation.protocol.inbox import LatestByKey
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.protocol.zenoh_config import zenoh_config
from web.fleet_view import FleetView

_log = logging.getLogger(__name__)

M = TypeVar("M", bound=msgspec.Struct)


class WebBus:
    """Subscribers on states, planner stats and plan, mission and world.

    Args:
        endpoints: how to join the Zenoh network.
        keys: the swarm namespace to watch.
        fleet_view: where decoded messages go.
    """

    def __init__(
        self, endpoints: ZenohEndpoints, keys: Keys, fleet_view: FleetView
    ) -> None:
        self._endpoints = endpoints
        self._keys = keys
        self._fleet = fleet_view
        self._session: Any = None
        self._subscribers: list[Any] = []

        def state_key(key: str, state: VehicleState) -> str | None:
            # A state must come on its own vehicle's key: one writer per key.
            return key if keys.vehicle_id_of(key) == state.vehicle_id else None

        self.states = LatestByKey(VehicleState, key_of=state_key)
        self.stats = LatestByKey(PlannerStats)
        self.plans = LatestByKey(Plan)
        self.missions = LatestByKey(MissionState)
        self.worlds = LatestByKey(World)

    def open(self) -> None:
        """Open the session and declare the subscribers."""
        if self._session is not None:
            return
        self._session = zenoh.open(zenoh_config(self._endpoints))
        routes: list[tuple[str, LatestByKey[Any], Callable[[Any], None]]] = [
            (self._keys.all_states, self.states, self._fleet.update_state),
            (self._keys.planner_stats, self.stats, self._fleet.update_stats),
            (self._keys.planner_plan, self.plans, self._fleet.update_plan),
            (self._keys.mission, self.missions, self._fleet.update_mission),
            (self._keys.world, self.worlds, self._fleet.update_world),
        ]
        for key, inbox, sink in routes:
            self._subscribers.append(
                self._session.declare_subscriber(key, _callback(inbox, sink))
            )
        _log.info(
            "zenoh session open (%s, connect=%s), watching %s",
            self._endpoints.mode,
            list(self._endpoints.connect),
            self._keys.root,
        )

    def close(self) -> None:
        """Undeclare the subscribers and close the session; safe to call twice."""
        for subscriber in self._subscribers:
            try:
                subscriber.undeclare()
            except Exception:  # closing anyway
                _log.debug("undeclare failed", exc_info=True)
        self._subscribers.clear()
        if self._session is not None:
            self._session.close()
            self._session = None

    def __enter__(self) -> "WebBus":
        self.open()
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def rejected(self) -> dict[str, int]:
        """Payloads rejected so far, by reason, over every subscription."""
        total: dict[str, int] = {}
        for inbox in (self.states, self.stats, self.plans, self.missions, self.worlds):
            for reason, count in inbox.rejected.items():
                total[reason] = total.get(reason, 0) + count
        return total


def _callback(
    inbox: LatestByKey[M], sink: Callable[[M], None]
) -> Callable[[Any], None]:
    def on_sample(sample: Any) -> None:
        try:
            message = inbox.offer(str(sample.key_expr), sample.payload.to_bytes())
            if message is not None:
                sink(message)
        except Exception:  # a callback must never raise into Zenoh
            _log.exception("dropping a sample on %s", sample.key_expr)

    return on_sample
