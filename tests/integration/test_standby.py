"""A hot standby over a real router: the leader killed mid-flight, no vehicle holds.

Two ``groundstation serve`` processes on one namespace (``GS_INSTANCE_ID`` gs-a,
then gs-b) and three simulated agents in one ``vehicle_agent --swarm 3`` process.
gs-a leads; gs-b refuses missions while it stands by. A holding mission is started
on gs-a; gs-b refuses to arm a vehicle, and a forged setpoint with a huge
fence epoch is refused by every agent. While every vehicle tracks, gs-a is
killed (SIGKILL). gs-b takes the
mission over: the test's own Zenoh session sees the first setpoint with gs-b's
fence within the setpoints' time-to-live of gs-a's last one, no agent enters
HOLD, and gs-b's API shows the same mission running. gs-a is started again, now
gs-b's standby; gs-b is stopped on purpose (SIGTERM): it hands the mission over to
gs-a rather than landing it, and again no vehicle leaves tracking. gs-a lands it
when stopped.
"""

import signal
import threading
import time

import httpx
import pytest
import zenoh

from groundstation.protocol import (
    FlightMode,
    Keys,
    MissionPhase,
    MissionState,
    Setpoint,
    VehicleState,
    World,
    decode,
    encode,
)
from tests.conftest import Processes, free_port, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(240)]

TOKEN = "standby-token"
IDS = ("uav-01", "uav-02", "uav-03")
AUTH = {"Authorization": f"Bearer {TOKEN}"}
TTL_S = 0.5
"""The ground station's setpoint time-to-live (default settings) [s]."""
WATCH_S = 4 * TTL_S
"""How long the test watches that no vehicle leaves tracking after a change of
leader [s]: a vehicle whose setpoints stop (or are fenced off) holds within one
time-to-live, and its next state (25 Hz) says so; four of them leave room for a
late one."""


class Watcher:
    """The test's own session: every setpoint's fence, every state's mode, and
    when the leader's mission states and worlds arrived."""

    def __init__(self, locator: str) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", f'["{locator}"]')
        self.session = zenoh.open(conf)
        self.lock = threading.Lock()
        self.setpoints: list[tuple[float, str, int]] = []
        self.modes: list[tuple[float, str, FlightMode]] = []
        self.missions: list[tuple[float, str, MissionPhase]] = []
        self.worlds: list[tuple[float, str]] = []
        keys = Keys()
        self.subs = [
            self.session.declare_subscriber(keys.all_setpoints, self._on_setpoint),
            self.session.declare_subscriber(keys.all_states, self._on_state),
            self.session.declare_subscriber(keys.mission, self._on_mission),
            self.session.declare_subscriber(keys.world, self._on_world),
        ]

    def _on_setpoint(self, sample: zenoh.Sample) -> None:
        sp = decode(sample.payload.to_bytes(), Setpoint)
        with self.lock:
            self.setpoints.append((time.monotonic(), sp.leader_id, sp.leader_epoch))

    def _on_state(self, sample: zenoh.Sample) -> None:
        s = decode(sample.payload.to_bytes(), VehicleState)
        with self.lock:
            self.modes.append((time.monotonic(), s.vehicle_id, s.mode))

    def _on_mission(self, sample: zenoh.Sample) -> None:
        m = decode(sample.payload.to_bytes(), MissionState)
        with self.lock:
            self.missions.append((time.monotonic(), m.mission_id, m.phase))

    def _on_world(self, sample: zenoh.Sample) -> None:
        w = decode(sample.payload.to_bytes(), World)
        with self.lock:
            self.worlds.append((time.monotonic(), w.mission_id))

    def latest_modes(self) -> dict[str, FlightMode]:
        with self.lock:
            return {v: m for _, v, m in self.modes}

    def mirrored_since(self, since_s: float, mission_id: str) -> bool:
        """The leader put a running mission state of ``mission_id`` and its world
        since ``since_s``, twice: a standby subscribed before then has the first
        by the time the second arrives here."""
        with self.lock:
            running = [
                t
                for t, m, phase in self.missions
                if t >= since_s and m == mission_id and phase == MissionPhase.RUNNING
            ]
            worlds = [t for t, m in self.worlds if t >= since_s and m == mission_id]
        return len(running) >= 2 and len(worlds) >= 2

    def sends_since(self, since_s: float, leader: str) -> bool:
        with self.lock:
            return any(t >= since_s and who == leader for t, who, _ in self.setpoints)

    def close(self) -> None:
        for sub in self.subs:
            sub.undeclare()
        self.session.close()


