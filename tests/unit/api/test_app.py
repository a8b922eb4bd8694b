"""REST API through FastAPI's TestClient: the app's lifespan runs real mission
control over a fake bus (``tests.unit.api.fake_service``)."""

from types import SimpleNamespace

import pytest
from fastapi.testclient import TestClient

from groundstation.api.app import create_app
from groundstation.api.deps import get_service
from groundstation.mission.runner import LoopStats
from tests.unit.api.fake_service import AUTH, TOKEN, factory, settings_for

__all__ = ["AUTH", "TOKEN", "assert_problem", "client"]


@pytest.fixture
def client(tmp_path):
    services: list = []
    app = create_app(
        settings_for(tmp_path / "missions"),
        service_factory=factory(["uav-01", "uav-02"], services),
    )
    with TestClient(app) as c:
        c.service = services[0]
        yield c
    assert services[0].closed, "the lifespan closes the service"


def assert_problem(response, status: int, text: str = "") -> None:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body = response.json()
    assert body["status"] == status
    assert text in body["detail"]


def test_health_vehicles_scenarios(client):
    health = client.get("/api/v1/health").json()
    assert health["status"] == "ok"
    assert health["vehicles_alive"] == 2
    assert health["mission_phase"] == "idle"
    assert (health["role"], health["instance_id"]) == ("leader", "gs-test")
    vehicles = client.get("/api/v1/vehicles").json()
    assert [v["vehicle_id"] for v in vehicles] == ["uav-01", "uav-02"]
    assert vehicles[0]["mode"] == "landed"
    scenarios = client.get("/api/v1/scenarios").json()
    holding = next(s for s in scenarios if s["name"] == "holding")
    radius = holding["parameters"]["properties"]["radius_m"]
    assert radius["type"] == "number"
    assert "minimum" in radius or "exclusiveMinimum" in radius
    assert "maximum" in radius
    assert radius["description"]
    assert {s["name"] for s in scenarios} >= {
        "holding",
        "cat_mouse",
        "drunken",
        "formation",
    }


def test_mission_start_get_update_stop(client):
    assert_problem(client.get("/api/v1/missions/current"), 404)
    r = client.post(
        "/api/v1/missions",
        json={"scenario": "holding", "parameters": {"radius_m": 8}},
        headers=AUTH,
    )
    assert r.status_code == 201, r.text
    mission = r.json()
    assert mission["phase"] == "preflight"
    assert mission["parameters"]["radius_m"] == 8.0
    assert sorted(mission["vehicles"]) == ["uav-01", "uav-02"]
    assert (
        client.get("/api/v1/missions/current").json()["mission_id"]
        == (mission["mission_id"])
    )
    assert_problem(
        client.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH),
        409,
        "stop it first",
    )
    r = client.patch(
        "/api/v1/missions/current", json={"parameters": {"radius_m": 9}}, headers=AUTH
    )
    assert r.json()["parameters"]["radius_m"] == 9.0
    r = client.post("/api/v1/missions/current/stop", headers=AUTH)
    assert r.status_code == 202
    assert r.json()["phase"] == "landing"


def test_mutations_need_the_token(client):
    body = {"scenario": "holding"}
    assert_problem(client.post("/api/v1/missions", json=body), 401)
    assert_problem(
        client.post(
            "/api/v1/missions", json=body, headers={"Authorization": "Bearer wrong"}
        ),
        401,
    )
    assert_problem(client.post("/api/v1/missions/current/stop"), 401)
    assert_problem(client.post("/api/v1/emergency/land-all"), 401)
    assert client.get("/api/v1/missions/current").status_code == 404


@pytest.mark.parametrize(
    ("body", "status", "text"),
    [
        ({"scenario": "nope"}, 404, "unknown scenario"),
        ({"scenario": "holding", "parameters": {"bogus": 1}}, 422, "unknown"),
        ({"scenario": "holding", "parameters": {"radius_m": 1e9}}, 422, "radius_m"),
        ({"scenario": "holding", "parameters": {"radius_m": "x"}}, 422, "radius_m"),
        ({"scenario": "holding", "parameters": {"radius_m": -1}}, 422, "radius_m"),
        ({"scenario": "holding", "extra": 1}, 422, "extra"),
        ({}, 422, "scenario"),
        ({"scenario": "holding", "vehicles": ["a/b"]}, 422, "body.vehicles.0"),
        ({"scenario": "holding", "vehicles": ["uav-77"]}, 422, "not alive"),
    ],
)
def test_bad_mission_requests_get_problem_details(client, body, status, text):
    assert_problem(
        client.post("/api/v1/missions", json=body, headers=AUTH), status, text
    )


