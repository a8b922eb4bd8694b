"""Faults survived: links cut, packets dropped, router and ground station killed.

Each test runs the real commands on network namespaces (``swarm.py``): a router,
``groundstation serve``, two agents in one namespace and a third, ``uav-03``, alone
in another. A holding mission is started through the API and the fault is made
while every vehicle tracks. What the ground station reports comes from GET
/vehicles; what the agents did during the fault, from their own logs. Deadlines
are the agents' (``failsafe_limits`` of default ``AgentSettings``) and the
ground station's setpoint time-to-live.
"""

import json
import math
import signal
import time
from pathlib import Path
from typing import Any

import pytest

from groundstation.scenarios.holding import default_holding_params
from groundstation.settings import GroundstationSettings
from tests.conftest import wait_for
from tests.integration.netns.swarm import IDS, SOLO, Sample, Swarm
from vehicle_agent.__main__ import failsafe_limits
from vehicle_agent.settings import AgentSettings

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(180)]

LIMITS = failsafe_limits(AgentSettings())
TTL_S = min(GroundstationSettings().setpoint_ttl_s, LIMITS.max_setpoint_ttl_s)
SLACK_S = 0.5
"""Scheduling slack on a loaded 2-core machine: the last setpoint arrives up to a
planner period before the fault, the agent sees its age at its next tick, and the
log line is written after that [s]."""
EARLY_S = 0.1
"""A deadline counted from the last setpoint may fire this much before one counted
from the fault: a planner period (1/15 s) and the log's millisecond stamp [s]."""
OTHERS = tuple(v for v in IDS if v != SOLO)
AIRBORNE = {"takeoff", "hover", "tracking", "hold", "landing", "returning"}
LAND_FAILSAFES = {"link_lost", "planner_lost"}
WATCH_S = 4 * TTL_S
"""How long a test watches that nothing more happens after a fault has settled
[s]: a vehicle whose setpoints stop again holds within one time-to-live."""
SHORT_CUT_S = 2.0
"""The short cut: longer than the setpoint TTL (the vehicle holds), shorter than
``link_lost_s`` (it does not land) [s]."""
LONG_CUT_S = 10.0
"""The long cut: past ``link_lost_s`` (the vehicle lands), and the link returns
while it is still landing from its 6 m [s]."""
ROUTER_DOWN_S = 1.0
"""How long the router stays dead before it is started again: with its start,
longer than the setpoint TTL (every vehicle holds) [s]."""


def fly(swarm: Swarm, *, token_file: bool = False) -> None:
    """Start everything, start a holding mission, wait until all vehicles track
    on the ring (the GET /vehicles poller running)."""
    swarm.start_all(token_file=token_file)
    wait_for(swarm.api_ready, 60, "the API with three live vehicles", 0.5)
    r = swarm.start_mission()
    assert r.status == 201, r.body
    wait_for(swarm.all_tracking, 60, "every vehicle tracking", 0.5)
    polled_s = time.time()
    swarm.start_polling()
    wait_for(
        lambda: any(
            _on_the_ring(sample) for sample in swarm.samples_between(polled_s, math.inf)
        ),
        30,
        "a polled GET /vehicles answer with every vehicle tracking on the ring",
        0.1,
    )


def _on_the_ring(sample: Sample) -> bool:
    """Every vehicle tracking within RING_TOLERANCE_M of the holding ring."""
    radius_m = default_holding_params(len(IDS)).radius_m
    for v in IDS:
        seen = sample.vehicles.get(v)
        if seen is None or seen["mode"] != "tracking" or seen["position_m"] is None:
            return False
        east_m, north_m, _ = seen["position_m"]
        if abs(math.hypot(east_m, north_m) - radius_m) > RING_TOLERANCE_M:
            return False
    return True


def assert_tracking_throughout(samples: list[Sample], ids: tuple[str, ...]) -> None:
    assert samples, "no GET /vehicles answer in the window"
    for sample in samples:
        for v in ids:
            assert sample.vehicles[v]["mode"] == "tracking", (v, sample)


