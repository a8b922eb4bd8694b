"""The operator page in Debian's headless Chromium against the real system.

A Zenoh router (in this process), ``groundstation serve``, three simulated
``vehicle-agent`` s and ``python -m web``, each on its own loopback ports
(``tests.browser.system``). Two browser contexts open the page: the operator logs
in with the API's token and flies from the page; the other never logs in and
cannot act. Every step's effect is checked through the REST API, not the page,
and a screenshot of each step goes to the test's tmp dir and ``artifacts/ui/``.
"""

import re
import shutil
import time
from pathlib import Path
from typing import Any

import pytest

from tests.browser.system import (
    CHROMIUM,
    CHROMIUM_ARGS,
    TOKEN,
    System,
    mission,
    modes,
    start_system,
    wait_until,
)

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "artifacts" / "ui"
VIEWPORT = {"width": 1000, "height": 680}
LANDED_OR_LANDING = {"landing", "landed", "disarmed"}

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="Debian's chromium is not installed (apt-get install -y chromium)",
    ),
]


class Shots:
    """Numbered screenshots under the test's tmp dir, copied to artifacts/ui/."""

    def __init__(self, tmp_path: Path, prefix: str) -> None:
        self.prefix = prefix
        self.dir = tmp_path / "screenshots"
        self.dir.mkdir()
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        self.count = 0

        self.started_s = time.monotonic()

    def take(self, page: Any, name: str) -> None:
        print(f"{time.monotonic() - self.started_s:6.1f} s  {name}", flush=True)
        self.count += 1
        path = self.dir / f"{self.prefix}-{self.count:02d}-{name}.png"
        page.screenshot(path=str(path))
        shutil.copy(path, ARTIFACTS / path.name)


def open_page(browser: Any, system: System) -> Any:
    page = browser.new_context(viewport=VIEWPORT).new_page()
    page.goto(system.web_url)
    page.wait_for_selector("canvas", timeout=60_000)
    # the software-WebGL notice would hide part of the pictures
    page.add_style_tag(content="[role=alert] { display: none !important; }")
    return page


def token_box(page: Any) -> Any:
    return page.get_by_text("Operator token", exact=True).locator(
        "xpath=following::input[1]"
    )


def slider(page: Any, label: str) -> Any:
    return page.get_by_text(label, exact=True).locator(
        "xpath=following::*[@role='slider'][1]"
    )


def assert_ui_holds_no_token(system: System, processes: Any) -> None:
    (web,) = [proc for name, proc in processes.children if name == "web"]
    for part in ("cmdline", "environ"):
        assert TOKEN.encode() not in Path(f"/proc/{web.pid}/{part}").read_bytes()


