"""The agent process over a real Zenoh router: take-off, tracking, failsafes.

A router-mode session in the test on a free loopback port (multicast scouting off)
plays the network; ``python -m vehicle_agent`` runs as a child process; the test
plays mission control (a TAKEOFF query) and the planner (a liveliness token and
setpoints at 15 Hz), then stops planning and watches the agent hold within the
setpoint's ttl and land within 6 s.
"""

import json
import signal
import sys
import threading
import time

import pytest
import zenoh

from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    FlightMode,
    Keys,
    Setpoint,
    VehicleState,
    decode,
    encode,
)
from tests.conftest import free_port, wait_for

pytestmark = pytest.mark.integration

VEHICLE = "uav-07"


def _session(mode: str, **endpoints: list[str]) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    for key, value in endpoints.items():
        config.insert_json5(f"{key}/endpoints", json.dumps(value))
    return zenoh.open(config)


class Watcher:
    """Latest state and every event of one vehicle, from Zenoh callbacks."""

    def __init__(self, session: zenoh.Session, keys: Keys) -> None:
        self.lock = threading.Lock()
        self.states: list[tuple[float, VehicleState]] = []
        self.events: list[tuple[float, Event]] = []
        self.alive = threading.Event()
        self._subs = [
            session.declare_subscriber(keys.state(VEHICLE), self._on_state),
            session.declare_subscriber(keys.event(VEHICLE), self._on_event),
            session.liveliness().declare_subscriber(
                keys.alive(VEHICLE), self._on_alive, history=True
            ),
        ]

    def _on_state(self, sample: zenoh.Sample) -> None:
        state = decode(sample.payload.to_bytes(), VehicleState)
        with self.lock:
            self.states.append((time.monotonic(), state))

    def _on_event(self, sample: zenoh.Sample) -> None:
        event = decode(sample.payload.to_bytes(), Event)
        with self.lock:
            self.events.append((time.monotonic(), event))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self.alive.set()

    def latest(self) -> VehicleState | None:
        with self.lock:
            return self.states[-1][1] if self.states else None

    def first_mode_after(self, mode: FlightMode, since_s: float) -> float | None:
        with self.lock:
            for t, s in self.states:
                if t >= since_s and s.mode is mode:
                    return t
        return None

    def first_event_after(self, kind: EventKind, since_s: float) -> Event | None:
        with self.lock:
            for t, e in self.events:
                if t >= since_s and e.kind is kind:
                    return e
        return None


def _query(session: zenoh.Session, key: str, payload: bytes) -> CommandReply:
    replies = list(session.get(key, payload=payload, timeout=2.0))
    assert replies, "no reply to the command"
    assert replies[0].ok is not None
    return decode(replies[0].ok.payload.to_bytes(), CommandReply)


def _command(kind: CommandKind, height_m: float | None = None) -> bytes:
    return encode(
        Command(
            seq=1, stamp_s=time.time(), vehicle_id=VEHICLE, kind=kind, height_m=height_m
        )
    )


