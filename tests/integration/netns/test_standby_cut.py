"""The leader's host cut off: the hot standby in its own namespace takes over.

The swarm of ``swarm.py`` with a second ground station, ``gs-standby``, in host
``gs2`` (its own credential from ``deploy init --standby``). A holding mission is
started on the leader ``gs-main``; while every vehicle tracks, the link of host
``gs`` is cut. The router notices only when the leader's session lease expires
(2 s: the router's and the ground stations' lease in ``deploy init``'s configs);
then the standby claims and flies the mission on: the vehicles hold meanwhile
(setpoints stale) and track again, none lands. When the link returns, the
deposed leader sees the higher claim and steps down, and the vehicles keep
tracking the standby's setpoints (the old leader's are fenced off).
"""

import time

import pytest

from groundstation.deploy.init import SESSION_LEASE_MS
from groundstation.mission.control import BROADCAST_PERIOD_S
from tests.conftest import wait_for
from tests.integration.netns.swarm import IDS, Swarm
from tests.integration.netns.test_faults import LAND_FAILSAFES, fly

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(240)]

LEASE_S = SESSION_LEASE_MS / 1000.0
"""How long the router keeps a silent ground station's session [s]."""
TTL_S = 0.5
"""The ground station's setpoint time-to-live (default settings) [s]."""
MIRROR_S = BROADCAST_PERIOD_S + 0.5
"""How long the leader is left to put its periodic mission state to the standby
[s]: one broadcast period, and slack for the message's way."""
WATCH_S = 4 * TTL_S
"""How long the test watches that no vehicle leaves tracking after the deposed
leader stepped down [s]: a vehicle whose setpoints stop (or are fenced off) holds
within one time-to-live, and its next state says so."""


def test_leader_cut_off_the_standby_takes_over_and_the_leader_steps_down(
    swarm: Swarm,
) -> None:
    fly(swarm)  # gs-main leads: it is the only ground station at first
    swarm.start_gs(standby=True)
    wait_for(
        lambda: swarm.get("/api/v1/health", "gs2").status == 200,
        60,
        "the standby's API",
        0.5,
    )
    refused = swarm.post("/api/v1/missions", {"scenario": "holding"}, host="gs2")
    assert refused.status == 409, refused.body
    assert "gs-main" in str(refused.body)
    # A window, not a condition: what the standby mirrors shows in none of its
    # answers, so the leader is left one broadcast period (and slack) to put a
    # periodic mission state to it.
    time.sleep(MIRROR_S)
    mission = swarm.get("/api/v1/missions/current").body
    assert isinstance(mission, dict)

    cut_s = time.time()
    swarm.topo.cut("gs")

    def standby_flies() -> bool:
        r = swarm.get("/api/v1/missions/current", "gs2")
        return (
            r.status == 200
            and isinstance(r.body, dict)
            and r.body.get("mission_id") == mission["mission_id"]
            and r.body.get("phase") == "running"
        )

    wait_for(standby_flies, LEASE_S + 15, "the standby flying the mission", 0.25)
    took_over_s = time.time()

    def all_tracking_on_standby() -> bool:
        r = swarm.get("/api/v1/vehicles", "gs2")
        return isinstance(r.body, list) and all(
            v["mode"] == "tracking" and (v["state_age_s"] or 99.0) < 1.0
            for v in r.body
            if v["vehicle_id"] in IDS
        )

    wait_for(all_tracking_on_standby, 10, "every vehicle tracking the standby", 0.25)
    tracking_s = time.time()

    swarm.topo.restore("gs")
    restored_s = time.time()
    wait_for(
        lambda: "stepping down" in swarm.topo.log("gs"),
        30,
        "the deposed leader stepping down",
        0.5,
    )
    stepped_down_s = time.time()
    # A window, not a condition: that nothing leaves tracking (checked below)
    # shows only by watching.
    time.sleep(WATCH_S)

    log = swarm.agent_log()
    for v in IDS:
        modes = [m.new for m in log.modes_of(v, cut_s)]
        assert not set(modes) & {"landing", "landed"}, (v, modes)
        assert not set(log.entered(v, cut_s)) & LAND_FAILSAFES, v
        assert modes, v
        assert modes[-1] == "tracking", (v, modes)
        # after the takeover nothing left tracking: the old leader was fenced off
        assert not log.modes_of(v, tracking_s), (v, log.modes_of(v, tracking_s))
    assert swarm.mission_phase("gs2") == "running"
    refused = swarm.post("/api/v1/missions", {"scenario": "holding"}, host="gs")
    assert refused.status == 409, refused.body
    assert "gs-standby" in str(refused.body)
    print(
        f"\nleader cut off: the standby flew the mission {took_over_s - cut_s:.1f} s "
        f"after the cut, every vehicle tracked it {tracking_s - cut_s:.1f} s after; "
        f"the old leader stepped down within {stepped_down_s - restored_s:.1f} s "
        "of the link's return"
    )