def assert_held_within_ttl(swarm: Swarm, vehicle_id: str, fault_s: float) -> float:
    """The first mode change since the fault is tracking -> hold, in time."""
    log = swarm.agent_log()
    changes = log.modes_of(vehicle_id, fault_s)
    assert changes, f"{vehicle_id}: no mode change after the fault"
    first = changes[0]
    assert (first.old, first.new) == ("tracking", "hold"), first
    assert "setpoint_stale" in log.entered(vehicle_id, fault_s)
    held_after_s = first.wall_s - fault_s
    assert held_after_s <= TTL_S + SLACK_S, f"{vehicle_id} held {held_after_s:.2f} s"
    return held_after_s


def assert_no_tracebacks(swarm: Swarm, names: tuple[str, ...]) -> None:
    for name in names:
        assert "Traceback" not in swarm.topo.log(name), f"{name} logged a traceback"


def test_link_cut_2s_solo_holds_then_tracks(swarm: Swarm) -> None:
    fly(swarm)
    cut_s = time.time()
    swarm.topo.cut("solo")
    time.sleep(SHORT_CUT_S)  # the fault itself, not a wait
    swarm.topo.restore("solo")

    def solo_back() -> bool:
        v = swarm.vehicles().get(SOLO)
        return bool(
            v and v["alive"] and v["mode"] == "tracking" and v["state_age_s"] < 0.5
        )

    wait_for(solo_back, 20, f"{SOLO} tracking again with fresh states", 0.25)
    back_s = time.time()
    # A window, not a condition: that uav-03 does not land and the others do
    # not leave tracking shows only by watching, until a link_lost counted from
    # the cut would have fired (and a state of it reached the poller).
    time.sleep(max(0.0, cut_s + LIMITS.link_lost_s + SLACK_S - time.time()))

    log = swarm.agent_log()
    held_after_s = assert_held_within_ttl(swarm, SOLO, cut_s)
    solo_modes = [m.new for m in log.modes_of(SOLO, cut_s)]
    assert solo_modes[-1] == "tracking", solo_modes
    assert not set(solo_modes) & {"landing", "landed"}, solo_modes
    assert not set(log.entered(SOLO, cut_s)) & LAND_FAILSAFES
    for v in OTHERS:
        assert not log.modes_of(v, cut_s), log.modes_of(v, cut_s)
    assert_tracking_throughout(swarm.samples_between(cut_s, time.time()), OTHERS)
    solo = swarm.vehicles()[SOLO]
    assert solo["alive"], solo
    assert solo["lost_age_s"] is None, solo
    assert solo["failsafe"] is None, solo
    assert swarm.mission_phase() == "running"
    print(
        f"\n2 s cut: {SOLO} held {held_after_s:.2f} s after the cut, "
        f"tracking again {back_s - cut_s - SHORT_CUT_S:.2f} s after the link "
        "returned"
    )


