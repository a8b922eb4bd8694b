"""The agents' Zenoh endpoints; the only agent module that imports zenoh.

``SessionEndpoints`` is what every agent of a process shares (one for a vehicle on
its companion computer, one for ``vehicle-agent --swarm N``):

- a liveliness subscriber, with history, on ``planner_alive``: tokens counted, and
  the time the last one went away kept for the planner-lost failsafe;
- a subscriber on ``world``, keeping the mission's geofence (agents apply the
  stricter of it and their own);
- one command thread: queryables queue their queries, the thread runs the agent's
  handler and replies. A command to a vehicle with an autopilot waits for the
  autopilot's acknowledgement, which must not happen on Zenoh's threads; commands
  run one at a time, in order.

``AgentBus`` is one vehicle's (keys from ``groundstation.protocol.Keys``):

- a publisher for ``state(id)`` and one for ``event(id)``;
- a subscriber on ``setpoint(id)`` into a small ring channel that the agent's loop
  drains when it reads the newest setpoint (decoded into a ``LatestByKey``: keep the
  newest, count rejections by reason); no Python thread per vehicle;
- a subscriber on its own ``state(id)`` for states from *other* sessions only, also
  a ring channel drained by the loop: a state from another agent instance (a second
  process claiming the vehicle id) is remembered for a few seconds, and the agent
  does not fly the vehicle meanwhile;
- a queryable on ``cmd(id)``, handing its queries to the command thread;
- a liveliness token on ``alive(id)`` (declared last, so that it means "ready").

Zenoh runs a Python callback on a Python thread of its own per subscriber, and
every callback takes the GIL from the agents' loop: a hundred simulated vehicles
with three callback subscribers each cost a core. Polled channels cost neither.
Vehicle ids are validated once here with ``zenoh.KeyExpr``.
"""

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from groundstation.protocol import (
    DecodeError,
    Event,
    Keys,
    Setpoint,
    VehicleState,
    World,
    decode,
    encode,
)
from groundstation.protocol.inbox import LatestByKey, Received
from groundstation.protocol.messages import Geofence
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.protocol.zenoh_config import zenoh_config
from vehicle_agent.clock import Clock

_log = logging.getLogger(__name__)

CommandHandler = Callable[[bytes | None], bytes]
"""Command payload (None if the query had none) in, encoded CommandReply out."""

DUPLICATE_MEMORY_S = 5.0
"""A state from another instance of this vehicle id counts for this long [s]."""
MAX_QUEUED_COMMANDS = 64
"""Commands waiting for the command thread; more go unanswered (the sender's
timeout tells it)."""
SETPOINT_RING = 4
"""Setpoints kept between two loop ticks (15 Hz in, 50 Hz out: one or none)."""
OWN_STATE_RING = 8
"""Foreign states kept between two ticks (only ever filled by a duplicate)."""


def _undeclare_all(declared: list[Any]) -> None:
    """Undeclare Zenoh entities, newest first (a token before what it announces)."""
    for entity in reversed(declared):
        try:
            entity.undeclare()
        except Exception as exc:  # a closing session may refuse; nothing to do
            _log.debug("undeclare failed: %s", exc)
    declared.clear()


def open_session(endpoints: ZenohEndpoints) -> Any:
    """Open a Zenoh session as ``endpoints`` say."""
    return zenoh.open(zenoh_config(endpoints))