# a real system: start-up, two take-offs and landings, software WebGL on 2 cores
@pytest.mark.timeout(300)
def test_an_operator_flies_from_the_page_and_a_viewer_cannot(
    router_locator: str, processes: Any, tmp_path: Path
) -> None:
    from playwright.sync_api import expect, sync_playwright

    shots = Shots(tmp_path, "operator")
    system = start_system(processes, router_locator)
    assert_ui_holds_no_token(system, processes)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM, args=CHROMIUM_ARGS
        )
        try:
            # The operator logs in.
            operator = open_page(browser, system)
            for vehicle_id in system.vehicles:
                expect(operator.get_by_role("cell", name=vehicle_id)).to_be_visible(
                    timeout=20_000
                )
            token_box(operator).fill(TOKEN)
            operator.get_by_role("button", name="Log in").click()
            expect(operator.get_by_text("Logged in.")).to_be_visible()
            start = operator.get_by_role("button", name="Start mission")
            expect(start).to_be_enabled()
            expect(token_box(operator)).to_be_hidden()
            shots.take(operator, "logged-in")

            # Meanwhile a second browser, without login: it sees the swarm, every
            # control that acts is disabled, a click forced through is refused
            # by its session, and a wrong token is told as such.
            viewer = open_page(browser, system)
            expect(viewer.get_by_role("cell", name="uav-01")).to_be_visible(
                timeout=20_000
            )
            start_b = viewer.get_by_role("button", name="Start mission")
            expect(start_b).to_be_disabled()
            start_b.click(force=True)
            token_box(viewer).fill("not-the-token")
            viewer.get_by_role("button", name="Log in").click()
            expect(viewer.get_by_text("the API refused this token")).to_be_visible()
            expect(start_b).to_be_disabled()
            assert mission(system) is None
            shots.take(viewer, "viewer-refused")
            # software WebGL: two live pages on two cores starve the planner
            viewer.context.close()

            # The operator starts the holding pattern.
            start.click()
            expect(operator.get_by_text(re.compile(r"missions: 201"))).to_be_visible()
            wait_until(
                lambda: (mission(system) or {}).get("phase") == "running",
                60,
                "the holding mission running (REST)",
            )
            shots.take(operator, "holding-running")

            # A slider step is a live PATCH of the running mission.
            vmax = slider(operator, "vmax (m/s)")
            vmax.focus()
            vmax.press("ArrowRight")
            wait_until(
                lambda: (
                    (mission(system) or {}).get("parameters", {}).get("vmax_mps")
                    == pytest.approx(3.2)
                ),
                10,
                "vmax_mps 3.2 through REST after the slider moved",
            )
            expect(operator.get_by_text(re.compile(r"PATCH .*: 200"))).to_be_visible()
            shots.take(operator, "slider-patched")

            # The event log has the mission's phases from the API's stream, and
            # the plots draw the planner's stats.
            expect(
                operator.get_by_text(re.compile(r"mission m-\w+: running"))
            ).to_be_visible()
            operator.get_by_text("Plots", exact=True).click()
            expect(operator.locator(".uplot").first).to_be_visible()
            operator.locator(".uplot").nth(1).scroll_into_view_if_needed()
            shots.take(operator, "plots-and-log")
            operator.get_by_text("Plots", exact=True).click()  # fold them again

            # Stop, then the drunken quadrotor: its building and wall appear.
            operator.get_by_role("button", name="Stop mission").click()
            wait_until(lambda: mission(system) is None, 60, "the holding mission over")
            operator.get_by_role("combobox", name="Scenario").click()
            operator.get_by_role("option", name="drunken").click()
            expect(slider(operator, "target weight")).to_be_visible()
            start.click()
            wait_until(
                lambda: (mission(system) or {}).get("scenario") == "drunken",
                10,
                "the drunken mission started (REST)",
            )
            assert mission(system)["vehicles"] == ["uav-01"]  # type: ignore[index]
            for box in ("obstacle-0", "obstacle-1"):
                expect(operator.get_by_text(re.compile(f"box {box}"))).to_be_visible(
                    timeout=10_000
                )
            wait_until(
                lambda: "/world/obstacle/obstacle-1" in processes.log("web"),
                10,
                "the web process drawing the building and the wall",
            )
            operator.get_by_text("Camera", exact=True).click()
            operator.get_by_role("button", name="Fit swarm").click()
            operator.wait_for_timeout(1500)
            shots.take(operator, "drunken-world")

            # The emergency asks for confirmation, then lands every vehicle.
            operator.get_by_role("button", name="Emergency: land all").click()
            confirm = operator.get_by_role(
                "button", name="Confirm: land every vehicle now"
            )
            expect(confirm).to_be_visible()
            shots.take(operator, "emergency-confirm")
            confirm.click()
            wait_until(
                lambda: set(modes(system).values()) <= LANDED_OR_LANDING,
                20,
                "every vehicle landing or landed after the emergency (REST)",
            )
            expect(operator.get_by_text(re.compile(r"land-all: 200"))).to_be_visible()
            shots.take(operator, "emergency-landed")

            # A viewer that comes now sees the swarm and still cannot act.
            viewer = open_page(browser, system)
            expect(viewer.get_by_role("cell", name="uav-01")).to_be_visible()
            for name in ("Start mission", "Stop mission", "Emergency: land all"):
                expect(viewer.get_by_role("button", name=name)).to_be_disabled()
            shots.take(viewer, "viewer-end")
        finally:
            browser.close()
    actions = [e for e in (system.get("/api/v1/missions") or []) if e.get("scenario")]
    assert {a["scenario"] for a in actions} >= {"holding", "drunken"}


@pytest.mark.timeout(180)
def test_viewing_can_require_a_login(
    router_locator: str, processes: Any, tmp_path: Path
) -> None:
    """With ``--view-requires-login`` a browser sees the swarm only after login."""
    from playwright.sync_api import expect, sync_playwright

    shots = Shots(tmp_path, "login-to-view")
    system = start_system(
        processes, router_locator, vehicles=1, web_args=("--view-requires-login",)
    )
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM, args=CHROMIUM_ARGS
        )
        try:
            page = open_page(browser, system)
            expect(page.get_by_role("button", name="Log in")).to_be_visible()
            expect(
                page.get_by_text("This page shows the swarm after login.")
            ).to_be_visible()
            page.wait_for_timeout(2000)  # a state or two would have arrived by now
            expect(page.get_by_role("cell", name="uav-01")).to_have_count(0)
            shots.take(page, "login-required")
            token_box(page).fill(TOKEN)
            page.get_by_role("button", name="Log in").click()
            expect(page.get_by_role("cell", name="uav-01")).to_be_visible(
                timeout=20_000
            )
            shots.take(page, "login-required-after")
        finally:
            browser.close()
