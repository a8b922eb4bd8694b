"""ApiClient against httpx.MockTransport: requests sent, answers and errors shown."""

import json

import httpx
import pytest

from groundstation.protocol.rest import MissionOut
from web.api_client import ApiClient


class Recorder:
    def __init__(self, handler) -> None:
        self.requests: list[httpx.Request] = []
        self._handler = handler

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        return self._handler(request)


def client_with(handler) -> tuple[ApiClient, Recorder]:
    recorder = Recorder(handler)
    client = ApiClient("http://gs.test:8000/", transport=httpx.MockTransport(recorder))
    return client, recorder


MISSION = {
    "mission_id": "m-7",
    "scenario": "holding",
    "phase": "preflight",
    "parameters": {"radius_m": 7.0},
    "vehicles": ["uav-01"],
    "heights_m": {"uav-01": 5.0},
    "reason": "",
}


def test_start_mission_posts_scenario_and_parameters_with_the_token() -> None:
    client, recorder = client_with(lambda _: httpx.Response(201, json=MISSION))

    result = client.start_mission("holding", {"radius_m": 7.0}, token="s3cret")

    assert result.ok
    assert result.status_code == 201
    assert "m-7" in result.message
    assert isinstance(result.body, MissionOut)
    assert result.body.heights_m == {"uav-01": 5.0}
    (request,) = recorder.requests
    assert request.method == "POST"
    assert str(request.url) == "http://gs.test:8000/api/v1/missions"
    assert request.headers["Authorization"] == "Bearer s3cret"
    assert json.loads(request.content) == {
        "scenario": "holding",
        "parameters": {"radius_m": 7.0},
    }


def test_start_mission_defaults_to_empty_parameters_and_no_token() -> None:
    client, recorder = client_with(lambda _: httpx.Response(201, json=MISSION))

    client.start_mission("holding")

    (request,) = recorder.requests
    assert "Authorization" not in request.headers
    assert json.loads(request.content) == {"scenario": "holding", "parameters": {}}


def test_stop_mission_posts_to_current_stop() -> None:
    client, recorder = client_with(
        lambda _: httpx.Response(202, json={**MISSION, "phase": "landing"})
    )

    assert client.stop_mission().ok

    (request,) = recorder.requests
    assert request.method == "POST"
    assert request.url.path == "/api/v1/missions/current/stop"


def test_land_all_posts_to_the_emergency_endpoint() -> None:
    client, recorder = client_with(
        lambda _: httpx.Response(
            200,
            json=[
                {"vehicle_id": "uav-01", "accepted": True, "reason": "", "mode": None}
            ]
            * 3,
        )
    )

    result = client.land_all()

    assert result.ok
    assert "3 vehicles" in result.message
    assert recorder.requests[0].url.path == "/api/v1/emergency/land-all"


def test_problem_details_become_the_message() -> None:
    client, _ = client_with(
        lambda _: httpx.Response(
            409,
            json={"title": "Conflict", "detail": "a mission is already running"},
            headers={"content-type": "application/problem+json"},
        )
    )

    result = client.start_mission("holding")

    assert not result.ok
    assert result.status_code == 409
    assert "a mission is already running" in result.message


def test_an_unreachable_api_is_a_result_not_an_exception() -> None:
    def refuse(request: httpx.Request) -> httpx.Response:
        raise httpx.ConnectError("connection refused", request=request)

    client, _ = client_with(refuse)

    result = client.stop_mission()

    assert not result.ok
    assert result.status_code is None
    assert "cannot reach" in result.message


def test_a_timeout_is_a_result_not_an_exception() -> None:
    def slow(request: httpx.Request) -> httpx.Response:
        raise httpx.ReadTimeout("too slow", request=request)

    client, _ = client_with(slow)

    assert "no answer" in client.start_mission("holding").message


def test_an_unexpected_error_is_a_result_not_an_exception() -> None:
    def broken(_: httpx.Request) -> httpx.Response:
        raise RuntimeError("boom")

    client, _ = client_with(broken)

    result = client.start_mission("holding")

    assert not result.ok
    assert "boom" in result.message


def scenario(name: str) -> dict:
    return {
        "name": name,
        "description": "",
        "min_vehicles": 1,
        "max_vehicles": None,
        "parameters": {"type": "object", "properties": {}},
    }


def test_scenarios_are_read_with_the_apis_model() -> None:
    body = [scenario("holding"), scenario("cat_mouse")]
    client, recorder = client_with(lambda _: httpx.Response(200, json=body))

    assert client.scenarios() == ["holding", "cat_mouse"]
    assert recorder.requests[0].url.path == "/api/v1/scenarios"
    [first, _] = client.scenario_list()
    assert first.parameters["type"] == "object"


def test_an_answer_of_another_shape_is_an_error_not_a_guess() -> None:
    client, _ = client_with(lambda _: httpx.Response(201, json={"id": "m-7"}))

    result = client.start_mission("holding")

    assert not result.ok
    assert "unexpected answer" in result.message


@pytest.mark.parametrize(
    "response",
    [
        httpx.Response(404, json={"detail": "Not Found"}),
        httpx.Response(200, json={}),
        httpx.Response(200, json=["holding"]),
    ],
)
def test_scenarios_is_none_when_the_api_does_not_list_them(
    response: httpx.Response,
) -> None:
    client, _ = client_with(lambda _: response)

    assert client.scenarios() is None


def test_check_token_asks_the_auth_endpoint_with_that_token() -> None:
    def answer(request: httpx.Request) -> httpx.Response:
        good = request.headers.get("Authorization") == "Bearer right-token"
        return httpx.Response(204) if good else httpx.Response(401, json={})

    client, recorder = client_with(answer)

    assert client.check_token("right-token").ok
    refused = client.check_token("wrong-token")
    assert not refused.ok
    assert refused.message == "the API refused this token"
    assert [str(r.url) for r in recorder.requests] == [
        "http://gs.test:8000/api/v1/auth"
    ] * 2


def test_update_mission_patches_the_current_one() -> None:
    client, recorder = client_with(lambda _: httpx.Response(200, json=MISSION))

    result = client.update_mission({"radius_m": 9.0}, token="t0ken-123")

    assert result.ok
    (request,) = recorder.requests
    assert request.method == "PATCH"
    assert request.url.path == "/api/v1/missions/current"
    assert request.headers["Authorization"] == "Bearer t0ken-123"
    assert json.loads(request.content) == {"parameters": {"radius_m": 9.0}}


def test_a_vehicle_command_names_its_kind_and_shows_the_agents_answer() -> None:
    from groundstation.protocol import CommandKind

    reply = {
        "vehicle_id": "uav-02",
        "accepted": False,
        "reason": "landed",
        "mode": None,
    }
    client, recorder = client_with(lambda _: httpx.Response(200, json=reply))

    result = client.vehicle_command("uav-02", CommandKind.RTL, token="t0ken-123")

    assert result.ok
    assert "uav-02 refused: landed" in result.message
    (request,) = recorder.requests
    assert request.url.path == "/api/v1/vehicles/uav-02/commands"
    assert json.loads(request.content) == {"kind": "rtl"}


def test_a_mission_for_some_vehicles_names_them() -> None:
    client, recorder = client_with(lambda _: httpx.Response(201, json=MISSION))

    client.start_mission("drunken", {}, ["uav-01"], token="t0ken-123")

    assert json.loads(recorder.requests[0].content)["vehicles"] == ["uav-01"]
