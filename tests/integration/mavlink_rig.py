"""A rig for agent tests over MAVLink: router, watcher, planner, a cuttable link.

The test process holds a Zenoh router (its own port, scouting off), watches one
vehicle's states and events, plays the planner (a liveliness token and setpoints
at 15 Hz, recorded so that a test can replay them) and mission control (command
queries). ``TcpProxy`` sits between the agent and the SITL so a test can cut the
MAVLink link (both ways, or only the autopilot's replies) and restore it.
"""

import contextlib
import json
import socket
import threading
import time
from typing import Any

import zenoh

from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Keys,
    Setpoint,
    VehicleState,
    decode,
    encode,
)

CMAC = "-35.363262,149.165237,584"
"""The SITL's default home (ArduPilot's CMAC field), the mission origin here."""


def open_router(locator: str) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("router"))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([locator]))
    return zenoh.open(config)


class Watcher:
    """Every state and event of one vehicle, from Zenoh callbacks."""

    def __init__(self, session: zenoh.Session, keys: Keys, vehicle_id: str) -> None:
        self.lock = threading.Lock()
        self.states: list[tuple[float, VehicleState]] = []
        self.events: list[tuple[float, Event]] = []
        self._subs = [
            session.declare_subscriber(keys.state(vehicle_id), self._on_state),
            session.declare_subscriber(keys.event(vehicle_id), self._on_event),
        ]

    def _on_state(self, sample: Any) -> None:
        state = decode(sample.payload.to_bytes(), VehicleState)
        with self.lock:
            self.states.append((time.monotonic(), state))

    def _on_event(self, sample: Any) -> None:
        event = decode(sample.payload.to_bytes(), Event)
        with self.lock:
            self.events.append((time.monotonic(), event))

    def latest(self) -> VehicleState | None:
        with self.lock:
            return self.states[-1][1] if self.states else None

    def mode(self) -> FlightMode | None:
        state = self.latest()
        return None if state is None else state.mode

    def states_since(self, since_s: float) -> list[VehicleState]:
        with self.lock:
            return [s for t, s in self.states if t >= since_s]

    def first_mode_after(self, mode: FlightMode, since_s: float) -> float | None:
        with self.lock:
            for t, s in self.states:
                if t >= since_s and s.mode is mode:
                    return t
        return None

    def mode_event_after(self, since_s: float, detail: str) -> Event | None:
        """The first MODE_CHANGED event since ``since_s`` whose detail says so."""
        with self.lock:
            for t, e in self.events:
                if (
                    t >= since_s
                    and e.kind is EventKind.MODE_CHANGED
                    and detail in e.detail
                ):
                    return e
        return None

    def mode_event(self, mode: FlightMode, since_s: float) -> Event | None:
        """The first MODE_CHANGED event to ``mode`` since ``since_s`` (its detail
        says why)."""
        with self.lock:
            for t, e in self.events:
                if t >= since_s and e.kind is EventKind.MODE_CHANGED and e.mode is mode:
                    return e
        return None

    def _failsafes(self, kind: EventKind, since_s: float) -> set[Failsafe]:
        with self.lock:
            return {
                e.failsafe
                for t, e in self.events
                if t >= since_s and e.kind is kind and e.failsafe is not None
            }

    def failsafes_entered(self, since_s: float = 0.0) -> set[Failsafe]:
        return self._failsafes(EventKind.FAILSAFE_ENTERED, since_s)

    def failsafes_left(self, since_s: float = 0.0) -> set[Failsafe]:
        return self._failsafes(EventKind.FAILSAFE_LEFT, since_s)


def command(
    session: zenoh.Session,
    keys: Keys,
    vehicle_id: str,
    kind: CommandKind,
    height_m: float | None = None,
    timeout_s: float = 10.0,
) -> CommandReply:
    payload = encode(
        Command(
            seq=1,
            stamp_s=time.time(),
            vehicle_id=vehicle_id,
            kind=kind,
            height_m=height_m,
        )
    )
    # A query that no queryable matched returns at once with no reply: the agent's
    # may not be reachable yet although its states already are. Asked again then
    # (no agent got it), until the timeout.
    deadline = time.monotonic() + timeout_s
    while True:
        replies = list(
            session.get(keys.cmd(vehicle_id), payload=payload, timeout=timeout_s)
        )
        if replies or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    assert replies, f"no reply to {kind}"
    assert replies[0].ok is not None
    return decode(replies[0].ok.payload.to_bytes(), CommandReply)