def test_agent_takes_off_tracks_holds_and_lands_over_zenoh(processes):
    port = free_port()
    locator = f"tcp/127.0.0.1:{port}"
    router = _session("router", listen=[locator])
    keys = Keys()
    try:
        watcher = Watcher(router, keys)
        agent = processes.start(
            "agent",
            "-m",
            "vehicle_agent",
            "--id",
            VEHICLE,
            "--backend",
            "sim",
            "--mode",
            "client",
            "--connect",
            locator,
            "--start-enu",
            "1,2",
            "--seed",
            "3",
        )
        assert watcher.alive.wait(40.0), processes.log("agent")
        planner_token = router.liveliness().declare_token(keys.planner_alive)

        # Commands: malformed and refused ones get rejected replies, no crash.
        bad = _query(router, keys.cmd(VEHICLE), b"not a command")
        assert not bad.accepted
        refused = _query(router, keys.cmd(VEHICLE), _command(CommandKind.TAKEOFF))
        assert not refused.accepted  # no height
        reply = _query(router, keys.cmd(VEHICLE), _command(CommandKind.TAKEOFF, 2.0))
        assert reply.accepted, reply.reason
        wait_for(
            lambda: (s := watcher.latest()) is not None and s.mode is FlightMode.HOVER,
            10.0,
            "hover after take-off",
        )
        again = _query(router, keys.cmd(VEHICLE), _command(CommandKind.TAKEOFF, 2.0))
        assert not again.accepted

        # Plan at 15 Hz, with malformed payloads mixed in.
        publisher = router.declare_publisher(keys.setpoint(VEHICLE))
        stop_planning = threading.Event()
        malformed_sent = 0

        def plan() -> None:
            nonlocal malformed_sent
            seq = 0
            while not stop_planning.is_set():
                seq += 1
                publisher.put(
                    encode(
                        Setpoint(
                            seq=seq,
                            stamp_s=time.time(),
                            vehicle_id=VEHICLE,
                            mission_id="m",
                            velocity_mps=(1.0, 0.5),
                            height_m=2.5,
                        )
                    )
                )
                if seq % 10 == 0 and malformed_sent < 4:
                    publisher.put(b'{"type":"setpoint","velocity_mps":[NaN,1]}')
                    malformed_sent += 1
                time.sleep(1.0 / 15.0)

        planner = threading.Thread(target=plan, daemon=True)
        planner.start()
        wait_for(
            lambda: (
                (s := watcher.latest()) is not None and s.mode is FlightMode.TRACKING
            ),
            3.0,
            "tracking",
        )

        def tracked() -> bool:
            """What is asserted next: the stream flown, every malformed payload
            sent and rejected."""
            s = watcher.latest()
            return (
                s is not None
                and s.mode is FlightMode.TRACKING
                and abs(s.velocity_mps[0] - 1.0) <= 0.3
                and abs(s.velocity_mps[1] - 0.5) <= 0.3
                and s.setpoints_received > 40
                and malformed_sent == 4
                and s.setpoints_rejected >= malformed_sent
            )

        wait_for(tracked, 15.0, "the setpoint stream flown, malformed ones rejected")
        state = watcher.latest()
        assert state is not None
        assert state.mode is FlightMode.TRACKING
        assert state.velocity_mps[0] == pytest.approx(1.0, abs=0.3)
        assert state.velocity_mps[1] == pytest.approx(0.5, abs=0.3)
        assert state.target_height_m == pytest.approx(2.5)
        assert state.setpoints_received > 40
        assert state.setpoints_rejected >= malformed_sent == 4

        # The planner dies: no more setpoints, its token goes.
        stop_planning.set()
        planner.join()
        planner_token.undeclare()
        lost_s = time.monotonic()
        wait_for(
            lambda: watcher.first_mode_after(FlightMode.LANDING, lost_s) is not None,
            8.0,
            "landing",
        )
        hold_s = watcher.first_mode_after(FlightMode.HOLD, lost_s)
        assert hold_s is not None
        assert hold_s - lost_s <= 0.5 + 0.25  # ttl plus one state period and slack
        landing_s = watcher.first_mode_after(FlightMode.LANDING, lost_s)
        assert landing_s is not None
        assert landing_s - lost_s <= 6.0
        entered = watcher.first_event_after(EventKind.FAILSAFE_ENTERED, lost_s)
        assert entered is not None
        assert entered.failsafe is not None
        assert str(entered.failsafe) == "setpoint_stale"
        failsafes = {
            str(e.failsafe)
            for _, e in watcher.events
            if e.kind is EventKind.FAILSAFE_ENTERED
        }
        assert failsafes & {"link_lost", "planner_lost"}
        assert agent.poll() is None, processes.log("agent")

        # SIGINT stops it cleanly.
        agent.send_signal(signal.SIGINT)
        assert agent.wait(10) == 0, processes.log("agent")
    finally:
        router.close()


def test_cli_help_and_mavlink_backend_needs_a_connection():
    import subprocess

    out = subprocess.run(
        [sys.executable, "-m", "vehicle_agent", "--help"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 0
    assert "--swarm" in out.stdout
    assert "--mavlink-control" in out.stdout
    out = subprocess.run(
        [sys.executable, "-m", "vehicle_agent", "--backend", "mavlink"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2
    assert "--backend mavlink needs --mavlink CONNECTION" in out.stderr
