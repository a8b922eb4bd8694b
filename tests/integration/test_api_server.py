"""The REST API served by real uvicorn, called with httpx: idempotent starts, 409,
the live event stream in order, missions' summaries and recordings read back."""

import json
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
import uvicorn

from groundstation.api.app import create_app
from groundstation.protocol import Event, EventKind, Failsafe, Setpoint
from groundstation.recording.reader import read_recording, recording_info
from tests.conftest import free_port
from tests.unit.api.fake_service import AUTH, FakeService, factory, settings_for

pytestmark = pytest.mark.integration


class Server:
    def __init__(self, app, port: int) -> None:
        self.url = f"http://127.0.0.1:{port}"
        self._server = uvicorn.Server(
            uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning")
        )
        self._thread = threading.Thread(target=self._server.run, daemon=True)

    def __enter__(self) -> "Server":
        self._thread.start()
        deadline = time.monotonic() + 10.0
        while not self._server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self._server.should_exit = True
        self._thread.join(10.0)


@pytest.fixture
def served(tmp_path) -> Iterator[tuple[Server, FakeService, httpx.Client]]:
    services: list[FakeService] = []
    app = create_app(
        settings_for(tmp_path / "missions"),
        # the fake ticks far faster than 15 Hz: record everything, unthinned
        service_factory=factory(
            ["uav-01", "uav-02"], services, record_budget_per_s=1e9
        ),
    )
    with (
        Server(app, free_port()) as server,
        httpx.Client(base_url=server.url, timeout=10.0) as client,
    ):
        yield server, services[0], client
    assert services[0].closed


def start(client: httpx.Client, key: str | None = None, **body):
    headers = {**AUTH, **({"Idempotency-Key": key} if key else {})}
    return client.post(
        "/api/v1/missions", json={"scenario": "holding", **body}, headers=headers
    )


def test_a_retried_start_with_its_key_starts_one_mission(served) -> None:
    _, service, client = served
    first = start(client, key="retry-1")
    assert first.status_code == 201, first.text
    again = start(client, key="retry-1")
    assert again.status_code == 201
    assert again.json() == first.json()
    assert again.headers["idempotent-replayed"] == "true"
    other = start(client, key="retry-1", parameters={"radius_m": 9.0})
    assert other.status_code == 422
    assert "different request" in other.json()["detail"]
    conflict = start(client)
    assert conflict.status_code == 409
    assert "stop it first" in conflict.json()["detail"]
    starts = [
        e.data
        for e in service.control.journal.entries("action")
        if e.data["what"] == "start"
    ]
    assert [s["outcome"].split()[0] for s in starts] == ["started", "409"]


def read_events(url: str, out: list[dict], stop: threading.Event) -> None:
    with httpx.stream(
        "GET", f"{url}/api/v1/events?since=0&telemetry_hz=5", timeout=20.0
    ) as response:
        assert response.headers["content-type"].startswith("text/event-stream")
        event: dict = {}
        for line in response.iter_lines():
            if stop.is_set():
                return
            if not line:
                if event:
                    out.append(event)
                event = {}
            elif line.startswith("event: "):
                event["event"] = line[7:]
            elif line.startswith("id: "):
                event["id"] = int(line[4:])
            elif line.startswith("data: "):
                event["data"] = json.loads(line[6:])


def fly_mission(service: FakeService, client: httpx.Client) -> str:
    mission_id = start(client).json()["mission_id"]
    for _ in range(40):
        service.tick()
        if service.control.current().phase == "running":
            break
    service.bus.emit(
        Event(
            seq=1,
            stamp_s=time.time(),
            vehicle_id="uav-01",
            kind=EventKind.FAILSAFE_ENTERED,
            failsafe=Failsafe.BATTERY_LOW,
        )
    )
    service.tick(15)
    assert client.post("/api/v1/missions/current/stop", headers=AUTH).status_code == 202
    for _ in range(40):
        service.tick()
        if service.control.current() is None:
            break
    assert service.control.current() is None
    return mission_id


