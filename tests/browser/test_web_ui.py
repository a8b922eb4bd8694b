"""The operator page in a real headless Chromium (STYLE §7, testing.md).

Everything the page needs is started here, on fresh 127.0.0.1 ports with multicast
scouting off: a Zenoh router session, a fake swarm publishing three vehicles on a
circle with planner stats and a plan, a fake REST API that records requests, and
``python -m web`` as a subprocess. Playwright drives Debian's chromium (its own
browser download does not work on these machines) and saves a screenshot to
``artifacts/ui.png``.
"""

import contextlib
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "artifacts"
CHROMIUM = shutil.which("chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VEHICLES = ("uav-01", "uav-02", "uav-03")
RING_RADIUS_M = 7.0
NAMESPACE = "uitest"

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="Debian's chromium is not installed (apt-get install -y chromium)",
    ),
]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def zenoh_session(mode: str, **endpoints: list[str]) -> Any:
    import zenoh

    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    for name, locators in endpoints.items():
        config.insert_json5(f"{name}/endpoints", json.dumps(locators))
    return zenoh.open(config)


# A fake swarm ------------------------------------------------------------------


def publish_swarm(session: Any, stop: threading.Event, rate_hz: float = 20.0) -> None:
    """Three vehicles circling the origin, planner stats and a plan, until stop."""
    from groundstation.protocol import (
        Failsafe,
        FlightMode,
        Keys,
        MissionPhase,
        MissionState,
        Plan,
        PlannedPath,
        PlannerStats,
        VehicleState,
        encode,
    )

    keys = Keys(NAMESPACE)
    omega_radps = 2.0 / RING_RADIUS_M  # 2 m/s along the ring
    seq = 0
    start_s = time.monotonic()
    while not stop.is_set():
        t_s = time.monotonic() - start_s
        paths = []
        for index, vehicle_id in enumerate(VEHICLES):
            angle = omega_radps * t_s + index * 2.0 * math.pi / len(VEHICLES)
            height_m = 2.0 + 0.75 * index
            east, north = (
                RING_RADIUS_M * math.cos(angle),
                RING_RADIUS_M * math.sin(angle),
            )
            held = vehicle_id == "uav-03"
            state = VehicleState(
                vehicle_id=vehicle_id,
                seq=seq,
                stamp_s=time.time(),
                position_m=(east, north, height_m),
                velocity_mps=(-2.0 * math.sin(angle), 2.0 * math.cos(angle), 0.0),
                yaw_rad=(angle + math.pi / 2.0) % (2.0 * math.pi) - math.pi,
                armed=True,
                mode=FlightMode.HOLD if held else FlightMode.TRACKING,
                failsafe=Failsafe.SETPOINT_STALE if held else None,
                battery_fraction=0.9 - 0.1 * index,
            )
            session.put(keys.state(vehicle_id), encode(state))
            ahead = [angle + omega_radps * step * (1.0 / 15.0) for step in range(1, 16)]
            paths.append(
                PlannedPath(
                    vehicle_id=vehicle_id,
                    positions_m=[
                        (RING_RADIUS_M * math.cos(a), RING_RADIUS_M * math.sin(a))
                        for a in ahead
                    ],
                    height_m=height_m,
                )
            )
        stamp_s = time.time()
        session.put(
            keys.planner_stats,
            encode(
                PlannerStats(
                    seq=seq,
                    stamp_s=stamp_s,
                    tick=seq,
                    mission_id="m-test",
                    scenario="holding",
                    vehicles=len(VEHICLES),
                    replan_ms=3.5,
                    tick_interval_ms=66.7,
                    ess=123.4,
                    state_cost=10.0,
                    num_samples=10_000,
                    horizon_steps=15,
                    deadline_misses=0,
                    jitter_ms=0.2,
                )
            ),
        )
        session.put(
            keys.planner_plan,
            encode(
                Plan(
                    seq=seq,
                    stamp_s=stamp_s,
                    tick=seq,
                    mission_id="m-test",
                    dt_s=1.0 / 15.0,
                    paths=paths,
                )
            ),
        )
        if seq % 20 == 0:
            session.put(
                keys.mission,
                encode(
                    MissionState(
                        seq=seq,
                        stamp_s=stamp_s,
                        mission_id="m-test",
                        scenario="holding",
                        phase=MissionPhase.RUNNING,
                        parameters={"radius_m": RING_RADIUS_M},
                        vehicles=list(VEHICLES),
                    )
                ),
            )
        seq += 1
        stop.wait(1.0 / rate_hz)


# A fake REST API ---------------------------------------------------------------


@dataclass
class FakeApi:
    server: ThreadingHTTPServer
    requests: list[tuple[str, str, dict[str, Any] | None]] = field(default_factory=list)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def posted(self, path: str) -> list[dict[str, Any] | None]:
        return [
            body for method, p, body in self.requests if (method, p) == ("POST", path)
        ]