def test_link_cut_10s_solo_lands_by_link_lost(swarm: Swarm) -> None:
    fly(swarm)
    cut_s = time.time()
    swarm.topo.cut("solo")
    time.sleep(LONG_CUT_S)  # the fault itself, not a wait
    swarm.topo.restore("solo")
    restored_s = time.time()

    def solo_landed_seen() -> bool:
        v = swarm.vehicles().get(SOLO)
        return bool(
            v and v["alive"] and v["mode"] == "landed" and v["state_age_s"] < 1.0
        )

    wait_for(solo_landed_seen, 40, f"{SOLO} seen again, landed", 0.25)
    seen_s = time.time()

    log = swarm.agent_log()
    assert_held_within_ttl(swarm, SOLO, cut_s)
    entered = log.entered(SOLO, cut_s)
    assert "link_lost" in entered, entered
    lost_after_s = entered["link_lost"] - cut_s
    assert (
        LIMITS.link_lost_s - EARLY_S <= lost_after_s <= LIMITS.link_lost_s + SLACK_S
    ), lost_after_s
    landing = [m for m in log.modes_of(SOLO, cut_s) if m.new == "landing"]
    assert landing, log.modes_of(SOLO, cut_s)
    assert landing[0].why == "failsafe link_lost", landing
    assert [m.new for m in log.modes_of(SOLO, cut_s)][-1] == "landed"
    for v in OTHERS:
        assert not log.modes_of(v, cut_s), log.modes_of(v, cut_s)
    assert_tracking_throughout(swarm.samples_between(cut_s, time.time()), OTHERS)
    # while cut, the ground station saw the state of uav-03 age
    during = swarm.samples_between(cut_s + 3.0, restored_s)
    assert during
    assert max(s.vehicles[SOLO]["state_age_s"] for s in during) > 2.0
    solo = swarm.vehicles()[SOLO]
    assert solo["alive"], solo
    assert solo["lost_age_s"] is None, solo
    assert solo["armed"] is False, solo
    print(
        f"\n10 s cut: {SOLO} link_lost {lost_after_s:.2f} s after the cut, "
        f"seen again landed {seen_s - restored_s:.2f} s after the link returned"
    )


def _setpoint_rates(
    first: dict[str, dict[str, Any]], last: dict[str, dict[str, Any]], span_s: float
) -> dict[str, float]:
    return {
        v: (last[v]["setpoints_received"] - first[v]["setpoints_received"]) / span_s
        for v in IDS
    }


def _window(swarm: Swarm, seconds: float) -> dict[str, Any]:
    """Watch for ``seconds``: setpoint rates, deadline misses, tracking share."""
    stats0 = swarm.get("/api/v1/planner/stats").body
    v0 = swarm.vehicles()
    t0 = time.time()
    phases: list[str | None] = []
    while time.time() - t0 < seconds:
        phases.append(swarm.mission_phase())
        time.sleep(1.0)
    v1 = swarm.vehicles()
    t1 = time.time()
    stats1 = swarm.get("/api/v1/planner/stats").body
    samples = swarm.samples_between(t0, t1)
    log = swarm.agent_log()
    return {
        "seconds": round(t1 - t0, 2),
        "setpoints_per_s": {
            k: round(x, 2) for k, x in _setpoint_rates(v0, v1, t1 - t0).items()
        },
        "planner_ticks": stats1["ticks"] - stats0["ticks"],
        "planner_deadline_misses": stats1["deadline_misses"]
        - stats0["deadline_misses"],
        "replan_ms_p99": stats1["replan_ms_p99"],
        "jitter_ms_p99": stats1["jitter_ms_p99"],
        "tracking_share": {
            v: round(
                sum(s.vehicles[v]["mode"] == "tracking" for s in samples)
                / max(1, len(samples)),
                3,
            )
            for v in IDS
        },
        "stale_holds": {
            v: sum(
                1
                for f in log.failsafes
                if f.vehicle_id == v
                and f.entered
                and f.failsafe == "setpoint_stale"
                and t0 <= f.wall_s <= t1
            )
            for v in IDS
        },
        "phases": sorted({str(p) for p in phases}),
        "samples": len(samples),
        "_t0": t0,
        "_t1": t1,
    }


RING_WINDOW_S = 5.0
"""The ring is judged on the GET /vehicles answers of the lossy window's last
seconds [s]."""
RING_TOLERANCE_M = 2.0
"""Largest distance of a vehicle's mean horizontal distance from the ring centre
(the origin) to the mission's radius (7 m for three vehicles) [m]: the three
flew at 6.3-6.7 m from the centre over the last 5 s of the loss here, 1.3 m
inside the bound, while the swarm on its take-off circle (2.6 m) or gathered at
the centre is well outside it."""


def _ring_radius_m(swarm: Swarm) -> float:
    """The current mission's ring radius: its parameters', else the default."""
    r = swarm.get("/api/v1/missions/current")
    assert r.status == 200, r
    assert r.body["scenario"] == "holding", r.body
    radius = r.body["parameters"].get("radius_m")
    if radius is None:
        radius = default_holding_params(len(r.body["vehicles"])).radius_m
    return float(radius)