def test_malformed_json_body(client):
    r = client.post(
        "/api/v1/missions",
        content=b"{not json",
        headers={**AUTH, "content-type": "application/json"},
    )
    assert_problem(r, 422)


def test_vehicle_commands_and_land_all(client):
    r = client.post(
        "/api/v1/vehicles/uav-01/commands",
        json={"kind": "takeoff", "height_m": 3.0},
        headers=AUTH,
    )
    assert r.status_code == 200
    assert r.json()["accepted"] is True
    assert_problem(
        client.post(
            "/api/v1/vehicles/uav-99/commands", json={"kind": "land"}, headers=AUTH
        ),
        404,
    )
    assert_problem(
        client.post(
            "/api/v1/vehicles/uav-01/commands", json={"kind": "explode"}, headers=AUTH
        ),
        422,
    )
    r = client.post("/api/v1/emergency/land-all", headers=AUTH)
    assert {v["vehicle_id"] for v in r.json()} == {"uav-01", "uav-02"}


def test_the_service_can_be_overridden_as_a_dependency(client):
    stats = LoopStats(
        ticks=10,
        running_ticks=9,
        deadline_misses=1,
        jitter_ms_p50=0.1,
        jitter_ms_p99=0.2,
        replan_ms_p50=5.0,
        replan_ms_p99=7.0,
    )
    stub = SimpleNamespace(
        loop=SimpleNamespace(stats=lambda: stats),
        control=SimpleNamespace(commands_clamped=4),
    )
    client.app.dependency_overrides[get_service] = lambda: stub
    try:
        body = client.get("/api/v1/planner/stats").json()
        assert body["deadline_miss_ratio"] == 0.1
        assert body["replan_ms_p99"] == 7.0
        assert body["commands_clamped"] == 4
    finally:
        client.app.dependency_overrides.clear()


def test_an_unexpected_error_is_a_problem_500(client):
    broken = SimpleNamespace(loop=None)
    client.app.dependency_overrides[get_service] = lambda: broken
    try:
        with TestClient(client.app, raise_server_exceptions=False) as c:
            r = c.get("/api/v1/planner/stats")
        assert r.status_code == 500
        assert r.headers["content-type"].startswith("application/problem+json")
        assert r.json()["title"] == "Internal Server Error"
    finally:
        client.app.dependency_overrides.clear()


def test_a_missing_token_is_answered_with_www_authenticate(client):
    r = client.post("/api/v1/missions", json={"scenario": "holding"})
    assert r.status_code == 401
    assert r.headers["www-authenticate"].startswith("Bearer")


def test_openapi_is_served(client):
    spec = client.get("/openapi.json").json()
    assert "/api/v1/missions" in spec["paths"]
    assert client.get("/docs").status_code == 200


def test_a_body_over_the_limit_is_refused_before_it_is_read(client):
    big = {"scenario": "holding", "parameters": {f"p{i}": 1.0 for i in range(8000)}}
    r = client.post("/api/v1/missions", json=big, headers=AUTH)
    assert_problem(r, 413, "limited to")
    chunks = (b"x" * 4096 for _ in range(40))
    r = client.post(
        "/api/v1/missions",
        content=chunks,
        headers={**AUTH, "content-type": "application/json"},
    )
    assert_problem(r, 413)
    assert client.service.control.current() is None


def test_land_all_lands_everyone_when_no_mission_flies(client):
    r = client.post("/api/v1/emergency/land-all", headers=AUTH)
    assert r.status_code == 200, r.text
    assert len(r.json()) == 2


def test_the_read_endpoints_can_require_the_token(tmp_path):
    services: list = []
    settings = settings_for(tmp_path / "m").model_copy(
        update={"api_read_requires_token": True}
    )
    app = create_app(settings, service_factory=factory(["uav-01"], services))
    with TestClient(app) as c:
        for path in ("/api/v1/health", "/api/v1/vehicles", "/api/v1/missions"):
            r = c.get(path)
            assert_problem(r, 401)
            assert r.headers["www-authenticate"].startswith("Bearer")
            assert c.get(path, headers=AUTH).status_code == 200


def test_auth_tells_a_valid_token_from_a_wrong_one(client):
    assert client.get("/api/v1/auth", headers=AUTH).status_code == 204
    assert_problem(client.get("/api/v1/auth"), 401)
    assert_problem(
        client.get("/api/v1/auth", headers={"Authorization": "Bearer wrong-token"}),
        401,
    )
    assert client.service.control.current() is None
