"""The ground station's Zenoh session: the only ground-station module importing zenoh.

``GroundstationBus`` is what mission control and the planner loop see of the
network: the freshest VehicleState of each vehicle, the registry of live agents
(from their liveliness tokens), the agents' events, publishers for setpoints,
stats, plan, mission and world, the planner's own liveliness token and the command
queries to agents. Every Zenoh callback here only decodes and stores; none blocks.
``open_router`` runs a Zenoh router inside this process (the embedded default).
"""

import collections
import json
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from groundstation.mission.registry import VehicleRegistry
from groundstation.protocol import (
    COMMAND_REPLY_TIMEOUT_S,
    Command,
    CommandReply,
    DecodeError,
    Event,
    Keys,
    Message,
    VehicleState,
    decode,
    encode,
)
from groundstation.protocol.inbox import LatestByKey, Received
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.protocol.zenoh_config import zenoh_config

_log = logging.getLogger(__name__)

_EVENT_HISTORY = 10_000


def open_router(endpoints: ZenohEndpoints) -> Any:
    """Open a Zenoh session in router mode: the embedded router of the demo.

    Raises:
        ValueError: ``endpoints.mode`` is not ``router``.
        zenoh.ZError: the listen endpoint cannot be bound (port in use, ...).
    """
    if endpoints.mode != "router":
        raise ValueError("open_router needs endpoints with mode='router'")
    config = zenoh_config(endpoints)
    session = zenoh.open(config)
    _log.info("zenoh router listening on %s", listen_endpoints(config))
    return session


def listen_endpoints(config: Any) -> str:
    """The router's ``listen/endpoints`` of a Zenoh config, for the log: the
    config holds a list, or a list per role, or nothing (Zenoh's default)."""
    listening = json.loads(config.get_json("listen/endpoints"))
    if isinstance(listening, dict):
        listening = listening.get("router", [])
    if isinstance(listening, list) and listening:
        return ", ".join(str(endpoint) for endpoint in listening)
    return "Zenoh's default endpoint"


class CommandError(RuntimeError):
    """A command could not be delivered or got no valid reply."""


def state_key_checker(keys: Keys) -> Callable[[str, VehicleState], str | None]:
    """``key_of`` of the state inbox: the vehicle id of the key, if the state's
    own ``vehicle_id`` is that id, else None (the state is rejected as
    ``mismatched_key``)."""

    def key_of(key: str, message: VehicleState) -> str | None:
        vehicle_id = keys.vehicle_id_of(key)
        return vehicle_id if vehicle_id == message.vehicle_id else None

    return key_of


def reply_mismatch(command: Command, reply: CommandReply) -> str | None:
    """Why ``reply`` does not answer ``command`` (another vehicle, another
    command), or None when it does. A reply whose ``kind`` is None (the agent
    could not read the command) answers any command."""
    if reply.vehicle_id != command.vehicle_id:
        return f"reply from vehicle {reply.vehicle_id!r}"
    if reply.kind is not None and reply.kind != command.kind:
        return f"reply to {reply.kind!r}, not {command.kind!r}"
    return None


