"""Planner shards over a real router: two shards fly the ring, a killed shard's
vehicles go to the other, and with none left the ground station plans itself.

One ``groundstation serve --planner-shards``, two ``groundstation planner-shard``
processes (``a`` and ``b``) and six simulated agents in one ``vehicle_agent
--swarm 6`` process. The test's own Zenoh session sees every ShardPlan, setpoint
and state. While the ring flies, each shard plans three vehicles against the
other's plans: no two vehicles come closer than a metre, the pairs across the
shard border included. Shard b is killed (SIGKILL): shard a plans all six within
the setpoints' time-to-live, and no vehicle leaves tracking. Shard a is killed
too: the ground station plans every vehicle itself, and again none holds.
"""

import itertools
import threading
import time

import httpx
import numpy as np
import pytest
import zenoh

from groundstation.protocol import (
    FlightMode,
    Keys,
    ShardPlan,
    VehicleState,
    decode,
)
from groundstation.scenarios.holding import default_holding_params
from tests.conftest import Processes, free_port, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(240)]

TOKEN = "shards-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
IDS = tuple(f"uav-{i:02d}" for i in range(1, 7))
TTL_S = 0.5
"""The ground station's setpoint time-to-live (default settings) [s]."""
RING_RADIUS_M = default_holding_params(len(IDS)).radius_m
"""The holding mission's ring for six vehicles [m]."""
RING_TOLERANCE_M = 2.0
"""A vehicle is on the ring within this of its radius [m]; the take-off circle
(4.5 m) is outside it."""
RING_SETTLED_S = 2.0
"""The ring counts as formed once every vehicle's states of this long were all on
it [s]."""
WATCH_S = 4 * TTL_S
"""How long the test watches that no vehicle leaves tracking after a change of
planner [s]: a vehicle whose setpoints stop holds within one time-to-live, and
its next state (25 Hz) says so; four of them leave room for a late one."""


class Watcher:
    """The test's own session: shard plans, states (mode and position)."""

    def __init__(self, locator: str) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", f'["{locator}"]')
        self.session = zenoh.open(conf)
        self.lock = threading.Lock()
        self.plans: list[tuple[float, ShardPlan]] = []
        self.states: list[tuple[float, VehicleState]] = []
        keys = Keys()
        self.subs = [
            self.session.declare_subscriber(keys.all_shard_plans, self._on_plan),
            self.session.declare_subscriber(keys.all_states, self._on_state),
        ]

    def _on_plan(self, sample: zenoh.Sample) -> None:
        plan = decode(sample.payload.to_bytes(), ShardPlan)
        with self.lock:
            self.plans.append((time.monotonic(), plan))

    def _on_state(self, sample: zenoh.Sample) -> None:
        state = decode(sample.payload.to_bytes(), VehicleState)
        with self.lock:
            self.states.append((time.monotonic(), state))

    def members_since(self, since_s: float) -> dict[str, set[str]]:
        """Each shard's vehicles in its plans since since_s."""
        out: dict[str, set[str]] = {}
        with self.lock:
            for t, plan in self.plans:
                if t >= since_s:
                    out.setdefault(plan.shard, set()).update(
                        v.vehicle_id for v in plan.vehicles
                    )
        return out

    def latest_modes(self) -> dict[str, FlightMode]:
        with self.lock:
            return {s.vehicle_id: s.mode for _, s in self.states}

    def on_ring(self, since_s: float) -> bool:
        """Every vehicle put states since since_s, all of them on the ring."""
        with self.lock:
            recent = [s for t, s in self.states if t >= since_s]
        return {s.vehicle_id for s in recent} == set(IDS) and all(
            abs(np.hypot(*s.position_m[:2]) - RING_RADIUS_M) <= RING_TOLERANCE_M
            for s in recent
        )

    def close(self) -> None:
        for sub in self.subs:
            sub.undeclare()
        self.session.close()


def _shard(processes: Processes, name: str, locator: str) -> object:
    return processes.start(
        f"shard-{name}",
        "-m",
        "groundstation",
        "planner-shard",
        "--shard",
        name,
        "--connect",
        locator,
    )


def _min_separations(
    states: list[tuple[float, VehicleState]], shard_of: dict[str, str]
) -> tuple[float, float]:
    """(any pair, pairs of different shards): the least distance between two
    vehicles' states less than 50 ms apart [m]."""
    latest: dict[str, tuple[float, np.ndarray]] = {}
    least, border = np.inf, np.inf
    for t, s in states:
        latest[s.vehicle_id] = (t, np.array(s.position_m[:2]))
        for a, b in itertools.combinations(sorted(latest), 2):
            (ta, pa), (tb, pb) = latest[a], latest[b]
            if abs(ta - tb) > 0.05:
                continue
            d = float(np.hypot(*(pa - pb)))
            least = min(least, d)
            if shard_of.get(a) != shard_of.get(b):
                border = min(border, d)
    return least, border


