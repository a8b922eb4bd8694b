"""The real system for the browser tests: router, ``groundstation serve``, simulated
agents and ``python -m web``, each a process on its own loopback ports.

The router runs in the test's process (``tests.conftest.router_locator``); every
other program is started by ``tests.conftest.Processes`` and stopped by its PID at
teardown. ``start_system`` returns once the API answers with every vehicle alive
and the page is served.
"""

import contextlib
import shutil
import time
from dataclasses import dataclass
from typing import Any

import httpx

from groundstation.benchmarks.ui_load import CHROMIUM_ARGS as UI_LOAD_CHROMIUM_ARGS
from groundstation.scenarios.holding import takeoff_layout_m
from tests.conftest import Processes, free_port, wait_for

CHROMIUM = shutil.which("chromium")
CHROMIUM_ARGS = list(UI_LOAD_CHROMIUM_ARGS)
"""Headless Debian Chromium with software WebGL, as the UI load bench runs it."""
TOKEN = "browser-test-token"


@dataclass
class System:
    api_url: str
    web_url: str
    vehicles: list[str]

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.api_url, timeout=5.0)

    def get(self, path: str) -> Any:
        with self.client() as client:
            response = client.get(path)
            return response.json() if response.is_success else None


def start_system(
    processes: Processes,
    router_locator: str,
    vehicles: int = 3,
    web_args: tuple[str, ...] = (),
) -> System:
    ids = [f"uav-{i + 1:02d}" for i in range(vehicles)]
    layout = takeoff_layout_m(vehicles)
    for vehicle_id, (east, north) in zip(ids, layout, strict=True):
        processes.start(
            vehicle_id,
            "-m",
            "vehicle_agent",
            "--id",
            vehicle_id,
            "--backend",
            "sim",
            "--connect",
            router_locator,
            f"--start-enu={east:.2f},{north:.2f}",
            "--seed",
            "0",
        )
    api_port, web_port = free_port(), free_port()
    system = System(
        f"http://127.0.0.1:{api_port}", f"http://127.0.0.1:{web_port}/", ids
    )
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
    processes.start(
        "web",
        "-m",
        "web",
        "--port",
        str(web_port),
        "--api",
        system.api_url,
        "--mode",
        "peer",
        "--connect",
        router_locator,
        # at its own priority: the page is what these tests drive, and the
        # browser beside it would otherwise outrun a UI server at nice 10
        "--nice",
        "0",
        *web_args,
    )

    def up() -> bool:
        with contextlib.suppress(httpx.HTTPError, ValueError, KeyError):
            health = httpx.get(f"{system.api_url}/api/v1/health", timeout=1.0).json()
            page = httpx.get(system.web_url, timeout=1.0)
            return (
                health["status"] == "ok"
                and health["vehicles_alive"] == vehicles
                and page.status_code == 200
            )
        return False

    wait_for(up, 120, f"the API with {vehicles} live vehicles and the page")
    return system


def wait_until(predicate: Any, timeout_s: float, what: str) -> None:
    """``wait_for`` with a poll every 0.25 s."""
    wait_for(predicate, timeout_s, what, interval_s=0.25)


def mission(system: System) -> dict[str, Any] | None:
    value: dict[str, Any] | None = system.get("/api/v1/missions/current")
    return value


def modes(system: System) -> dict[str, str]:
    return {v["vehicle_id"]: v["mode"] for v in system.get("/api/v1/vehicles") or []}


def now_s() -> float:
    return time.monotonic()
