"""A planner shard's host cut off: the other shard plans its vehicles.

The swarm of ``swarm.py`` planned in two planner shards, ``a`` and ``b``, each in
a host of its own (``shard-a``, ``shard-b``) with its own credential from ``deploy
init --shards a,b``; the ground station runs ``serve --planner-shards``. A probe
in host ``gs2`` (the standby's credential, which has the rules of ``gs``; no
second ground station runs) prints every ShardPlan it hears and each vehicle's
mode when it changes. A holding mission is started; while both shards plan and
every vehicle tracks, host ``shard-a`` is cut off by its own firewall (nftables
drops everything in and out of its ``eth0``). The ground station leaves shard a
out after three missed ticks and shard b plans all three vehicles; the router
drops a's session when its lease expires (2 s) and with it a's token. No vehicle
leaves tracking. When the firewall rule goes, shard a's session comes back with
its token, the ground station lists both shards again and a plans its part.
"""

import json
import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from groundstation.deploy.init import SESSION_LEASE_MS
from tests.conftest import wait_for
from tests.integration.netns.swarm import HOSTS, IDS, PYTHON, Swarm
from tests.integration.netns.test_faults import LAND_FAILSAFES
from tests.integration.netns.topology import Topology, namespaces

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(240)]

SHARDS = ("a", "b")
LEASE_S = SESSION_LEASE_MS / 1000.0
TTL_S = 0.5
"""The ground station's setpoint time-to-live (default settings) [s]."""
WATCH_S = TTL_S
"""How long b is watched planning alone after a's token went [s]: a gap in its
plans longer than this would leave a vehicle holding."""

PROBE = r"""
import json, sys, time
import zenoh
from groundstation.protocol import Keys, ShardPlan, VehicleState, decode

keys = Keys()
modes = {}

def on_plan(sample):
    plan = decode(sample.payload.to_bytes(), ShardPlan)
    vehicles = sorted(v.vehicle_id for v in plan.vehicles)
    line = {"t": time.time(), "shard": plan.shard, "vehicles": vehicles}
    print(json.dumps(line), flush=True)

def on_state(sample):
    state = decode(sample.payload.to_bytes(), VehicleState)
    if modes.get(state.vehicle_id) != state.mode:
        modes[state.vehicle_id] = state.mode
        line = {"t": time.time(), "vehicle": state.vehicle_id, "mode": state.mode}
        print(json.dumps(line), flush=True)

session = zenoh.open(zenoh.Config.from_file(sys.argv[1]))
subscribers = [
    session.declare_subscriber(keys.all_shard_plans, on_plan),
    session.declare_subscriber(keys.all_states, on_state),
]
print("probe ready", flush=True)
while True:
    time.sleep(1.0)
"""
"""Run with ``python -c`` in host ``gs2``: one JSON line per plan and per mode
change, stamped with the wall clock (the test's)."""


@pytest.fixture
def topology(tmp_path: Path) -> Iterator[Topology]:
    with namespaces(
        (*HOSTS, *(f"shard-{s}" for s in SHARDS)), tmp_path, "namespace fault tests"
    ) as topo:
        yield topo


@pytest.fixture
def swarm(topology: Topology, tmp_path: Path) -> Iterator[Swarm]:
    with Swarm(topology, tmp_path, shards=SHARDS) as s:
        yield s


def _probe_lines(swarm: Swarm) -> list[dict[str, Any]]:
    lines = []
    for text in swarm.topo.log("probe").splitlines():
        if text.startswith("{"):
            lines.append(json.loads(text))
    return lines


def _plans(swarm: Swarm, since_s: float, until_s: float = float("inf")) -> list[Any]:
    return [
        p for p in _probe_lines(swarm) if "shard" in p and since_s <= p["t"] <= until_s
    ]


def _members(swarm: Swarm, since_s: float, until_s: float = float("inf")) -> Any:
    """Shard -> the vehicles in its plans between the two times."""
    out: dict[str, set[str]] = {}
    for p in _plans(swarm, since_s, until_s):
        out.setdefault(p["shard"], set()).update(p["vehicles"])
    return out


def _shards_listed(swarm: Swarm) -> Any:
    r = swarm.get("/api/v1/health")
    return r.body.get("planner_shards") if isinstance(r.body, dict) else None