def test_the_event_stream_carries_phases_in_order_and_telemetry(served) -> None:
    server, service, client = served
    events: list[dict] = []
    stop = threading.Event()
    reader = threading.Thread(target=read_events, args=(server.url, events, stop))
    reader.start()
    time.sleep(0.3)
    fly_mission(service, client)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not any(
        e.get("event") == "phase" and e["data"]["data"]["phase"] == "done"
        for e in events
    ):
        time.sleep(0.05)
    stop.set()
    client.get("/api/v1/health")  # a last byte to wake the reader
    reader.join(5.0)
    journal = [e for e in events if "id" in e]
    ids = [e["id"] for e in journal]
    assert ids == sorted(ids)
    assert len(set(ids)) == len(ids)
    phases = [e["data"]["data"]["phase"] for e in journal if e["event"] == "phase"]
    assert phases == ["preflight", "takeoff", "running", "landing", "done"]
    kinds = {e["event"] for e in events}
    assert {"vehicle_event", "command", "action", "telemetry"} <= kinds
    failsafe = next(e for e in journal if e["event"] == "vehicle_event")
    assert failsafe["data"]["data"]["failsafe"] == "battery_low"
    telemetry = next(e for e in events if e["event"] == "telemetry")
    assert {v["vehicle_id"] for v in telemetry["data"]["vehicles"]} == {
        "uav-01",
        "uav-02",
    }


def test_a_mission_is_listed_and_its_recording_reads_back(served, tmp_path) -> None:
    _, service, client = served
    mission_id = fly_mission(service, client)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        listed = client.get("/api/v1/missions").json()
        if listed and listed[0]["complete"]:
            break
        time.sleep(0.1)
    [record] = listed
    assert record["mission_id"] == mission_id
    assert record["phase"] == "done"
    assert record["summary"]["samples"] > 0
    assert record["summary"]["radius_mean_m"] is not None
    assert client.get(f"/api/v1/missions/{mission_id}").json() == record
    assert client.get("/api/v1/missions/m-0000000000").status_code == 404
    assert client.get("/api/v1/missions/..%2Fetc").status_code in (404, 422)
    response = client.get(record["recording_url"])
    assert response.status_code == 200
    path = tmp_path / "download.mcap"
    path.write_bytes(response.content)
    info = recording_info(path)
    assert info.finished
    sent_setpoints = sum(1 for _, m in service.bus.published if isinstance(m, Setpoint))
    topics = {}
    for topic, _time_ns, _message in read_recording(path):
        topics[topic] = topics.get(topic, 0) + 1
    assert sum(n for t, n in topics.items() if t.endswith("/setpoint")) == (
        sent_setpoints
    )
    for topic in (
        "vehicle/uav-01/state",
        "vehicle/uav-01/setpoint",
        "vehicle/uav-01/event",
        "planner/plan",
        "planner/stats",
        "mission",
        "world",
        "mission/phase",
        "api/action",
    ):
        assert topics.get(topic, 0) > 0, topic
    assert topics["mission/phase"] == 5


def test_live_streams_past_the_cap_are_refused_and_a_closed_one_frees_its_slot(
    tmp_path,
) -> None:
    services: list[FakeService] = []
    settings = settings_for(tmp_path / "missions").model_copy(
        update={"api_max_event_streams": 3}
    )
    app = create_app(settings, service_factory=factory(["uav-01"], services))
    with Server(app, free_port()) as server:
        url = f"{server.url}/api/v1/events?telemetry_hz=15"
        with httpx.Client(timeout=10.0) as client:
            # refused requests take no slot
            for _ in range(5):
                bad = client.get(f"{server.url}/api/v1/events?telemetry_hz=99")
                assert bad.status_code == 422, bad.text
            opened = [client.stream("GET", url) for _ in range(3)]
            streams = [s.__enter__() for s in opened]
            try:
                assert all(s.status_code == 200 for s in streams)
                refused = client.get(url)
                assert refused.status_code == 503, refused.text
                assert refused.headers["retry-after"] == "5"
                assert refused.headers["content-type"].startswith(
                    "application/problem+json"
                )
                assert "GS_API_MAX_EVENT_STREAMS" in refused.json()["detail"]
                opened.pop().__exit__(None, None, None)
                streams.pop()
                deadline = time.monotonic() + 10.0
                while True:  # the server sees the client go at its next poll
                    with client.stream("GET", url) as again:
                        if again.status_code == 200:
                            break
                    assert time.monotonic() < deadline, "the slot was never freed"
                    time.sleep(0.1)
            finally:
                for s in opened:
                    s.__exit__(None, None, None)