class SessionEndpoints:
    """What the agents of one session share; see the module docstring."""

    def __init__(self, session: Any, keys: Keys, clock: Clock) -> None:
        self.session = session
        self.keys = keys
        self._clock = clock
        self._lock = threading.Lock()
        self._planner_tokens: set[str] = set()
        self._planner_seen = False
        self._planner_lost_since_s: float | None = None
        self._geofence: Geofence | None = None
        self._queries: queue.Queue[tuple[Any, CommandHandler] | None] = queue.Queue(
            MAX_QUEUED_COMMANDS
        )
        self._declared: list[Any] = []
        self._thread: threading.Thread | None = None
        self._closed = False

    def start(self) -> None:
        """Declare the shared subscribers and start the command thread."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(
            target=self._serve_commands, name="agent-commands", daemon=True
        )
        self._thread.start()
        s = self.session
        self._declared.append(s.declare_subscriber(self.keys.world, self._on_world))
        self._declared.append(
            s.liveliness().declare_subscriber(
                self.keys.planner_alive, self._on_planner, history=True
            )
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        _undeclare_all(self._declared)
        self._queries.put(None)

    # ---------------------------------------------------------------- callbacks

    def _on_planner(self, sample: Any) -> None:
        try:
            key = str(sample.key_expr)
            with self._lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._planner_tokens.add(key)
                    self._planner_seen = True
                    self._planner_lost_since_s = None
                elif sample.kind == zenoh.SampleKind.DELETE:
                    self._planner_tokens.discard(key)
                    if self._planner_seen and not self._planner_tokens:
                        self._planner_lost_since_s = self._clock.monotonic_s()
            _log.info("planner token %s %s", key, sample.kind)
        except Exception:
            _log.exception("planner liveliness callback failed")

    def _on_world(self, sample: Any) -> None:
        try:
            world = decode(sample.payload.to_bytes(), World)
        except DecodeError as exc:
            _log.warning("world rejected: %s", exc)
            return
        except Exception:
            _log.exception("world callback failed")
            return
        with self._lock:
            self._geofence = world.geofence

    def queue_query(self, query: Any, handler: CommandHandler) -> None:
        """From a queryable's callback: the command thread will answer."""
        try:
            self._queries.put_nowait((query, handler))
        except queue.Full:
            _log.warning("command queue full: query dropped")

    def _serve_commands(self) -> None:
        while (item := self._queries.get()) is not None:
            query, handler = item
            try:
                payload = query.payload
                raw = payload.to_bytes() if payload is not None else None
                query.reply(query.key_expr, handler(raw))
            except Exception:
                _log.exception("command query failed")
            finally:
                del query, item  # dropping the query sends its final reply

    # ---------------------------------------------------------------- readings

    def planner_lost_since_s(self) -> float | None:
        with self._lock:
            return self._planner_lost_since_s

    def mission_geofence(self) -> Geofence | None:
        with self._lock:
            return self._geofence