def test_a_shard_cut_off_its_vehicles_go_to_the_other_and_it_comes_back(
    swarm: Swarm,
) -> None:
    topo = swarm.topo
    swarm.start_router()
    for shard in SHARDS:
        swarm.start_shard(shard)
    swarm.start_agents()
    swarm.start_gs(planner_shards=True)
    wait_for(
        lambda: swarm.api_ready() and _shards_listed(swarm) == list(SHARDS),
        90,
        "the API, three live vehicles and both shards",
        0.5,
    )
    topo.start(  # the router listens by now: the session opens at once
        "probe",
        "gs2",
        PYTHON,
        "-c",
        PROBE,
        str(swarm.site / "groundstation-standby.json5"),
    )
    wait_for(lambda: "probe ready" in topo.log("probe"), 30, "the probe", 0.5)
    r = swarm.start_mission()
    assert r.status == 201, r.body
    wait_for(swarm.all_tracking, 60, "every vehicle tracking", 0.5)
    flying_s = time.time()
    swarm.start_polling()

    def partitioned(since_s: float) -> bool:
        """Both shards planned in the last second, their vehicles split between
        them, and (``since_s``) the second began after ``since_s``."""
        now = time.time()
        members = _members(swarm, now - 1.0, now)
        return (
            now - 1.0 >= since_s
            and members.keys() == set(SHARDS)
            and members["a"].isdisjoint(members["b"])
            and members["a"] | members["b"] == set(IDS)
        )

    wait_for(
        lambda: (
            partitioned(flying_s) and bool(swarm.samples_between(flying_s, math.inf))
        ),
        20,
        "both shards planning, the vehicles split between them",
        0.1,
    )
    before = _members(swarm, time.time() - 1.0)
    assert before.keys() == set(SHARDS), before
    assert before["a"].isdisjoint(before["b"]), before
    assert before["a"] | before["b"] == set(IDS), before
    a_vehicles = before["a"]

    cut_s = time.time()
    topo.isolate("shard-a")

    def b_plans_all() -> bool:
        return any(
            p["shard"] == "b" and p["vehicles"] == sorted(IDS)
            for p in _plans(swarm, cut_s)
        )

    wait_for(b_plans_all, 10, "shard b planning every vehicle", 0.05)
    all_by_b_s = min(
        p["t"]
        for p in _plans(swarm, cut_s)
        if p["shard"] == "b" and p["vehicles"] == sorted(IDS)
    )
    wait_for(lambda: _shards_listed(swarm) == ["b"], 10, "only shard b listed", 0.1)
    wait_for(
        lambda: "planner shard a left" in topo.log("gs"),
        LEASE_S + 10,
        "shard a's token gone (its session's lease expired at the router)",
        0.25,
    )
    token_gone_s = time.time()
    # A window, not a condition: with a's token gone too, b goes on planning
    # every vehicle alone (checked next) for a few ticks more.
    time.sleep(WATCH_S)
    isolated = _members(swarm, all_by_b_s, time.time())
    assert isolated == {"b": set(IDS)}, isolated

    restore_s = time.time()
    topo.rejoin("shard-a")
    wait_for(
        lambda: _shards_listed(swarm) == list(SHARDS),
        LEASE_S + 20,
        "both shards listed again",
        0.1,
    )
    listed_s = time.time()
    wait_for(
        lambda: "a" in _members(swarm, listed_s),
        10,
        "shard a planning again",
        0.1,
    )
    a_back_s = min(p["t"] for p in _plans(swarm, listed_s) if p["shard"] == "a")
    wait_for(  # a full second of plans since a's return, split again
        lambda: partitioned(a_back_s),
        10,
        "both shards planning again, the vehicles split between them",
        0.1,
    )
    end_s = time.time()
    after = _members(swarm, end_s - 1.0, end_s)
    assert after.keys() == set(SHARDS), after
    assert after["a"] | after["b"] == set(IDS), after
    assert after["a"].isdisjoint(after["b"]), after

    # no vehicle left tracking: not in the states, the API or the agents' logs
    modes = [p for p in _probe_lines(swarm) if "mode" in p and p["t"] >= flying_s]
    assert not [p for p in modes if p["mode"] != "tracking"], modes
    samples = swarm.samples_between(cut_s, end_s)
    assert samples, "no GET /vehicles answer in the window"
    for sample in samples:
        for v in IDS:
            assert sample.vehicles[v]["mode"] == "tracking", (v, sample)
    log = swarm.agent_log()
    for v in IDS:
        assert log.modes_of(v, cut_s) == [], (v, log.modes_of(v, cut_s))
        assert not set(log.entered(v, cut_s)) & LAND_FAILSAFES, v
    assert swarm.mission_phase() == "running"
    for name in ("gs", "shard-a", "shard-b"):
        assert "Traceback" not in topo.log(name), f"{name} logged a traceback"
    print(
        f"\nshard a cut off (its vehicles {sorted(a_vehicles)}): shard b planned all "
        f"{len(IDS)} vehicles {all_by_b_s - cut_s:.3f} s after the cut (setpoint "
        f"TTL {TTL_S} s); a's token gone {token_gone_s - cut_s:.1f} s after; "
        f"listed again {listed_s - restore_s:.1f} s after the link's return; "
        "no vehicle left tracking"
    )
    assert all_by_b_s - cut_s < TTL_S
