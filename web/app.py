"""The operator panel and the render loop that keeps page and fleet view in step.

``build_ui(server, fleet_view, api_client)`` lays out the GUI (planner stats, the
mission controls, the vehicle table) and returns an ``OperatorUi`` whose
``RenderLoop`` redraws scene and panel from fleet-view snapshots at 10-20 Hz.

Buttons call the REST API through ``ApiClient``, which never raises; the answer
or the error lands in the status line. Nothing here publishes on Zenoh.
"""

import json
import logging
import math
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from web.api_client import DEFAULT_SCENARIOS, ApiClient, ApiResult
from web.fleet_view import FleetSnapshot, FleetView
from web.scene import FleetScene

_log = logging.getLogger(__name__)

STATS_STALE_AFTER_S = 2.0
"""Planner stats older than this are flagged in the panel: the planner is gone."""

# Camera for a ring of 7 m radius at 2-5 m height: from the south, above, looking
# at the origin, so that the whole ring and the heights read at once.
CAMERA_POSITION_M = (0.0, -12.5, 8.5)
CAMERA_LOOK_AT_M = (0.0, 0.0, 1.0)

_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]<>()#+!|~])")


def markdown_escape(text: str) -> str:
    """``text`` with Markdown's special characters escaped, for status lines."""
    return _MARKDOWN_SPECIAL.sub(r"\\\1", text)


def parse_parameters(text: str) -> dict[str, float]:
    """Mission parameters from the panel's JSON text, e.g. ``{"radius_m": 7}``.

    Raises:
        ValueError: not a JSON object of finite numbers, with the reason.
    """
    stripped = text.strip()
    if not stripped:
        return {}
    try:
        value = json.loads(stripped)
    except json.JSONDecodeError as exc:
        raise ValueError(f"parameters are not JSON: {exc.msg}") from None
    if not isinstance(value, dict):
        raise ValueError("parameters must be a JSON object")
    parameters: dict[str, float] = {}
    for name, number in value.items():
        if isinstance(number, bool) or not isinstance(number, int | float):
            raise ValueError(f"parameter {name!r} must be a number")
        if not math.isfinite(number):
            raise ValueError(f"parameter {name!r} must be finite")
        parameters[name] = float(number)
    return parameters


def stats_markdown(snapshot: FleetSnapshot) -> str:
    """The planner's tick, replan time, ESS and friends, as the panel shows them."""
    lines: list[str] = []
    if snapshot.stats is None:
        lines.append("_Waiting for planner stats…_")
    else:
        stats = snapshot.stats.message
        lines += [
            f"**Tick** {stats.tick}",
            f"**Replan** {stats.replan_ms:.2f} ms "
            f"(interval {stats.tick_interval_ms:.1f} ms, "
            f"jitter {stats.jitter_ms:.1f} ms)",
            f"**ESS** {stats.ess:.1f} of {stats.num_samples} samples",
            f"**Vehicles** {stats.vehicles} · "
            f"**Deadline misses** {stats.deadline_misses}",
            f"**Cost** {stats.state_cost:.3g} · H {stats.horizon_steps} steps",
        ]
        age_s = snapshot.now_s - snapshot.stats.received_s
        if age_s > STATS_STALE_AFTER_S:
            lines.append(f"**Stale**: no stats for {age_s:.0f} s")
    if snapshot.mission is not None:
        mission = snapshot.mission.message
        lines.append(
            f"**Mission** {markdown_escape(mission.mission_id) or '–'} · "
            f"{markdown_escape(mission.scenario)} · {mission.phase.value}"
        )
    return "  \n".join(lines)


