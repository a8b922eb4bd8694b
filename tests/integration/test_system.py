"""The whole system as separate processes over a real Zenoh router on loopback.

``groundstation serve`` and three ``vehicle-agent`` processes: a holding-pattern
mission started through the REST API forms a ring with no two vehicles closer than
1.5 m; when the planner process is killed, every agent holds within its setpoint
time-to-live and lands within 6 s.
"""

import threading
import time

import httpx
import numpy as np
import pytest
import zenoh

from groundstation.protocol import (
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Keys,
    VehicleState,
    decode,
)
from groundstation.scenarios.holding import takeoff_layout_m
from tests.conftest import free_port, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

TOKEN = "integration-token"
IDS = ["uav-01", "uav-02", "uav-03"]


class Observer:
    """A peer session recording every vehicle's states and events."""

    def __init__(self, locator: str) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", f'["{locator}"]')
        self.session = zenoh.open(conf)
        self.lock = threading.Lock()
        self.states: dict[str, list[tuple[float, VehicleState]]] = {v: [] for v in IDS}
        self.events: list[tuple[float, Event]] = []
        keys = Keys()
        self.subs = [
            self.session.declare_subscriber(keys.all_states, self._on_state),
            self.session.declare_subscriber(keys.all_events, self._on_event),
        ]

    def _on_state(self, sample) -> None:
        state = decode(sample.payload.to_bytes(), VehicleState)
        with self.lock:
            self.states.setdefault(state.vehicle_id, []).append(
                (time.monotonic(), state)
            )

    def _on_event(self, sample) -> None:
        event = decode(sample.payload.to_bytes(), Event)
        with self.lock:
            self.events.append((time.monotonic(), event))

    def latest(self) -> dict[str, VehicleState]:
        with self.lock:
            return {v: s[-1][1] for v, s in self.states.items() if s}

    def close(self) -> None:
        for sub in self.subs:
            sub.undeclare()
        self.session.close()


RING_BAND_M = (5.0, 10.0)
"""Distance from the origin of a vehicle on the 7 m ring [m]: the bound the test
asserts on the mean radius; the take-off circle (2.6 m) is well outside it."""
RING_SETTLED_S = 3.0
"""The ring counts as formed once every vehicle's states of this long were all on
the band [s]."""
RING_TIMEOUT_S = 90.0
"""Longest wait for the ring after every vehicle tracks [s]."""


def ring_positions(observer: Observer, since: float) -> np.ndarray:
    """(T, M, 2): the horizontal positions since ``since``, the last T states of
    each vehicle, T the fewest any vehicle has."""
    with observer.lock:
        series = {
            v: [s.position_m for t, s in observer.states[v] if t >= since] for v in IDS
        }
    n = min(len(s) for s in series.values())
    if n == 0:
        return np.zeros((0, len(IDS), 2))
    positions = np.array([[p[:2] for p in series[v][-n:]] for v in IDS])
    return positions.transpose(1, 0, 2)