def _health(api: httpx.Client) -> dict[str, object]:
    try:
        r = api.get("/api/v1/health")
    except httpx.HTTPError:
        return {}
    return r.json() if r.status_code == 200 else {}  # type: ignore[no-any-return]


def _serve_sharded(processes: Processes, locator: str) -> httpx.Client:
    """``groundstation serve --planner-shards``; a client of its API."""
    port = free_port()
    processes.start(
        "gs",
        "-m",
        "groundstation",
        "serve",
        "--planner-shards",
        "--connect",
        locator,
        "--port",
        str(port),
        env={"GS_API_TOKEN": TOKEN},
    )
    return httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=5.0)


def _fly_when_both_shards_are_up(api: httpx.Client, watcher: Watcher) -> None:
    """Wait for the six vehicles and shards a and b, start the holding mission,
    wait until every vehicle tracks."""
    seen: dict[str, object] = {}

    def health() -> dict[str, object]:
        seen.clear()
        seen.update(_health(api))
        return seen

    wait_for(
        lambda: (
            (h := health()).get("vehicles_alive") == len(IDS)
            and h.get("planner_shards") == ["a", "b"]
        ),
        120,
        lambda: f"the API, six live vehicles and both shards (last health: {seen})",
        0.5,
    )
    r = api.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH)
    assert r.status_code == 201, r.text
    wait_for(
        lambda: (
            (m := watcher.latest_modes()).keys() == set(IDS)
            and all(v == FlightMode.TRACKING for v in m.values())
        ),
        90,
        "every vehicle tracking",
        0.2,
    )


def test_two_shards_fly_the_ring_and_a_killed_shards_vehicles_fly_on(
    router_locator: str, processes: Processes
) -> None:
    processes.start_sim_swarm(router_locator, len(IDS))
    shard_a = _shard(processes, "a", router_locator)
    shard_b = _shard(processes, "b", router_locator)
    api = _serve_sharded(processes, router_locator)
    watcher = Watcher(router_locator)
    try:
        _fly_when_both_shards_are_up(api, watcher)
        flying_s = time.monotonic()

        def border_planned() -> bool:
            with watcher.lock:
                return any(
                    p.neighbour_pairs > 0 for t, p in watcher.plans if t >= flying_s
                )

        wait_for(  # the ring forms, planned in two shards
            lambda: (
                time.monotonic() - flying_s > 1.0 + RING_SETTLED_S
                and watcher.on_ring(time.monotonic() - RING_SETTLED_S)
                and len(watcher.members_since(flying_s + 1.0)) == 2
                and border_planned()
            ),
            60,
            "the ring formed, planned in two shards",
            0.2,
        )
        print(f"ring formed {time.monotonic() - flying_s:.1f} s after tracking")

        members = watcher.members_since(flying_s + 1.0)
        assert members.keys() == {"a", "b"}, members
        assert members["a"].isdisjoint(members["b"])
        assert members["a"] | members["b"] == set(IDS)
        assert {len(v) for v in members.values()} == {3}
        shard_of = {v: s for s, vs in members.items() for v in vs}
        with watcher.lock:
            states = [(t, s) for t, s in watcher.states if t >= flying_s]
            pairs = [p.neighbour_pairs for t, p in watcher.plans if t >= flying_s]
        least, border = _min_separations(states, shard_of)
        print(f"two shards: min separation {least:.2f} m, across shards {border:.2f} m")
        assert least > 1.0
        assert border > 1.0
        assert max(pairs) > 0, "no pair across the border was ever planned"

        processes.kill(shard_b)  # type: ignore[arg-type]
        killed_s = time.monotonic()
        wait_for(
            lambda: watcher.members_since(killed_s).get("a") == set(IDS),
            5,
            "shard a planning all six",
            0.05,
        )
        with watcher.lock:
            all_six = min(
                t
                for t, p in watcher.plans
                if t >= killed_s and p.shard == "a" and len(p.vehicles) == len(IDS)
            )
        print(
            f"shard b killed: shard a planned all six {all_six - killed_s:.3f} s later"
        )
        assert all_six - killed_s < TTL_S
        # A window, not a condition: that no vehicle leaves tracking under shard
        # a alone shows only by watching for a while (checked below).
        time.sleep(WATCH_S)

        processes.kill(shard_a)  # type: ignore[arg-type]
        local_s = time.monotonic()
        wait_for(
            lambda: _health(api).get("planner_shards") == [],
            5,
            "the ground station without shards",
            0.1,
        )
        # A window, not a condition: planned in the ground station itself, no
        # vehicle leaves tracking and no shard plans (checked below) for longer
        # than the second a shard's last plans may still take to arrive.
        time.sleep(max(0.0, local_s + 1.0 + WATCH_S - time.monotonic()))
        with watcher.lock:
            left = {
                (s.vehicle_id, s.mode)
                for t, s in watcher.states
                if t >= flying_s and s.mode != FlightMode.TRACKING
            }
        assert not left, f"vehicles left tracking: {left}"
        assert watcher.members_since(local_s + 1.0) == {}
        assert _health(api).get("mission_phase") == "running"

        stop = api.post("/api/v1/missions/current/stop", headers=AUTH)
        assert stop.status_code == 202, stop.text
        wait_for(
            lambda: all(
                m in (FlightMode.LANDED, FlightMode.DISARMED)
                for m in watcher.latest_modes().values()
            ),
            40,
            "every vehicle landed",
            0.5,
        )
    finally:
        watcher.close()
        api.close()