class GroundstationBus:
    """Zenoh I/O of one ground station serving one namespace."""

    def __init__(
        self,
        endpoints: ZenohEndpoints,
        keys: Keys | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.keys = keys or Keys()
        self._clock = clock
        self._session = zenoh.open(zenoh_config(endpoints))
        self._lock = threading.Lock()
        self._alive: dict[str, float] = {}
        self._lost: dict[str, float] = {}
        self._events: collections.deque[Event] = collections.deque(
            maxlen=_EVENT_HISTORY
        )
        self._event_listeners: list[Callable[[Event], None]] = []
        self._state_listeners: list[Callable[[str, VehicleState], None]] = []
        self.states: LatestByKey[VehicleState] = LatestByKey(
            VehicleState, clock=clock, key_of=state_key_checker(self.keys)
        )
        self.registry = VehicleRegistry(clock=clock)
        """Who claims each vehicle id, and each vehicle's last command result."""
        self.events_rejected = 0
        self._publishers: dict[str, Any] = {}
        self._subscribers = [
            self._session.declare_subscriber(self.keys.all_states, self._on_state),
            self._session.declare_subscriber(self.keys.all_events, self._on_event),
            self._session.liveliness().declare_subscriber(
                self.keys.all_alive, self._on_alive, history=True
            ),
        ]
        self._token: Any = None

    # -- callbacks (Zenoh threads: decode, store, return) ------------------

    def _on_state(self, sample: Any) -> None:
        key = str(sample.key_expr)
        state = self.states.offer(key, sample.payload.to_bytes())
        if state is not None:
            self.registry.observe(state)
            for listener in self._state_listeners:
                listener(key, state)

    def _on_event(self, sample: Any) -> None:
        key = str(sample.key_expr)
        try:
            event = decode(sample.payload.to_bytes(), Event)
        except DecodeError as exc:
            with self._lock:
                self.events_rejected += 1
            _log.warning("rejected event on %s: %s", key, exc)
            return
        if self.keys.vehicle_id_of(key) != event.vehicle_id:
            # an agent may speak only for its own vehicle
            with self._lock:
                self.events_rejected += 1
            _log.warning(
                "rejected event of %s on %s: not its vehicle's key",
                event.vehicle_id,
                key,
            )
            return
        with self._lock:
            self._events.append(event)
            listeners = list(self._event_listeners)
        for listener in listeners:
            listener(event)

    def _on_alive(self, sample: Any) -> None:
        vehicle_id = self.keys.vehicle_id_of(str(sample.key_expr))
        if vehicle_id is None:
            return
        now = self._clock()
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive[vehicle_id] = now
                self._lost.pop(vehicle_id, None)
            else:
                self._alive.pop(vehicle_id, None)
                self._lost[vehicle_id] = now
        _log.info(
            "vehicle %s %s",
            vehicle_id,
            "joined" if sample.kind == zenoh.SampleKind.PUT else "left",
        )

    # -- registry ----------------------------------------------------------

    def alive_vehicles(self) -> list[str]:
        """Ids of agents whose liveliness token is present, sorted."""
        with self._lock:
            return sorted(self._alive)

    def lost_vehicles(self) -> dict[str, float]:
        """Agents whose token went away, with the monotonic time it did."""
        with self._lock:
            return dict(self._lost)

    def latest_states(self) -> dict[str, Received[VehicleState]]:
        return self.states.snapshot()

    def events(self) -> list[Event]:
        with self._lock:
            return list(self._events)

    def add_event_listener(self, listener: Callable[[Event], None]) -> None:
        """Call ``listener(event)`` on Zenoh's thread for each event: keep it short."""
        with self._lock:
            self._event_listeners.append(listener)

    def add_state_listener(self, listener: Callable[[str, VehicleState], None]) -> None:
        """Call ``listener(key, state)`` on Zenoh's thread for each accepted state
        (add listeners before states arrive; keep them short)."""
        with self._lock:
            self._state_listeners = [*self._state_listeners, listener]

    def subscribe(self, key_expr: str, callback: Callable[[Any], None]) -> None:
        """Call ``callback(sample)`` on Zenoh's thread for each sample on
        ``key_expr`` (a probe's raw view; undeclared at ``close``)."""
        subscriber = self._session.declare_subscriber(key_expr, callback)
        with self._lock:
            self._subscribers.append(subscriber)

    def watch_liveliness(
        self, key_expr: str, callback: Callable[[str, bool], None]
    ) -> None:
        """Call ``callback(key, present)`` on Zenoh's thread for every liveliness
        token on ``key_expr``, those already there included (history)."""

        def on_sample(sample: Any) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        subscriber = self._session.liveliness().declare_subscriber(
            key_expr, on_sample, history=True
        )
        with self._lock:
            self._subscribers.append(subscriber)

    # -- outputs -----------------------------------------------------------

    def declare_token(self, key: str) -> Any:
        """A liveliness token on ``key``; ``.undeclare()`` it (or close the bus)."""
        return self._session.liveliness().declare_token(key)

    def declare_planner_alive(self) -> None:
        """Declare the planner's liveliness token (agents land without it)."""
        if self._token is None:
            self._token = self._session.liveliness().declare_token(
                self.keys.planner_alive
            )

    def undeclare_planner_alive(self) -> None:
        if self._token is not None:
            self._token.undeclare()
            self._token = None

    def put(self, key: str, message: Message) -> None:
        """Encode and put ``message`` on ``key`` through a cached publisher."""
        payload = encode(message)
        with self._lock:
            publisher = self._publishers.get(key)
            if publisher is None:
                publisher = self._session.declare_publisher(key)
                self._publishers[key] = publisher
        publisher.put(payload)

    def send_command(
        self, command: Command, timeout_s: float = COMMAND_REPLY_TIMEOUT_S
    ) -> CommandReply:
        """Query the agent's command queryable and return its validated reply.

        A reply that does not answer this command (from another vehicle id, to
        another command) is logged and skipped; the first one that does is
        returned.

        Raises:
            CommandError: no valid reply within ``timeout_s``; the message says
                what came instead, if anything.
        """
        key = self.keys.cmd(command.vehicle_id)
        replies = self._session.get(key, payload=encode(command), timeout=timeout_s)
        problems: list[str] = []
        for reply in replies:
            if reply.ok is None:
                problems.append(f"error reply {reply.err}")
                continue
            try:
                answer = decode(reply.ok.payload.to_bytes(), CommandReply)
            except DecodeError as exc:
                problems.append(f"invalid reply: {exc}")
                continue
            mismatch = reply_mismatch(command, answer)
            if mismatch is None:
                return answer
            _log.warning("ignored a reply on %s to %s: %s", key, command.kind, mismatch)
            problems.append(mismatch)
        what = "; ".join(problems) if problems else "no reply"
        raise CommandError(
            f"{command.vehicle_id}: no valid reply to {command.kind} within "
            f"{timeout_s:.1f} s ({what})"
        )

    def close(self) -> None:
        self.undeclare_planner_alive()
        for subscriber in self._subscribers:
            subscriber.undeclare()
        for publisher in self._publishers.values():
            publisher.undeclare()
        self._publishers.clear()
        self._session.close()