class AgentBus:
    """The Zenoh side of one agent; implements ``agent.AgentLink``.

    Call ``declare_publishers()`` before the agent's first tick, ``start(handler)``
    once the agent has read its vehicle, ``close()`` to undeclare.
    """

    def __init__(
        self,
        shared: SessionEndpoints,
        vehicle_id: str,
        clock: Clock,
        instance_id: str = "",
    ) -> None:
        keys = shared.keys
        zenoh.KeyExpr(keys.state(vehicle_id))  # raises for an unusable id
        self.vehicle_id = vehicle_id
        self.keys = keys
        self._shared = shared
        self._session = shared.session
        self._clock = clock
        self._instance_id = instance_id
        self._setpoint_key = keys.setpoint(vehicle_id)
        self._setpoints: LatestByKey[Setpoint] = LatestByKey(
            Setpoint, clock=clock.monotonic_s, key_of=self._own_setpoint_key
        )
        self._setpoint_sub: Any = None
        self._state_sub: Any = None
        self._others: dict[str, float] = {}
        self._declared: list[Any] = []
        self._state_pub: Any = None
        self._event_pub: Any = None
        self._closed = False

    # ---------------------------------------------------------------- lifecycle

    def declare_publishers(self) -> None:
        """Declare the state and event publishers (before the first tick, so that
        the events of the agent's first reading are not lost); idempotent."""
        if self._state_pub is not None:
            return
        s = self._session
        self._state_pub = s.declare_publisher(self.keys.state(self.vehicle_id))
        self._event_pub = s.declare_publisher(self.keys.event(self.vehicle_id))
        self._declared += [self._state_pub, self._event_pub]

    def start(self, handler: CommandHandler) -> None:
        """Declare the subscribers, the queryable, then the token."""
        s = self._session
        self.declare_publishers()
        self._setpoint_sub = s.declare_subscriber(
            self._setpoint_key, zenoh.handlers.RingChannel(SETPOINT_RING)
        )
        self._state_sub = s.declare_subscriber(
            self.keys.state(self.vehicle_id),
            zenoh.handlers.RingChannel(OWN_STATE_RING),
            allowed_origin=zenoh.Locality.REMOTE,
        )
        self._declared += [self._setpoint_sub, self._state_sub]

        def on_query(query: Any) -> None:
            self._shared.queue_query(query, handler)

        self._declared.append(
            s.declare_queryable(self.keys.cmd(self.vehicle_id), on_query)
        )
        self._declared.append(
            s.liveliness().declare_token(self.keys.alive(self.vehicle_id))
        )
        _log.info("%s: on zenoh under %s", self.vehicle_id, self.keys.root)

    def close(self) -> None:
        """Undeclare everything (the token first, so peers see us go at once)."""
        if self._closed:
            return
        self._closed = True
        _undeclare_all(self._declared)

    # ---------------------------------------------------------------- draining

    def _own_setpoint_key(self, key: str, message: Setpoint) -> str | None:
        return key if message.vehicle_id == self.vehicle_id else None

    def _drain_setpoints(self) -> None:
        sub = self._setpoint_sub
        if sub is None or self._closed:
            return
        try:
            while (sample := sub.try_recv()) is not None:
                self._setpoints.offer(str(sample.key_expr), sample.payload.to_bytes())
        except Exception:  # a closing session; the next tick tries again
            _log.debug("setpoint channel failed", exc_info=True)

    def _drain_states(self) -> None:
        sub = self._state_sub
        if sub is None or self._closed:
            return
        try:
            while (sample := sub.try_recv()) is not None:
                self._foreign_state(sample.payload.to_bytes())
        except Exception:
            _log.debug("state channel failed", exc_info=True)

    def _foreign_state(self, payload: bytes) -> None:
        try:
            state = decode(payload, VehicleState)
        except DecodeError:  # our own key: a bad payload is someone else's
            return
        if not state.instance_id or state.instance_id == self._instance_id:
            return
        if state.instance_id not in self._others:
            _log.error(
                "%s: another agent (instance %s) publishes this vehicle's state",
                self.vehicle_id,
                state.instance_id,
            )
        self._others[state.instance_id] = self._clock.monotonic_s()

    # ------------------------------------------------------------ AgentLink API
    # Called from the agent's loop thread.

    def latest_setpoint(self) -> Received[Setpoint] | None:
        self._drain_setpoints()
        return self._setpoints.get(self._setpoint_key)

    def setpoint_decode_rejections(self) -> int:
        return sum(self._setpoints.rejected.values())

    def planner_lost_since_s(self) -> float | None:
        return self._shared.planner_lost_since_s()

    def mission_geofence(self) -> Geofence | None:
        return self._shared.mission_geofence()

    def other_instances(self) -> frozenset[str]:
        self._drain_states()
        now_s = self._clock.monotonic_s()
        for instance, seen_s in list(self._others.items()):
            if now_s - seen_s > DUPLICATE_MEMORY_S:
                del self._others[instance]
                _log.warning("%s: instance %s gone quiet", self.vehicle_id, instance)
        return frozenset(self._others)

    def publish_state(self, state: VehicleState) -> None:
        self._put(self._state_pub, state)

    def publish_event(self, event: Event) -> None:
        self._put(self._event_pub, event)

    def _put(self, publisher: Any, message: VehicleState | Event) -> None:
        if publisher is None or self._closed:
            return
        try:
            publisher.put(encode(message))
        except Exception as exc:
            _log.warning("%s: publish failed: %s", self.vehicle_id, exc)