def test_a_lying_shard_costs_no_tick_and_no_vehicle_leaves_tracking(
    router_locator: str, processes: Processes
) -> None:
    """Shard b puts a bad plan every tick (``tests/integration/lying_shard.py``:
    a short path, the other shard's vehicles, 1 024 ids, another mission, in
    turn). The ground station refuses each and plans b's vehicles itself; shard
    a keeps none of b's lies as a neighbour's path. The ring forms and flies, every
    vehicle gets its setpoints at the planner's rate, none leaves tracking."""
    processes.start_sim_swarm(router_locator, len(IDS))
    _shard(processes, "a", router_locator)
    processes.start(
        "shard-b-lying", "-m", "tests.integration.lying_shard", "b", router_locator
    )
    api = _serve_sharded(processes, router_locator)
    watcher = Watcher(router_locator)
    setpoints: dict[str, list[float]] = {v: [] for v in IDS}
    keys = Keys()

    def on_setpoint(sample: zenoh.Sample) -> None:
        vehicle = str(sample.key_expr).split("/")[-2]
        if vehicle in setpoints:
            setpoints[vehicle].append(time.monotonic())

    sub = watcher.session.declare_subscriber(keys.all_setpoints, on_setpoint)
    try:
        _fly_when_both_shards_are_up(api, watcher)
        flying_s = time.monotonic()
        wait_for(
            lambda: (
                time.monotonic() - flying_s > 1.0 + RING_SETTLED_S
                and watcher.on_ring(time.monotonic() - RING_SETTLED_S)
            ),
            60,
            "the ring formed with shard b lying",
            0.2,
        )
        formed_s = time.monotonic()
        print(f"ring formed {formed_s - flying_s:.1f} s after tracking")
        # A window, not a condition: that no tick is lost shows only over time.
        time.sleep(5.0)
        until_s = time.monotonic()
        rates = {
            v: sum(formed_s <= t < until_s for t in ts) / (until_s - formed_s)
            for v, ts in setpoints.items()
        }
        print("setpoints per second with shard b lying:", rates)
        assert min(rates.values()) >= 12.0, rates  # the planner's 15 Hz
        with watcher.lock:
            left = {
                (s.vehicle_id, s.mode)
                for t, s in watcher.states
                if t >= flying_s and s.mode != FlightMode.TRACKING
            }
            lies = sum(1 for t, p in watcher.plans if p.shard == "b" and t >= flying_s)
            states = [(t, s) for t, s in watcher.states if t >= flying_s]
        assert not left, f"vehicles left tracking: {left}"
        assert lies > 50, "shard b was not lying"
        refused = _health(api).get("planner_shard_refusals")
        print(f"shard b's plans seen: {lies}; refused by the ground station: {refused}")
        assert isinstance(refused, dict), refused
        assert set(refused) == {"b"}, refused
        assert refused["b"] >= 0.5 * lies  # those that came before their deadline
        least, _ = _min_separations(states, {})
        print(f"min separation with shard b lying: {least:.2f} m")
        assert least > 1.0
        stats = api.get("/api/v1/planner/stats").json()
        print("planner stats:", stats)
        assert stats["deadline_miss_ratio"] < 0.05, stats
    finally:
        sub.undeclare()
        watcher.close()
        api.close()
