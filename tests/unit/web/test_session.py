"""One browser's session against a mock API: nothing acts before login, the
token goes with every call, confirmations come first, a revoked token logs out.

The session's GUI goes on a real (unconnected) Viser server; the client handle
is a stand-in with that server's GUI and a camera that has not reported yet.
"""

import contextlib
import json
from collections.abc import Iterator
from types import SimpleNamespace

import httpx
import pytest
import viser

from groundstation.protocol import CommandKind, FlightMode, VehicleState
from groundstation.protocol.rest import ScenarioOut
from groundstation.scenarios import get_scenario, scenario_names
from web.api_client import ApiClient
from web.fleet_view import FleetView
from web.session import OperatorSession, ScenarioCatalog

TOKEN = "right-token"
MISSION = {
    "mission_id": "m-0123456789",
    "scenario": "holding",
    "phase": "preflight",
    "parameters": {},
    "vehicles": ["uav-01"],
    "heights_m": {},
    "reason": "",
}


class FakeApi:
    def __init__(self) -> None:
        self.requests: list[httpx.Request] = []
        self.revoked = False

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        if self.revoked or request.headers.get("Authorization") != f"Bearer {TOKEN}":
            return httpx.Response(401, json={"title": "Unauthorized"})
        path = request.url.path
        if path == "/api/v1/auth":
            return httpx.Response(204)
        if path == "/api/v1/emergency/land-all":
            return httpx.Response(200, json=[])
        if path.endswith("/commands"):
            kind = json.loads(request.content)["kind"]
            return httpx.Response(
                200,
                json={
                    "vehicle_id": "uav-02",
                    "accepted": True,
                    "reason": kind,
                    "mode": None,
                },
            )
        return httpx.Response(201, json=MISSION)

    def paths(self) -> list[str]:
        return [r.url.path for r in self.requests]


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def vehicle(vehicle_id: str) -> VehicleState:
    return VehicleState(
        vehicle_id=vehicle_id,
        seq=1,
        stamp_s=1.0,
        position_m=(0.0, 0.0, 0.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=False,
        mode=FlightMode.LANDED,
    )


def session_on(server: viser.ViserServer) -> tuple[OperatorSession, FakeApi]:
    api = FakeApi()
    fleet = FleetView(clock=lambda: 0.0)
    for vehicle_id in ("uav-01", "uav-02", "uav-03"):
        fleet.update_state(vehicle(vehicle_id))
    catalog = ScenarioCatalog()
    catalog.set(
        [
            ScenarioOut(
                name=name,
                description="",
                min_vehicles=get_scenario(name).min_vehicles,
                max_vehicles=get_scenario(name).max_vehicles,
                parameters=get_scenario(name).parameters_schema(),
            )
            for name in scenario_names()
        ]
    )
    client = SimpleNamespace(
        gui=server.gui,
        client_id=0,
        camera=SimpleNamespace(update_timestamp=0.0),
        atomic=contextlib.nullcontext,
    )
    session = OperatorSession(
        client,  # type: ignore[arg-type]
        ApiClient("http://gs.test", transport=httpx.MockTransport(api)),
        fleet,
        catalog,
    )
    session.refresh(fleet.snapshot())
    return session, api


def test_nothing_acts_before_login(server: viser.ViserServer) -> None:
    session, api = session_on(server)
    assert all(handle.disabled for handle in session.controls.all())
    assert session.start_mission() is None
    assert session.stop_mission() is None
    assert session.emergency() is None
    assert session.command_vehicle(CommandKind.LAND) is None
    assert api.requests == []
    assert "log in first" in session.status.content


def test_a_wrong_or_empty_token_is_told_and_changes_nothing(
    server: viser.ViserServer,
) -> None:
    session, api = session_on(server)
    assert not session.log_in().ok  # empty
    assert "enter the operator token" in session.login_status.content
    session.token.value = "wrong"
    assert not session.log_in().ok
    assert "refused this token" in session.login_status.content
    assert not session.logged_in
    assert api.paths() == ["/api/v1/auth"]


def test_after_login_every_call_carries_that_token(server: viser.ViserServer) -> None:
    session, api = session_on(server)
    session.token.value = TOKEN
    assert session.log_in().ok
    assert session.token.value == ""  # not left in the page
    assert not any(handle.disabled for handle in session.controls.all())
    assert session.start_mission() is not None
    body = json.loads(api.requests[-1].content)
    assert body["scenario"] == "holding"
    assert body["parameters"]["vmax_mps"] == 3.0  # the form's values
    assert "vehicles" not in body  # all live vehicles
    assert all(r.headers["Authorization"] == f"Bearer {TOKEN}" for r in api.requests)


def test_a_one_vehicle_scenario_takes_the_first_live_vehicle(
    server: viser.ViserServer,
) -> None:
    session, api = session_on(server)
    session.token.value = TOKEN
    session.log_in()
    session.controls.scenario.value = "drunken"
    session._build_form()  # as the operator's choice would
    session.start_mission()
    body = json.loads(api.requests[-1].content)
    assert body["scenario"] == "drunken"
    assert body["vehicles"] == ["uav-01"]
    assert body["parameters"]["target_distance"] == "geodesic"


def test_emergency_and_kill_ask_first(server: viser.ViserServer) -> None:
    session, api = session_on(server)
    session.token.value = TOKEN
    session.log_in()
    session._ask_emergency()
    assert session.confirm_emergency.visible
    assert "/api/v1/emergency/land-all" not in api.paths()
    session._cancel_emergency()
    assert not session.confirm_emergency.visible
    session._ask_emergency()
    assert session.emergency() is not None
    assert api.paths()[-1] == "/api/v1/emergency/land-all"

    session.controls.vehicle.value = "uav-02"
    session._ask_kill()
    assert session.confirm_kill.visible
    assert session.kill_typed.visible
    assert session.kill_vehicle() is None, "not typed: nothing sent"
    session.kill_typed.value = "uav-01"  # the wrong vehicle
    assert session.kill_vehicle() is None
    assert not any(p.endswith("/commands") for p in api.paths())
    assert session.confirm_kill.visible, "the confirmation stays open"
    session.kill_typed.value = "uav-02"
    session.kill_vehicle()
    assert api.paths()[-1] == "/api/v1/vehicles/uav-02/commands"
    assert json.loads(api.requests[-1].content) == {"kind": "kill"}
    assert not session.confirm_kill.visible
    assert not session.kill_typed.visible


def test_a_revoked_token_logs_the_session_out(server: viser.ViserServer) -> None:
    session, api = session_on(server)
    session.token.value = TOKEN
    session.log_in()
    api.revoked = True
    session.stop_mission()
    assert not session.logged_in
    assert "no longer takes this token" in session.login_status.content
    assert all(handle.disabled for handle in session.controls.all())


def test_a_browser_that_arrives_sees_the_flying_missions_scenario(
    server: viser.ViserServer,
) -> None:
    from groundstation.protocol import MissionPhase, MissionState

    session, _ = session_on(server)
    fleet = session._fleet
    fleet.update_mission(
        MissionState(
            seq=1,
            stamp_s=1.0,
            mission_id="m-1",
            scenario="drunken",
            phase=MissionPhase.RUNNING,
            parameters={"target_weight": 2.0},
            vehicles=["uav-01"],
        )
    )
    session.refresh(fleet.snapshot())
    assert session.controls.scenario.value == "drunken"
    assert session._form is not None
    assert session._form.values()["target_weight"] == 2.0


def test_wrong_tokens_are_throttled_and_a_login_expires(
    server: viser.ViserServer,
) -> None:
    from web.session import FREE_ATTEMPTS, LOGIN_BACKOFF_S

    session, api = session_on(server)
    now = [1000.0]
    session._clock = lambda: now[0]
    asked = lambda: api.paths().count("/api/v1/auth")  # noqa: E731
    for n in range(FREE_ATTEMPTS + 1):
        session.token.value = "wrong-token-123"
        assert not session.log_in().ok
        assert asked() == n + 1
    # throttled: the API is not even asked until the wait is over
    session.token.value = TOKEN
    refused = session.log_in()
    assert not refused.ok
    assert "try again in" in refused.message
    assert asked() == FREE_ATTEMPTS + 1
    now[0] += LOGIN_BACKOFF_S
    session.token.value = "still-wrong-123"
    assert not session.log_in().ok  # asked, wrong: the next wait doubles
    assert asked() == FREE_ATTEMPTS + 2
    now[0] += LOGIN_BACKOFF_S  # not yet: it waits 2 * LOGIN_BACKOFF_S now
    session.token.value = TOKEN
    assert not session.log_in().ok
    now[0] += LOGIN_BACKOFF_S
    assert session.log_in().ok
    assert session.logged_in
    # the login lasts its time to live, then the operator logs in again
    session._session_ttl_s = 60.0
    now[0] += 59.0
    assert not session.expire()
    now[0] += 2.0
    session.refresh(session._fleet.snapshot())
    assert not session.logged_in
    assert "expired" in session.login_status.content