class Planner:
    """The planner's side: a liveliness token and a 15 Hz setpoint stream."""

    def __init__(
        self,
        session: zenoh.Session,
        keys: Keys,
        vehicle_id: str,
        velocity_mps: tuple[float, float] = (0.8, 0.0),
        height_m: float = 3.0,
        mission_id: str = "m-1",
    ) -> None:
        self._session = session
        self._keys = keys
        self.vehicle_id = vehicle_id
        self.velocity_mps = velocity_mps
        self.height_m = height_m
        self.mission_id = mission_id
        self.sent: list[bytes] = []
        self._publisher = session.declare_publisher(keys.setpoint(vehicle_id))
        self._token: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._token = self._session.liveliness().declare_token(self._keys.planner_alive)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        seq = 0
        while not self._stop.is_set():
            seq += 1
            payload = encode(
                Setpoint(
                    seq=seq,
                    stamp_s=time.time(),
                    vehicle_id=self.vehicle_id,
                    mission_id=self.mission_id,
                    velocity_mps=self.velocity_mps,
                    height_m=self.height_m,
                )
            )
            self._publisher.put(payload)
            self.sent.append(payload)
            time.sleep(1.0 / 15.0)

    def stop(self, token: bool = True) -> None:
        """Stop the stream; with ``token`` the planner's liveliness goes too."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if token and self._token is not None:
            self._token.undeclare()
            self._token = None

    def replay(self, payloads: list[bytes], rate_hz: float = 15.0) -> None:
        """Put recorded payloads again, as they were."""
        for payload in payloads:
            self._publisher.put(payload)
            time.sleep(1.0 / rate_hz)


class TcpProxy:
    """A loopback TCP relay that a test can cut (drop every connection, refuse new
    ones), cut one way (``drop_replies``) and restore."""

    def __init__(self, target_port: int) -> None:
        self.target_port = target_port
        self._listener = socket.socket()
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", 0))
        self._listener.listen(4)
        self._listener.settimeout(0.2)
        self.port = int(self._listener.getsockname()[1])
        self._cut = threading.Event()
        self._replies_dropped = threading.Event()
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self._sockets: list[socket.socket] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self._closed.is_set():
            try:
                client, _ = self._listener.accept()
            except OSError:
                continue
            if self._cut.is_set():
                client.close()
                continue
            try:
                upstream = socket.create_connection(("127.0.0.1", self.target_port))
            except OSError:
                client.close()
                continue
            with self._lock:
                self._sockets += [client, upstream]
            for a, b, reply in ((client, upstream, False), (upstream, client, True)):
                threading.Thread(
                    target=self._pipe, args=(a, b, reply), daemon=True
                ).start()

    def _pipe(self, source: socket.socket, sink: socket.socket, reply: bool) -> None:
        with contextlib.suppress(OSError):
            while not self._cut.is_set():
                data = source.recv(65536)
                if not data:
                    break
                if not (reply and self._replies_dropped.is_set()):
                    sink.sendall(data)
        for s in (source, sink):
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
            with contextlib.suppress(OSError):
                s.close()

    def cut(self) -> None:
        self._cut.set()
        with self._lock:
            sockets, self._sockets = self._sockets, []
        for s in sockets:
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
            with contextlib.suppress(OSError):
                s.close()

    def drop_replies(self) -> None:
        """A one-way cut: what the client sends still reaches the target, what the
        target sends is read and dropped. Connections stay up and new ones are made
        (cut the same way) until ``restore``."""
        self._replies_dropped.set()

    def restore(self) -> None:
        self._replies_dropped.clear()
        self._cut.clear()

    def close(self) -> None:
        self._closed.set()
        self.cut()
        self._listener.close()


def wait_mode(
    watcher: Watcher, mode: FlightMode, timeout_s: float, since_s: float = 0.0
) -> float:
    """Wait until the vehicle reports ``mode`` (after ``since_s``); when it did."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        t = watcher.first_mode_after(mode, since_s)
        if t is not None:
            return t
        time.sleep(0.05)
    raise AssertionError(
        f"no {mode} within {timeout_s:.0f} s (last state: {watcher.latest()})"
    )


__all__ = [
    "CMAC",
    "CommandKind",
    "Planner",
    "TcpProxy",
    "Watcher",
    "command",
    "open_router",
    "wait_mode",
]