@contextlib.contextmanager
def fake_api() -> Iterator[FakeApi]:
    api: FakeApi

    class Handler(BaseHTTPRequestHandler):
        def _answer(self, status: int, body: Any) -> None:
            payload = json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def do_GET(self) -> None:
            api.requests.append(("GET", self.path, None))
            if self.path == "/api/v1/scenarios":
                self._answer(200, [{"name": "holding", "parameters": {}}])
            else:
                self._answer(404, {"title": "Not Found"})

        def do_POST(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            raw = self.rfile.read(length) if length else b""
            body = json.loads(raw) if raw else None
            api.requests.append(("POST", self.path, body))
            if self.path == "/api/v1/missions":
                self._answer(201, {"mission_id": "m-test", "phase": "preflight"})
            elif self.path == "/api/v1/missions/current/stop":
                self._answer(202, {"mission_id": "m-test", "phase": "landing"})
            else:
                self._answer(404, {"title": "Not Found"})

        def log_message(self, format: str, *args: Any) -> None:
            pass

    api = FakeApi(ThreadingHTTPServer(("127.0.0.1", 0), Handler))
    thread = threading.Thread(target=api.server.serve_forever, daemon=True)
    thread.start()
    try:
        yield api
    finally:
        api.server.shutdown()
        api.server.server_close()
        thread.join(timeout=5)


# The page process --------------------------------------------------------------


def wait_for_http(url: str, process: subprocess.Popen[bytes], timeout_s: float) -> None:
    import httpx

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"python -m web exited with {process.returncode}")
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(url, timeout=1.0).status_code == 200:
                return
        time.sleep(0.2)
    raise AssertionError(f"{url} did not answer within {timeout_s} s")


def stop_process(process: subprocess.Popen[bytes]) -> int:
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait(timeout=5)
    return process.returncode


@pytest.mark.timeout(120)
def test_page_shows_the_swarm_and_starts_a_mission() -> None:
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import expect, sync_playwright

    zenoh_port = free_port()
    router = zenoh_session("router", listen=[f"tcp/127.0.0.1:{zenoh_port}"])
    publisher = zenoh_session("peer", connect=[f"tcp/127.0.0.1:{zenoh_port}"])
    stop = threading.Event()
    swarm = threading.Thread(target=publish_swarm, args=(publisher, stop), daemon=True)
    swarm.start()
    web_port = free_port()
    url = f"http://127.0.0.1:{web_port}/"
    log_path = ARTIFACTS / "web.log"
    ARTIFACTS.mkdir(exist_ok=True)
    process: subprocess.Popen[bytes] | None = None
    try:
        with fake_api() as api, log_path.open("wb") as log:
            process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "web",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(web_port),
                    "--api",
                    api.url,
                    "--namespace",
                    NAMESPACE,
                    "--mode",
                    "peer",
                    "--connect",
                    f"tcp/127.0.0.1:{zenoh_port}",
                ],
                cwd=REPO,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            wait_for_http(url, process, timeout_s=30)

            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(
                    executable_path=CHROMIUM, args=CHROMIUM_ARGS
                )
                try:
                    page = browser.new_page(viewport={"width": 1400, "height": 850})
                    page.goto(url)
                    page.wait_for_selector("canvas", timeout=30_000)

                    for vehicle_id in VEHICLES:
                        expect(page.get_by_role("cell", name=vehicle_id)).to_be_visible(
                            timeout=20_000
                        )
                    expect(
                        page.get_by_role("cell", name="setpoint_stale")
                    ).to_be_visible()
                    expect(page.get_by_text(re.compile(r"Tick\s*\d+"))).to_be_visible()

                    page.get_by_role("button", name="Start mission").click()
                    deadline = time.monotonic() + 10
                    while not api.posted("/api/v1/missions"):
                        assert time.monotonic() < deadline, api.requests
                        time.sleep(0.1)
                    assert api.posted("/api/v1/missions")[0] == {
                        "scenario": "holding",
                        "parameters": {},
                    }
                    expect(
                        page.get_by_text(re.compile("missions: 201"))
                    ).to_be_visible()

                    page.get_by_role("button", name="Stop mission").click()
                    expect(page.get_by_text(re.compile("stop: 202"))).to_be_visible()
                    assert api.posted("/api/v1/missions/current/stop") == [None]

                    # The software-WebGL notice would hide part of the picture.
                    with contextlib.suppress(PlaywrightError):
                        page.locator(".mantine-Notification-closeButton").first.click(
                            timeout=2_000
                        )
                    time.sleep(3.0)  # let the trails grow for the picture
                    page.screenshot(path=str(ARTIFACTS / "ui.png"))
                finally:
                    browser.close()
            assert stop_process(process) == 0, log_path.read_text()
    finally:
        if process is not None:
            stop_process(process)
        stop.set()
        swarm.join(timeout=5)
        publisher.close()
        router.close()