def _serve(processes: Processes, name: str, locator: str, port: int) -> object:
    return processes.start(
        name,
        "-m",
        "groundstation",
        "serve",
        "--connect",
        locator,
        "--port",
        str(port),
        env={"GS_INSTANCE_ID": name, "GS_API_TOKEN": TOKEN},
    )


def _health(client: httpx.Client) -> dict[str, object] | None:
    try:
        r = client.get("/api/v1/health")
    except httpx.HTTPError:
        return None
    return r.json() if r.status_code == 200 else None


def test_the_standby_takes_over_a_killed_leader_with_no_vehicle_holding(
    router_locator: str, processes: Processes
) -> None:
    processes.start_sim_swarm(router_locator, len(IDS))
    port_a, port_b = free_port(), free_port()
    leader = _serve(processes, "gs-a", router_locator, port_a)
    a = httpx.Client(base_url=f"http://127.0.0.1:{port_a}", timeout=5.0)
    b = httpx.Client(base_url=f"http://127.0.0.1:{port_b}", timeout=5.0)
    watcher = Watcher(router_locator)
    try:
        wait_for(
            lambda: (h := _health(a)) is not None and h["vehicles_alive"] == 3,
            120,
            "gs-a's API and three live vehicles",
            0.5,
        )
        _serve(processes, "gs-b", router_locator, port_b)
        wait_for(lambda: _health(b) is not None, 120, "gs-b's API", 0.5)

        health_b = _health(b)
        assert health_b is not None
        assert health_b["role"] == "standby"
        assert str(health_b["leader"]).startswith("gs-a ")
        refused = b.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH)
        assert refused.status_code == 409, refused.text
        assert "standby" in refused.text

        r = a.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH)
        assert r.status_code == 201, r.text
        mission_id = r.json()["mission_id"]
        wait_for(
            lambda: (
                (m := watcher.latest_modes()).keys() == set(IDS)
                and all(v == FlightMode.TRACKING for v in m.values())
            ),
            90,
            "every vehicle tracking gs-a's setpoints",
            0.2,
        )
        wait_for(  # gs-b mirrors the running mission (subscribed before it began)
            lambda: watcher.mirrored_since(0.0, mission_id),
            10,
            "two running mission states and worlds from gs-a",
            0.1,
        )

        # a standby commands no vehicle (KILL and land-all excepted)
        arm = b.post(
            "/api/v1/vehicles/uav-01/commands", json={"kind": "arm"}, headers=AUTH
        )
        assert arm.status_code == 409, arm.text
        assert "standby" in arm.text
        # one forged setpoint per vehicle with a huge epoch: refused by every
        # agent, which keeps following gs-a
        forged_s = time.monotonic()
        for vehicle in IDS:
            watcher.session.put(
                Keys().setpoint(vehicle),
                encode(
                    Setpoint(
                        seq=1,
                        stamp_s=time.time(),
                        vehicle_id=vehicle,
                        mission_id=mission_id,
                        velocity_mps=(0.0, 0.0),
                        height_m=2.0,
                        leader_epoch=2**53,
                        leader_id="forger",
                    )
                ),
            )
        # A window, not a condition: that no agent follows the forger shows only
        # by watching gs-a's setpoints being flown for a while.
        time.sleep(WATCH_S)
        with watcher.lock:
            left = {
                (v, m)
                for t, v, m in watcher.modes
                if t >= forged_s and m != FlightMode.TRACKING
            }
        assert not left, f"vehicles left tracking after the forged fence: {left}"

        processes.kill(leader)  # type: ignore[arg-type]
        killed_s = time.monotonic()

        def gs_b_sends() -> bool:
            with watcher.lock:
                return any(who == "gs-b" for _, who, _ in watcher.setpoints)

        wait_for(gs_b_sends, 10, "setpoints from gs-b")
        # A window, not a condition: that the vehicles fly on under gs-b (none
        # leaves tracking, checked below) shows only by watching for a while.
        time.sleep(WATCH_S)

        with watcher.lock:
            setpoints = list(watcher.setpoints)
            modes = list(watcher.modes)
        last_a = max(t for t, who, _ in setpoints if who == "gs-a")
        first_b = min(t for t, who, _ in setpoints if who == "gs-b")
        epoch_a = max(e for _, who, e in setpoints if who == "gs-a")
        epoch_b = min(e for _, who, e in setpoints if who == "gs-b")
        gap_s = first_b - last_a
        print(
            f"takeover: {first_b - killed_s:.3f} s after the kill, "
            f"{gap_s:.3f} s between the leaders' setpoints"
        )
        assert epoch_b > epoch_a
        assert gap_s < TTL_S, f"setpoint gap {gap_s:.3f} s at the takeover"
        held = {
            (v, m) for t, v, m in modes if t >= killed_s and m != FlightMode.TRACKING
        }
        assert not held, f"vehicles left tracking after the kill: {held}"
        assert not [
            t for t, who, _ in setpoints if who == "gs-a" and t > killed_s + 0.2
        ]

        health_b = _health(b)
        assert health_b is not None
        assert health_b["role"] == "leader"
        current = b.get("/api/v1/missions/current")
        assert current.status_code == 200, current.text
        assert current.json()["mission_id"] == mission_id
        assert current.json()["phase"] == "running"

        # gs-a again, as gs-b's standby; gs-b stopped on purpose hands over
        _serve(processes, "gs-a", router_locator, port_a)
        wait_for(lambda: _health(a) is not None, 120, "gs-a's API again", 0.5)
        standby_up_s = time.monotonic()
        again = a.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH)
        assert again.status_code == 409, again.text
        assert "gs-b" in again.text
        wait_for(  # gs-a mirrors gs-b's mission (subscribed before its API was up)
            lambda: watcher.mirrored_since(standby_up_s, mission_id),
            10,
            "two running mission states and worlds from gs-b",
            0.1,
        )
        second = next(p for name, p in processes.children if name == "gs-b")
        processes.kill(second, signal.SIGTERM)
        stopped_s = time.monotonic()
        wait_for(
            lambda: (
                (c := a.get("/api/v1/missions/current")).status_code == 200
                and c.json()["mission_id"] == mission_id
            ),
            10,
            "gs-a flying the mission again",
            0.2,
        )
        wait_for(
            lambda: watcher.sends_since(stopped_s, "gs-a"),
            10,
            "setpoints from gs-a again",
        )
        # A window, not a condition: that no vehicle leaves tracking after the
        # handover (checked below) shows only by watching for a while.
        time.sleep(WATCH_S)
        with watcher.lock:
            after = [(v, m) for t, v, m in watcher.modes if t >= stopped_s]
        assert {m for _, m in after} == {FlightMode.TRACKING}, set(after)
        assert "handing it over to the standby (gs-a)" in processes.log("gs-b")

        stop = a.post("/api/v1/missions/current/stop", headers=AUTH)
        assert stop.status_code == 202, stop.text
        wait_for(
            lambda: all(
                m in (FlightMode.LANDED, FlightMode.DISARMED)
                for m in watcher.latest_modes().values()
            ),
            40,
            "every vehicle landed by gs-a",
            0.5,
        )
    finally:
        watcher.close()
        a.close()
        b.close()
