"""AgentBus: one vehicle's Zenoh endpoints; the only agent module importing zenoh.

Per vehicle (keys from ``groundstation.protocol.Keys``):

- a publisher for ``state(id)`` and one for ``event(id)``;
- a subscriber on ``setpoint(id)`` feeding a ``LatestByKey`` (decode in the
  callback, keep the newest, count rejections by reason, never block);
- a liveliness token on ``alive(id)`` (declared last, so that it means "ready");
- a liveliness subscriber, with history, on ``planner_alive``: tokens counted, and
  the time the last one went away kept for the planner-lost failsafe;
- a subscriber on ``world``, keeping the mission's geofence (the agent applies the
  stricter of it and its own);
- a subscriber on its own ``state(id)``: a state from another agent instance (a
  second process claiming the vehicle id) is remembered for a few seconds, and the
  agent does not fly the vehicle meanwhile;
- a queryable on ``cmd(id)``: the callback queues the query, and one command
  thread per vehicle runs the agent's handler and replies. A command to a vehicle
  with an autopilot waits for the autopilot's acknowledgement, which must not
  happen on Zenoh's threads; commands run one at a time, in order.

Several buses (``vehicle-agent --swarm N``) share one session from
``open_session``. Vehicle ids are validated once here with ``zenoh.KeyExpr``.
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
from vehicle_agent.clock import Clock

_log = logging.getLogger(__name__)

CommandHandler = Callable[[bytes | None], bytes]
"""Command payload (None if the query had none) in, encoded CommandReply out."""

DUPLICATE_MEMORY_S = 5.0
"""A state from another instance of this vehicle id counts for this long [s]."""
MAX_QUEUED_COMMANDS = 16
"""Commands waiting for the command thread; more are answered with no reply."""


def zenoh_config(endpoints: ZenohEndpoints) -> Any:
    """A ``zenoh.Config`` from a JSON5 file (if given) and the endpoint overrides."""
    if endpoints.config_file is not None:
        config = zenoh.Config.from_file(str(endpoints.config_file))
    else:
        config = zenoh.Config()
    for path, value in endpoints.overrides():
        config.insert_json5(path, value)
    return config


def open_session(endpoints: ZenohEndpoints) -> Any:
    """Open a Zenoh session as ``endpoints`` say."""
    return zenoh.open(zenoh_config(endpoints))


class AgentBus:
    """The Zenoh side of one agent; implements ``agent.AgentLink``.

    Call ``start(handler)`` once the agent exists, ``close()`` to undeclare.
    """

    def __init__(
        self,
        session: Any,
        keys: Keys,
        vehicle_id: str,
        clock: Clock,
        instance_id: str = "",
    ) -> None:
        zenoh.KeyExpr(keys.state(vehicle_id))  # raises for an unusable id
        self.vehicle_id = vehicle_id
        self.keys = keys
        self._session = session
        self._clock = clock
        self._setpoint_key = keys.setpoint(vehicle_id)
        self._setpoints: LatestByKey[Setpoint] = LatestByKey(
            Setpoint, clock=clock.monotonic_s, key_of=self._own_setpoint_key
        )
        self._planner_lock = threading.Lock()
        self._planner_tokens: set[str] = set()
        self._planner_seen = False
        self._planner_lost_since_s: float | None = None
        self._instance_id = instance_id
        self._world_lock = threading.Lock()
        self._geofence: Geofence | None = None
        self._others: dict[str, float] = {}
        self._queries: queue.Queue[Any] = queue.Queue(MAX_QUEUED_COMMANDS)
        self._command_thread: threading.Thread | None = None
        self._declared: list[Any] = []
        self._state_pub: Any = None
        self._event_pub: Any = None
        self._handler: CommandHandler | None = None
        self._closed = False

    # ---------------------------------------------------------------- lifecycle

    def start(self, handler: CommandHandler) -> None:
        """Declare publishers, subscribers, the queryable, then the token."""
        self._handler = handler
        s = self._session
        self.declare_publishers()
        self._declared.append(
            s.declare_subscriber(self._setpoint_key, self._on_setpoint)
        )
        self._declared.append(
            s.liveliness().declare_subscriber(
                self.keys.planner_alive, self._on_planner, history=True
            )
        )
        self._declared.append(s.declare_subscriber(self.keys.world, self._on_world))
        self._declared.append(
            s.declare_subscriber(self.keys.state(self.vehicle_id), self._on_own_state)
        )
        self._command_thread = threading.Thread(
            target=self._serve_commands,
            name=f"{self.vehicle_id}-commands",
            daemon=True,
        )
        self._command_thread.start()
        self._declared.append(
            s.declare_queryable(self.keys.cmd(self.vehicle_id), self._on_query)
        )
        self._declared.append(
            s.liveliness().declare_token(self.keys.alive(self.vehicle_id))
        )
        _log.info("%s: on zenoh under %s", self.vehicle_id, self.keys.root)

    def declare_publishers(self) -> None:
        """Declare the state and event publishers (before the first tick, so that
        the events of the agent's first reading are not lost); idempotent."""
        if self._state_pub is not None:
            return
        s = self._session
        self._state_pub = s.declare_publisher(self.keys.state(self.vehicle_id))
        self._event_pub = s.declare_publisher(self.keys.event(self.vehicle_id))
        self._declared += [self._state_pub, self._event_pub]

    def close(self) -> None:
        """Undeclare everything (the token first, so peers see us go at once)."""
        if self._closed:
            return
        self._closed = True
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except Exception as exc:  # a closing session may refuse; nothing to do
                _log.debug("undeclare failed: %s", exc)
        self._declared.clear()
        self._queries.put(None)

    # ---------------------------------------------------------------- callbacks

    def _own_setpoint_key(self, key: str, message: Setpoint) -> str | None:
        return key if message.vehicle_id == self.vehicle_id else None

    def _on_setpoint(self, sample: Any) -> None:
        try:
            self._setpoints.offer(str(sample.key_expr), sample.payload.to_bytes())
        except Exception:  # never let anything escape into zenoh's thread
            _log.exception("setpoint callback failed")

    def _on_planner(self, sample: Any) -> None:
        try:
            key = str(sample.key_expr)
            with self._planner_lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._planner_tokens.add(key)
                    self._planner_seen = True
                    self._planner_lost_since_s = None
                elif sample.kind == zenoh.SampleKind.DELETE:
                    self._planner_tokens.discard(key)
                    if self._planner_seen and not self._planner_tokens:
                        self._planner_lost_since_s = self._clock.monotonic_s()
            _log.info("%s: planner token %s %s", self.vehicle_id, key, sample.kind)
        except Exception:
            _log.exception("planner liveliness callback failed")

    def _on_world(self, sample: Any) -> None:
        try:
            world = decode(sample.payload.to_bytes(), World)
        except DecodeError as exc:
            _log.warning("%s: world rejected: %s", self.vehicle_id, exc)
            return
        except Exception:
            _log.exception("world callback failed")
            return
        with self._world_lock:
            self._geofence = world.geofence

    def _on_own_state(self, sample: Any) -> None:
        try:
            state = decode(sample.payload.to_bytes(), VehicleState)
        except Exception:  # our own key: a bad payload is someone else's
            return
        if state.instance_id and state.instance_id != self._instance_id:
            with self._world_lock:
                first = state.instance_id not in self._others
                self._others[state.instance_id] = self._clock.monotonic_s()
            if first:
                _log.error(
                    "%s: another agent (instance %s) publishes this vehicle's state",
                    self.vehicle_id,
                    state.instance_id,
                )

    def _on_query(self, query: Any) -> None:
        try:
            self._queries.put_nowait(query)
        except queue.Full:
            _log.warning("%s: command queue full: query dropped", self.vehicle_id)

    def _serve_commands(self) -> None:
        while (query := self._queries.get()) is not None:
            try:
                payload = query.payload
                raw = payload.to_bytes() if payload is not None else None
                assert self._handler is not None
                reply = self._handler(raw)
                query.reply(query.key_expr, reply)
            except Exception:
                _log.exception("%s: command query failed", self.vehicle_id)
            finally:
                del query  # dropping the query sends its final reply

    # ------------------------------------------------------------ AgentLink API

    def latest_setpoint(self) -> Received[Setpoint] | None:
        return self._setpoints.get(self._setpoint_key)

    def setpoint_decode_rejections(self) -> int:
        return sum(self._setpoints.rejected.values())

    def planner_lost_since_s(self) -> float | None:
        with self._planner_lock:
            return self._planner_lost_since_s

    def mission_geofence(self) -> Geofence | None:
        with self._world_lock:
            return self._geofence

    def other_instances(self) -> frozenset[str]:
        now_s = self._clock.monotonic_s()
        with self._world_lock:
            for instance, seen_s in list(self._others.items()):
                if now_s - seen_s > DUPLICATE_MEMORY_S:
                    del self._others[instance]
                    _log.warning(
                        "%s: instance %s gone quiet", self.vehicle_id, instance
                    )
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
