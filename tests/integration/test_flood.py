"""A vehicle's credential flooding while the ring flies, through a deployment's
router (TLS, as ``deploy init`` writes it by default).

Two agents fly the holding pattern, the ground station serves its API over HTTPS.
Then a process holding uav-02's credential puts states at about 2 kHz, each with a
new instance id. The ground station's registry, bounded per vehicle, calls uav-02
claimed by several processes; uav-01 flies on, tracking, and the planner keeps its
deadlines.
"""

import threading
import time
from pathlib import Path

import httpx
import pytest
import zenoh

from groundstation.protocol import FlightMode, Keys, VehicleState, encode
from tests.conftest import Processes, free_port, wait_for
from tests.integration.test_deploy_access import _start_router, deploy_init
from web.api_client import tls_verify

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(240)]

TOKEN = "flood-test-token-0123456789abcdef"
FLOOD_S = 5.0


def _agent(processes: Processes, site: Path, vehicle: str) -> None:
    processes.start(
        f"agent-{vehicle}",
        "-m",
        "vehicle_agent",
        "--id",
        vehicle,
        "--backend",
        "sim",
        "--start-enu",
        "0,0" if vehicle == "uav-01" else "4,0",
        "--zenoh-config",
        str(site / f"agent-{vehicle}.json5"),
    )


def test_a_flooding_credential_costs_the_other_vehicle_and_the_planner_nothing(
    tmp_path: Path, processes: Processes
) -> None:
    port = free_port()
    site = deploy_init(tmp_path / "site", port)
    _start_router(processes, site, port)
    api_port = free_port()
    processes.start(
        "groundstation",
        "-m",
        "groundstation",
        "serve",
        "--zenoh-config",
        str(site / "groundstation.json5"),
        "--port",
        str(api_port),
        "--api-tls-cert",
        str(site / "api.pem"),
        "--api-tls-key",
        str(site / "api.key"),
        env={"GS_API_TOKEN": TOKEN},
    )
    for vehicle in ("uav-01", "uav-02"):
        _agent(processes, site, vehicle)
    api = httpx.Client(
        base_url=f"https://127.0.0.1:{api_port}",
        headers={"Authorization": f"Bearer {TOKEN}"},
        timeout=5.0,
        verify=tls_verify(site / "ca.pem"),
    )

    def vehicles() -> dict[str, dict]:
        try:
            return {v["vehicle_id"]: v for v in api.get("/api/v1/vehicles").json()}
        except (httpx.HTTPError, ValueError, TypeError):
            return {}

    wait_for(
        lambda: (
            all(v.get("alive") for v in vehicles().values()) and len(vehicles()) == 2
        ),
        120,
        "both agents alive in the API",
        0.5,
    )
    r = api.post("/api/v1/missions", json={"scenario": "holding"})
    assert r.status_code == 201, r.text
    wait_for(
        lambda: [v.get("mode") for v in vehicles().values()] == ["tracking"] * 2,
        90,
        "both vehicles tracking",
        0.2,
    )
    before = api.get("/api/v1/planner/stats").json()

    flooder = zenoh.open(zenoh.Config.from_file(str(site / "agent-uav-02.json5")))
    key = Keys().state("uav-02")
    stop = threading.Event()
    sent = [0]

    def flood() -> None:
        while not stop.is_set():
            flooder.put(
                key,
                encode(
                    VehicleState(
                        seq=sent[0],
                        stamp_s=time.time(),
                        vehicle_id="uav-02",
                        position_m=(4.0, 0.0, 3.0),
                        velocity_mps=(0.0, 0.0, 0.0),
                        yaw_rad=0.0,
                        armed=True,
                        mode=FlightMode.TRACKING,
                        instance_id=f"churn-{sent[0]}",
                    )
                ),
            )
            sent[0] += 1
            time.sleep(0.0004)

    thread = threading.Thread(target=flood)
    started = time.monotonic()
    thread.start()
    modes: list[str | None] = []
    conflicted = False
    try:
        while time.monotonic() - started < FLOOD_S:
            seen = vehicles()
            modes.append(seen.get("uav-01", {}).get("mode"))
            conflicted |= (seen.get("uav-02", {}).get("conflict") or {}).get(
                "kind"
            ) == "duplicate_id"
            time.sleep(0.2)
    finally:
        stop.set()
        thread.join(5.0)
        flooder.close()
    took_s = time.monotonic() - started
    after = api.get("/api/v1/planner/stats").json()
    misses = after["deadline_misses"] - before["deadline_misses"]
    ticks = after["ticks"] - before["ticks"]
    print(
        f"flooded {sent[0]} states in {took_s:.1f} s ({sent[0] / took_s:.0f}/s); "
        f"uav-01 modes {sorted(set(map(str, modes)))}; planner {misses} misses in "
        f"{ticks} ticks, replan p99 {after['replan_ms_p99']:.1f} ms"
    )
    assert sent[0] / took_s > 500, "the flood was no flood"
    assert conflicted, "the churning instance ids were not seen as a conflict"
    assert modes
    assert set(modes) == {"tracking"}, modes
    assert ticks >= 0.8 * 15 * took_s
    assert misses <= 0.02 * ticks