def vehicles_markdown(snapshot: FleetSnapshot) -> str:
    """One row per vehicle: id, mode, failsafe, battery, height, speed, link age."""
    if not snapshot.vehicles:
        return "_No vehicles heard yet._"
    rows = [
        "| id | mode | failsafe | batt. | h (m) | v (m/s) | age (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for vehicle_id, view in snapshot.vehicles.items():
        state = view.state
        speed_mps = math.hypot(state.velocity_mps[0], state.velocity_mps[1])
        failsafe = state.failsafe.value if state.failsafe is not None else "–"
        rows.append(
            f"| {vehicle_id} | {state.mode.value} | {failsafe} "
            f"| {state.battery_fraction * 100:.0f}% "
            f"| {state.position_m[2]:.2f} | {speed_mps:.1f} "
            f"| {snapshot.age_s(vehicle_id):.1f} |"
        )
    return "\n".join(rows)


@dataclass
class OperatorUi:
    """The handles ``build_ui`` made, and what refreshes them."""

    server: viser.ViserServer
    fleet_view: FleetView
    api_client: ApiClient
    scene: FleetScene
    stats: viser.GuiMarkdownHandle
    vehicles: viser.GuiMarkdownHandle
    scenario: viser.GuiDropdownHandle[str]
    parameters: viser.GuiTextHandle
    start: viser.GuiButtonHandle
    stop: viser.GuiButtonHandle
    land: viser.GuiButtonHandle
    status: viser.GuiMarkdownHandle

    def refresh(self, snapshot: FleetSnapshot) -> None:
        """Redraw the scene and the panel texts that changed."""
        self.scene.render(snapshot)
        _set_content(self.stats, stats_markdown(snapshot))
        _set_content(self.vehicles, vehicles_markdown(snapshot))

    def show_result(self, result: ApiResult) -> None:
        mark = "**OK**" if result.ok else "**Error**"
        _set_content(self.status, f"{mark} {markdown_escape(result.message)}")

    def set_scenarios(self, names: list[str]) -> None:
        """Offer ``names`` in the dropdown (Viser keeps the choice if listed)."""
        if names:
            self.scenario.options = names

    def start_mission(self) -> ApiResult:
        try:
            parameters = parse_parameters(self.parameters.value)
        except ValueError as exc:
            result = ApiResult(False, str(exc))
        else:
            result = self.api_client.start_mission(self.scenario.value, parameters)
        self.show_result(result)
        return result

    def stop_mission(self) -> ApiResult:
        result = self.api_client.stop_mission()
        self.show_result(result)
        return result

    def land_all(self) -> ApiResult:
        result = self.api_client.land_all()
        self.show_result(result)
        return result


def _set_content(handle: viser.GuiMarkdownHandle, content: str) -> None:
    if handle.content != content:
        handle.content = content


def build_ui(
    server: viser.ViserServer, fleet_view: FleetView, api_client: ApiClient
) -> OperatorUi:
    """Lay out the operator page on ``server`` and wire its buttons to the API.

    Args:
        server: the Viser server; its scene and GUI are shared by every browser.
        fleet_view: what the page shows; read, never written, here.
        api_client: where the buttons go.

    Returns:
        The UI, whose ``refresh`` the render loop calls.
    """
    server.gui.configure_theme(control_layout="fixed", control_width="large")
    server.initial_camera.position = CAMERA_POSITION_M
    server.initial_camera.look_at = CAMERA_LOOK_AT_M
    scene = FleetScene(server.scene)

    with server.gui.add_folder("Planner"):
        stats = server.gui.add_markdown("_Waiting for planner stats…_")
    with server.gui.add_folder("Mission"):
        scenario = server.gui.add_dropdown(
            "Scenario", list(DEFAULT_SCENARIOS), initial_value=DEFAULT_SCENARIOS[0]
        )
        parameters = server.gui.add_text(
            "Parameters",
            "{}",
            hint='JSON object of numbers, e.g. {"radius_m": 7}',
        )
        start = server.gui.add_button("Start mission", color="green")
        stop = server.gui.add_button("Stop mission", color="orange")
        land_all = server.gui.add_button(
            "Land all", color="red", hint="Emergency: stop the mission, land everyone"
        )
        status = server.gui.add_markdown(f"API: {markdown_escape(api_client.base_url)}")
    with server.gui.add_folder("Vehicles"):
        vehicles = server.gui.add_markdown("_No vehicles heard yet._")

    ui = OperatorUi(
        server=server,
        fleet_view=fleet_view,
        api_client=api_client,
        scene=scene,
        stats=stats,
        vehicles=vehicles,
        scenario=scenario,
        parameters=parameters,
        start=start,
        stop=stop,
        land=land_all,
        status=status,
    )
    start.on_click(_busy(start, ui.start_mission))
    stop.on_click(_busy(stop, ui.stop_mission))
    land_all.on_click(_busy(land_all, ui.land_all))
    return ui


def _busy(
    button: viser.GuiButtonHandle, action: Callable[[], object]
) -> Callable[[Any], None]:
    """A click handler that disables ``button`` while ``action`` runs."""

    def on_click(_event: Any) -> None:
        button.disabled = True
        try:
            action()
        except Exception:  # never into Viser's thread pool
            _log.exception("%s failed", button.label)
        finally:
            button.disabled = False

    return on_click


class ScenarioLoader(threading.Thread):
    """Asks the API for its scenarios until it answers, off the page's threads.

    The API may come up after the page; until then the dropdown offers
    ``DEFAULT_SCENARIOS``.
    """

    def __init__(
        self, ui: OperatorUi, stop: threading.Event, retry_s: float = 5.0
    ) -> None:
        super().__init__(name="web-scenarios", daemon=True)
        self._ui = ui
        self._stop_event = stop
        self._retry_s = retry_s

    def run(self) -> None:
        while not self._stop_event.is_set():
            names = self._ui.api_client.scenarios()
            if names is not None:
                self._ui.set_scenarios(names)
                _log.info("scenarios from the API: %s", names)
                return
            self._stop_event.wait(self._retry_s)


class RenderLoop(threading.Thread):
    """Redraws the page from the fleet view at ``rate_hz`` until ``stop`` is set.

    Also forgets vehicles silent for ``vehicle_timeout_s``, which removes their
    nodes from the scene.
    """

    def __init__(
        self,
        ui: OperatorUi,
        stop: threading.Event,
        rate_hz: float = 15.0,
        vehicle_timeout_s: float = 10.0,
    ) -> None:
        super().__init__(name="web-render", daemon=True)
        self._ui = ui
        self._stop_event = stop
        self._period_s = 1.0 / rate_hz
        self._vehicle_timeout_s = vehicle_timeout_s
        self._last_error_log_s = -math.inf

    def step(self) -> None:
        gone = self._ui.fleet_view.prune(self._vehicle_timeout_s)
        if gone:
            _log.info("vehicles gone for > %.0f s: %s", self._vehicle_timeout_s, gone)
        snapshot = self._ui.fleet_view.snapshot()
        with self._ui.server.atomic():
            self._ui.refresh(snapshot)

    def run(self) -> None:
        next_s = time.monotonic()
        while not self._stop_event.is_set():
            try:
                self.step()
            except Exception:  # keep drawing; one bad frame must not end the page
                now = time.monotonic()
                if now - self._last_error_log_s > 5.0:
                    self._last_error_log_s = now
                    _log.exception("render step failed")
            next_s = max(next_s + self._period_s, time.monotonic())
            self._stop_event.wait(next_s - time.monotonic())
