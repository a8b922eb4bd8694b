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


def client_with(handler, token: str | None = None) -> tuple[ApiClient, Recorder]:
    recorder = Recorder(handler)
    client = ApiClient(
        "http://gs.test:8000/", token=token, transport=httpx.MockTransport(recorder)
    )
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
    client, recorder = client_with(
        lambda _: httpx.Response(201, json=MISSION), token="s3cret"
    )

    result = client.start_mission("holding", {"radius_m": 7.0})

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