def test_ring_then_planner_killed(router_locator, processes):
    api_port = free_port()
    api = f"http://127.0.0.1:{api_port}"
    layout = takeoff_layout_m(len(IDS))
    for i, vehicle_id in enumerate(IDS):
        processes.start(
            vehicle_id,
            "-m",
            "vehicle_agent",
            "--id",
            vehicle_id,
            "--backend",
            "sim",
            "--connect",
            router_locator,
            f"--start-enu={layout[i][0]:.2f},{layout[i][1]:.2f}",
            "--seed",
            "0",
        )
    planner = processes.start(
        "groundstation",
        "-m",
        "groundstation",
        "serve",
        "--connect",
        router_locator,
        "--port",
        str(api_port),
        env={"GS_API_TOKEN": TOKEN},
    )
    observer = Observer(router_locator)
    try:
        client = httpx.Client(base_url=api, timeout=5.0)

        def api_up() -> bool:
            try:
                health = client.get("/api/v1/health").json()
            except httpx.HTTPError:
                return False
            return health["status"] == "ok" and health["vehicles_alive"] == 3

        wait_for(api_up, 120, "the API and three live vehicles")
        r = client.post(
            "/api/v1/missions",
            json={"scenario": "holding"},
            headers={"Authorization": f"Bearer {TOKEN}"},
        )
        assert r.status_code == 201, r.text

        def all_tracking() -> bool:
            latest = observer.latest()
            return len(latest) == 3 and all(
                s.mode == FlightMode.TRACKING for s in latest.values()
            )

        wait_for(all_tracking, 60, "every vehicle tracking the planner")
        tracking_since = time.monotonic()

        def ring_formed() -> bool:
            """Every vehicle on the ring band for the last RING_SETTLED_S, the
            mean radius of the last third of the positions in it, and more than
            100 setpoints received by each."""
            if time.monotonic() - tracking_since < RING_SETTLED_S:
                return False
            latest = observer.latest()
            if len(latest) < 3 or any(
                s.setpoints_received <= 100 for s in latest.values()
            ):
                return False
            positions = ring_positions(observer, tracking_since)
            if len(positions) < 3:
                return False
            recent_s = time.monotonic() - RING_SETTLED_S
            with observer.lock:
                recent = [
                    s.position_m
                    for v in IDS
                    for t, s in observer.states[v]
                    if t >= recent_s
                ]
            settled = bool(recent) and all(
                RING_BAND_M[0] <= np.hypot(p[0], p[1]) <= RING_BAND_M[1] for p in recent
            )
            last = positions[-len(positions) // 3 :]
            mean = np.hypot(last[..., 0], last[..., 1]).mean()
            return settled and RING_BAND_M[0] <= mean <= RING_BAND_M[1]

        wait_for(ring_formed, RING_TIMEOUT_S, "the ring formed")
        print(f"ring formed {time.monotonic() - tracking_since:.1f} s after tracking")

        # The ring: the last third of the positions since tracking on it, and
        # separation since tracking.
        positions = ring_positions(observer, tracking_since)  # (T, M, 2)
        n = len(positions)
        diffs = positions[:, :, None, :] - positions[:, None, :, :]
        dist = np.hypot(diffs[..., 0], diffs[..., 1])
        iu = np.triu_indices(3, 1)
        assert dist[:, iu[0], iu[1]].min() >= 1.5
        last = positions[-n // 3 :]
        radius = np.hypot(last[..., 0], last[..., 1])
        assert 5.0 <= radius.mean() <= 10.0, radius.mean()
        assert all(s.setpoints_received > 100 for s in observer.latest().values())

        # Kill the planner: hold within the ttl, land within 6 s.
        processes.kill(planner)
        killed_at = time.monotonic()

        def failsafe_times(failsafes: set[Failsafe]) -> dict[str, float]:
            with observer.lock:
                out: dict[str, float] = {}
                for t, e in observer.events:
                    if (
                        t >= killed_at
                        and e.kind == EventKind.FAILSAFE_ENTERED
                        and e.failsafe in failsafes
                    ):
                        out.setdefault(e.vehicle_id, t - killed_at)
                return out

        def modes_seen(mode: FlightMode) -> dict[str, float]:
            with observer.lock:
                out: dict[str, float] = {}
                for v in IDS:
                    for t, s in observer.states[v]:
                        if t >= killed_at and s.mode == mode:
                            out[v] = t - killed_at
                            break
                return out

        wait_for(
            lambda: len(modes_seen(FlightMode.LANDING)) == 3,
            10,
            "every vehicle landing",
        )
        hold = modes_seen(FlightMode.HOLD)
        landing = modes_seen(FlightMode.LANDING)
        stale = failsafe_times({Failsafe.SETPOINT_STALE})
        assert set(hold) == set(IDS), f"no hold seen: {hold}"
        assert max(hold.values()) <= 0.5 + 0.25, hold
        assert set(stale) == set(IDS)
        assert max(landing.values()) <= 6.0, landing
        assert set(failsafe_times({Failsafe.LINK_LOST, Failsafe.PLANNER_LOST})) == (
            set(IDS)
        )
    finally:
        observer.close()