def _ring(swarm: Swarm, start_s: float, end_s: float) -> dict[str, dict[str, float]]:
    """Each vehicle's horizontal distance from the origin over the window [m]."""
    samples = swarm.samples_between(start_s, end_s)
    out: dict[str, dict[str, float]] = {}
    for v in IDS:
        dist = [
            math.hypot(s.vehicles[v]["position_m"][0], s.vehicles[v]["position_m"][1])
            for s in samples
            if v in s.vehicles and s.vehicles[v]["position_m"] is not None
        ]
        out[v] = {
            "samples": len(dist),
            "mean": round(sum(dist) / len(dist), 2) if dist else math.nan,
            "min": round(min(dist), 2) if dist else math.nan,
            "max": round(max(dist), 2) if dist else math.nan,
        }
    return out


def test_random_drop_20_percent(swarm: Swarm, tmp_path: Path) -> None:
    fly(swarm)
    baseline = _window(swarm, 10.0)
    for host in ("agents", "solo"):
        swarm.topo.drop_random(host, 20)
    lossy = _window(swarm, 30.0)
    radius_m = _ring_radius_m(swarm)
    ring = _ring(swarm, lossy["_t1"] - RING_WINDOW_S, lossy["_t1"])
    lossy["dropped_packets"] = {
        host: swarm.topo.drop_counter(host) for host in ("agents", "solo")
    }
    for host in ("agents", "solo"):
        swarm.topo.clear_drops(host)
    wait_for(swarm.all_tracking, 10, "every vehicle tracking after the loss", 0.25)

    log = swarm.agent_log()
    figures = {
        "drop_percent": 20,
        "baseline": baseline,
        "lossy": lossy,
        "ring_end_of_lossy": {
            "radius_m": radius_m,
            "tolerance_m": RING_TOLERANCE_M,
            "window_s": RING_WINDOW_S,
            "horizontal_distance_m": ring,
        },
    }
    for window in (baseline, lossy):
        del window["_t0"], window["_t1"]
    out = tmp_path / "drop-figures.json"
    out.write_text(json.dumps(figures, indent=2))
    print(f"\n20 % drop figures ({out}):\n{json.dumps(figures, indent=2)}")

    assert lossy["phases"] == ["running"], lossy["phases"]
    assert all(n > 0 for n in lossy["dropped_packets"].values())
    for v in IDS:
        assert not set(log.entered(v)) & LAND_FAILSAFES, v
        assert not {m.new for m in log.modes_of(v)} & {"landing", "landed"}, v
        assert lossy["setpoints_per_s"][v] > 5.0, lossy
        assert lossy["tracking_share"][v] >= 0.5, lossy
        # the ring still formed at the end of the loss
        assert ring[v]["samples"] >= RING_WINDOW_S, ring
        assert abs(ring[v]["mean"] - radius_m) <= RING_TOLERANCE_M, (v, ring)


