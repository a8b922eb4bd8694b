"""Two real agent processes claiming one vehicle id: the API reports the conflict,
refuses a mission with that vehicle, and clears the conflict when one stops."""

import httpx
import pytest

from tests.conftest import free_port, wait_for

pytestmark = [pytest.mark.integration, pytest.mark.timeout(240)]

TOKEN = "integration-token"


def agent(processes, name: str, router: str, east_m: float):
    return processes.start(
        name,
        "-m",
        "vehicle_agent",
        "--id",
        "uav-01",
        "--backend",
        "sim",
        "--connect",
        router,
        f"--start-enu={east_m:.1f},0",
    )


def test_a_duplicate_vehicle_id_is_reported_and_not_flown(router_locator, processes):
    first = agent(processes, "agent-a", router_locator, 0.0)
    agent(processes, "agent-b", router_locator, 4.0)
    api_port = free_port()
    processes.start(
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
    client = httpx.Client(base_url=f"http://127.0.0.1:{api_port}", timeout=5.0)

    def vehicle() -> dict | None:
        try:
            vehicles = client.get("/api/v1/vehicles").json()
        except httpx.HTTPError:
            return None
        return next((v for v in vehicles if v["vehicle_id"] == "uav-01"), None)

    def conflict_reported() -> bool:
        v = vehicle()
        return v is not None and v["conflict"] is not None

    wait_for(conflict_reported, 150, "the API to report uav-01's conflict")
    v = vehicle()
    assert v is not None
    assert v["conflict"]["kind"] == "duplicate_id"
    instances = v["conflict"]["instance_ids"]
    assert len(instances) == 2
    assert len(set(instances)) == 2
    assert v["instance_id"] in instances
    health = client.get("/api/v1/health").json()
    assert [c["vehicle_id"] for c in health["conflicts"]] == ["uav-01"]

    r = client.post(
        "/api/v1/missions",
        json={"scenario": "holding"},
        headers={"Authorization": f"Bearer {TOKEN}"},
    )
    assert r.status_code == 409, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    assert "uav-01 is claimed by 2 agent processes" in r.json()["detail"]

    processes.kill(first)

    def resolved() -> bool:
        v = vehicle()
        return v is not None and v["conflict"] is None and v["state_age_s"] < 1.0

    wait_for(resolved, 20, "the conflict to clear once one agent is left")
    assert client.get("/api/v1/health").json()["conflicts"] == []
    alive = client.get("/api/v1/vehicles").json()
    assert [x["alive"] for x in alive if x["vehicle_id"] == "uav-01"] == [True], (
        "the remaining agent's liveliness token must still count"
    )