def test_router_restart_sessions_reconnect(swarm: Swarm) -> None:
    fly(swarm)
    router = next(p for name, p in swarm.topo.children if name == "router")
    kill_s = time.time()
    swarm.topo.kill(router)
    time.sleep(ROUTER_DOWN_S)  # the fault itself, not a wait
    swarm.start_router()
    restarted_s = time.time()

    def all_back() -> bool:
        vehicles = swarm.vehicles()
        return len(vehicles) == len(IDS) and all(
            v["alive"] and v["state_age_s"] < 1.0 for v in vehicles.values()
        )

    wait_for(all_back, 30, "every vehicle alive with fresh states", 0.25)
    back_s = time.time()

    def settled() -> bool:
        vehicles = swarm.vehicles()
        return all(vehicles[v]["mode"] in ("tracking", "landed") for v in IDS)

    wait_for(settled, 30, "every vehicle tracking again or landed", 0.25)
    # A window, not a condition: that every process stays up without a
    # traceback and no vehicle changes mode again shows only by watching.
    time.sleep(WATCH_S)

    log = swarm.agent_log()
    outcome: dict[str, str] = {}
    for v in IDS:
        assert_held_within_ttl(swarm, v, kill_s)
        modes = [m.new for m in log.modes_of(v, kill_s)]
        entered = log.entered(v, kill_s)
        if "landing" in modes:
            landing = next(m for m in log.modes_of(v, kill_s) if m.new == "landing")
            failsafe = landing.why.removeprefix("failsafe ")
            assert failsafe in LAND_FAILSAFES, landing
            assert entered[failsafe] - kill_s >= LIMITS.link_lost_s - EARLY_S
            outcome[v] = f"landed by {failsafe}"
        else:
            assert modes[-1] == "tracking", modes
            outcome[v] = "tracking again"
    for name, proc in swarm.topo.children:
        if proc is not router:
            assert proc.poll() is None, f"{name} exited with {proc.returncode}"
    assert_no_tracebacks(swarm, ("router", "gs", "agents", "solo"))
    print(
        f"\nrouter restart: all sessions back {back_s - restarted_s:.2f} s after "
        f"the new router started ({restarted_s - kill_s:.2f} s after the kill); "
        f"{outcome}"
    )


def test_groundstation_killed_and_restarted(swarm: Swarm) -> None:
    fly(swarm, token_file=True)
    token = swarm.token
    gs = next(p for name, p in swarm.topo.children if name == "gs")
    kill_s = time.time()
    swarm.topo.kill(gs, signal.SIGKILL)
    swarm.start_gs(token_file=True)
    wait_for(swarm.api_ready, 60, "the restarted API with three live vehicles", 0.25)
    ready_s = time.time()
    seen: list[tuple[float, str, str, str | None]] = []

    def all_landed() -> bool:
        now = time.time()
        vehicles = swarm.vehicles()
        for v in IDS:
            if v in vehicles and vehicles[v]["state_age_s"] is not None:
                seen.append(
                    (now - vehicles[v]["state_age_s"], v, vehicles[v]["mode"], None)
                )
        return len(vehicles) == len(IDS) and all(
            vehicles[v]["mode"] == "landed" for v in IDS
        )

    wait_for(all_landed, 40, "every vehicle reported landed", 0.25)
    time.sleep(0.5)

    log = swarm.agent_log()
    for v in IDS:
        assert_held_within_ttl(swarm, v, kill_s)
        landing = [m for m in log.modes_of(v, kill_s) if m.new == "landing"]
        assert landing, log.modes_of(v, kill_s)
        failsafe = landing[0].why.removeprefix("failsafe ")
        assert failsafe in LAND_FAILSAFES, landing[0]
        assert landing[0].wall_s - kill_s >= LIMITS.planner_lost_s - EARLY_S
    # what the restarted ground station reported is what the agent was in at the
    # time of the state it reported (allowing the log line's own delay)
    airborne_seen = 0
    for state_s, v, mode, _ in seen:
        truth = {log.mode_at(v, state_s + d) for d in (-SLACK_S, 0.0, SLACK_S)} - {None}
        assert mode in truth, (v, mode, truth, state_s - kill_s)
        airborne_seen += mode in AIRBORNE
    assert airborne_seen > 0, "the restarted ground station never saw one airborne"
    # the token kept in the file: the same, and accepted by the restarted API
    assert swarm.token == token
    assert swarm.post("/api/v1/missions/current/stop", token="wrong").status == 401
    r = swarm.post("/api/v1/missions/current/stop", token=token)
    assert r.status not in (0, 401, 403), r
    mission = swarm.get("/api/v1/missions/current")
    assert_no_tracebacks(swarm, ("router", "agents", "solo"))
    print(
        f"\nground station restart: API ready {ready_s - kill_s:.2f} s after the "
        f"kill; {airborne_seen} airborne reports; stop with the old token -> "
        f"{r.status}; current mission after restart -> {mission.status} "
        f"{mission.body}"
    )
