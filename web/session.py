"""One browser's operator session: its login, its controls and its camera.

Every browser that opens the page gets an ``OperatorSession`` on its own GUI
(``client.gui``), so that what one operator types, chooses and sees in a status
line is theirs alone. The session keeps the operator's token in memory, for as
long as the browser is connected, and sends it with every REST call it makes on
that operator's behalf; the UI process has no token of its own. Until the API
has accepted a token (``GET /api/v1/auth``), every control that acts is disabled
and an action asked for anyway is refused in the status line.

Callbacks run on Viser's thread pool and call the API through ``ApiClient``,
which never raises; whatever goes wrong lands in the session's status line.

A login lasts ``SESSION_TTL_S`` at most, then the operator logs in again. Failed
logins are throttled: after ``FREE_ATTEMPTS`` wrong tokens in a session, each next
attempt waits twice as long as the last (``LOGIN_BACKOFF_S`` doubling, at most
``MAX_LOGIN_WAIT_S``) before the API is asked, so a token cannot be guessed from
the page at any useful rate.
"""

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import viser

from groundstation.protocol import CommandKind, MissionPhase
from groundstation.protocol.rest import ParameterValue, ScenarioOut
from web.api_client import ApiClient, ApiResult
from web.camera import (
    CameraPose,
    fit_view,
    follow_view,
    moved_enough,
    points_of_interest,
    top_view,
)
from web.fleet_view import FleetSnapshot, FleetView
from web.params_form import FieldSpec, ParameterForm, field_specs, set_value
from web.text import markdown_escape

_log = logging.getLogger(__name__)

LIVE_AFTER_S = 2.0
"""A vehicle heard within this long counts as live when a mission picks vehicles."""
ACTIVE_PHASES = frozenset(
    {MissionPhase.PREFLIGHT, MissionPhase.TAKEOFF, MissionPhase.RUNNING}
)
"""A mission in these phases takes live parameter changes."""
NO_FOLLOW = "(none)"
SESSION_TTL_S = 8 * 3600.0
"""A login lasts this long at most; then the operator logs in again [s]."""
FREE_ATTEMPTS = 3
"""Wrong tokens a session may try before its attempts are throttled."""
LOGIN_BACKOFF_S = 2.0
"""The first throttled attempt waits this long, each next one twice as long [s]."""
MAX_LOGIN_WAIT_S = 300.0
"""The longest a throttled attempt waits [s]."""
VEHICLE_ACTIONS: tuple[tuple[str, CommandKind], ...] = (
    ("Land", CommandKind.LAND),
    ("Return to launch", CommandKind.RTL),
    ("Hold", CommandKind.HOLD),
)


class ScenarioCatalog:
    """The API's scenarios, shared by every session; filled once it answers."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._scenarios: dict[str, ScenarioOut] = {}
        self.version = 0

    def set(self, scenarios: list[ScenarioOut]) -> None:
        with self._lock:
            self._scenarios = {s.name: s for s in scenarios}
            self.version += 1

    def names(self) -> list[str]:
        with self._lock:
            return list(self._scenarios)

    def get(self, name: str) -> ScenarioOut | None:
        with self._lock:
            return self._scenarios.get(name)


@dataclass
class _Controls:
    """The handles that act, disabled until login."""

    scenario: viser.GuiDropdownHandle[str]
    start: viser.GuiButtonHandle
    stop: viser.GuiButtonHandle
    emergency: viser.GuiButtonHandle
    vehicle: viser.GuiDropdownHandle[str]
    vehicle_buttons: list[viser.GuiButtonHandle] = field(default_factory=list)
    kill: viser.GuiButtonHandle | None = None

    def all(self) -> list[Any]:
        handles: list[Any] = [
            self.scenario,
            self.start,
            self.stop,
            self.emergency,
            self.vehicle,
            *self.vehicle_buttons,
        ]
        if self.kill is not None:
            handles.append(self.kill)
        return handles


class OperatorSession:
    """The login, mission, vehicle and camera folders of one browser.

    Args:
        client: the browser's Viser handle.
        api: shared, credential-free API client.
        fleet_view: the swarm as Zenoh tells it (read only).
        catalog: the scenarios and their parameter schemas.
        on_login: called with the session after the API accepted its token.
        on_logout: called with the session after it logged out.
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        api: ApiClient,
        fleet_view: FleetView,
        catalog: ScenarioCatalog,
        on_login: Callable[["OperatorSession"], None] | None = None,
        on_logout: Callable[["OperatorSession"], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        session_ttl_s: float = SESSION_TTL_S,
    ) -> None:
        self.client = client
        self._clock = clock
        self._session_ttl_s = session_ttl_s
        self._logged_in_at_s = 0.0
        self._failed_logins = 0
        self._next_login_s = -float("inf")
        self._api = api
        self._fleet = fleet_view
        self._catalog = catalog
        self._on_login = on_login
        self._on_logout = on_logout
        self._token: str | None = None
        self._lock = threading.Lock()
        self._form_lock = threading.RLock()
        self._form: ParameterForm | None = None
        self._catalog_version = -1
        self._vehicle_ids: list[str] = []
        self._camera_pose: CameraPose | None = None
        self._shown_mission = False
        gui = client.gui

        with gui.add_folder("Operator", order=0):
            self.login_status = gui.add_markdown(
                "**Viewing only.** Log in with the operator token to act."
            )
            self.token = gui.add_text(
                "Operator token", "", hint="The API's bearer token (GS_API_TOKEN)"
            )
            self.login = gui.add_button("Log in", color="blue")
            self.logout = gui.add_button("Log out", visible=False)
        with gui.add_folder("Mission", order=1):
            scenario = gui.add_dropdown(
                "Scenario", ["holding"], initial_value="holding", disabled=True
            )
            self._params_folder = gui.add_folder("Parameters")
            start = gui.add_button("Start mission", color="green", disabled=True)
            stop = gui.add_button("Stop mission", color="orange", disabled=True)
            emergency = gui.add_button(
                "Emergency: land all",
                color="red",
                disabled=True,
                hint="Stop the mission and land every live vehicle where it is",
            )
            self.confirm_emergency = gui.add_button(
                "Confirm: land every vehicle now", color="red", visible=False
            )
            self.cancel_emergency = gui.add_button("Cancel emergency", visible=False)
            self.status = gui.add_markdown(f"API: {markdown_escape(api.base_url)}")
        with gui.add_folder("Vehicle commands", order=2, expand_by_default=False):
            vehicle = gui.add_dropdown(
                "Vehicle", ["–"], initial_value="–", disabled=True
            )
            buttons = [
                gui.add_button(label, disabled=True) for label, _ in VEHICLE_ACTIONS
            ]
            kill = gui.add_button(
                "Kill motors",
                color="red",
                disabled=True,
                hint="Disarm in the air: the vehicle falls. Last resort.",
            )
            self.kill_typed = gui.add_text(
                "Type its id",
                "",
                visible=False,
                hint="The vehicle's id, typed: a KILL is never one click away",
            )
            self.confirm_kill = gui.add_button(
                "Confirm: kill motors now", color="red", visible=False
            )
            self.cancel_kill = gui.add_button("Cancel kill", visible=False)
        with gui.add_folder("Camera", order=3, expand_by_default=False):
            self.fit = gui.add_button("Fit swarm")
            self.top = gui.add_button("Top view")
            self.follow = gui.add_dropdown(
                "Follow", [NO_FOLLOW], initial_value=NO_FOLLOW
            )
            self.auto_frame = gui.add_checkbox(
                "Auto-frame",
                True,
                hint="Keep whatever flies in view (off: the camera stays put)",
            )
        self.controls = _Controls(
            scenario=scenario,
            start=start,
            stop=stop,
            emergency=emergency,
            vehicle=vehicle,
            vehicle_buttons=buttons,
            kill=kill,
        )
        self._wire(buttons)
        self._apply_catalog()

    # Wiring ------------------------------------------------------------------

    def _wire(self, vehicle_buttons: list[viser.GuiButtonHandle]) -> None:
        self.login.on_click(self._guarded(self.log_in))
        self.logout.on_click(self._guarded(self.log_out))
        c = self.controls
        c.scenario.on_update(self._guarded(self._scenario_chosen))
        c.start.on_click(self._guarded(self.start_mission))
        c.stop.on_click(self._guarded(self.stop_mission))
        c.emergency.on_click(self._guarded(self._ask_emergency))
        self.confirm_emergency.on_click(self._guarded(self.emergency))
        self.cancel_emergency.on_click(self._guarded(self._cancel_emergency))
        for button, (_, kind) in zip(vehicle_buttons, VEHICLE_ACTIONS, strict=True):
            button.on_click(self._guarded(self._vehicle_action(kind)))
        if c.kill is not None:
            c.kill.on_click(self._guarded(self._ask_kill))
        self.confirm_kill.on_click(self._guarded(self.kill_vehicle))
        self.cancel_kill.on_click(self._guarded(self._cancel_kill))
        self.fit.on_click(self._guarded(lambda: self.apply_camera("fit")))
        self.top.on_click(self._guarded(lambda: self.apply_camera("top")))
        self.follow.on_update(self._guarded(lambda: self.apply_camera("follow")))

    def _guarded(self, action: Callable[[], object]) -> Callable[[Any], None]:
        """A callback that never raises into Viser's thread pool."""

        def callback(event: Any) -> None:
            if getattr(event, "client", None) is None and not _is_button(event):
                return  # our own assignment, not the operator's
            try:
                action()
            except Exception:
                _log.exception("operator action failed")
                self.show("**Error**: the action failed in the UI; see its log")

        return callback

    # Login -------------------------------------------------------------------

    @property
    def logged_in(self) -> bool:
        return self._token is not None

    def log_in(self) -> ApiResult:
        token = self.token.value.strip()
        now = self._clock()
        if not token:
            result = ApiResult(False, "enter the operator token first")
        elif now < self._next_login_s:
            wait_s = self._next_login_s - now
            result = ApiResult(
                False,
                f"{self._failed_logins} wrong tokens: try again in {wait_s:.0f} s",
            )
        else:
            result = self._api.check_token(token)
            if not result.ok:
                self._failed(now)
        if not result.ok:
            self.login_status.content = (
                f"**Not logged in**: {markdown_escape(result.message)}"
            )
            return result
        self._failed_logins = 0
        self._next_login_s = -float("inf")
        self._logged_in_at_s = now
        with self._lock:
            self._token = token
        set_value(self.token, "")
        self.token.visible = False
        self.login.visible = False
        self.logout.visible = True
        self.login_status.content = "**Logged in.** Your actions use your token."
        if not self._catalog.names():
            listed = self._api.scenario_list(token)
            if listed:
                self._catalog.set(listed)
        self._apply_catalog()
        self._set_enabled(True)
        if self._on_login is not None:
            self._on_login(self)
        return result

    def _failed(self, now_s: float) -> None:
        """One more wrong token: throttle the next attempt past the free ones."""
        self._failed_logins += 1
        throttled = self._failed_logins - FREE_ATTEMPTS
        if throttled > 0:
            wait_s = min(MAX_LOGIN_WAIT_S, LOGIN_BACKOFF_S * 2.0 ** (throttled - 1))
            self._next_login_s = now_s + wait_s
            _log.warning(
                "a session tried %d wrong operator tokens: its next attempt waits "
                "%.0f s",
                self._failed_logins,
                wait_s,
            )

    def expire(self) -> bool:
        """Log out a login older than its time to live; True if it did."""
        if not self.logged_in:
            return False
        if self._clock() - self._logged_in_at_s < self._session_ttl_s:
            return False
        hours = self._session_ttl_s / 3600.0
        self.log_out(f"the session expired after {hours:g} h: log in again")
        return True

    def log_out(self, reason: str = "") -> None:
        with self._lock:
            was_in = self._token is not None
            self._token = None
        self._set_enabled(False)
        self._cancel_emergency()
        self._cancel_kill()
        self.token.visible = True
        self.login.visible = True
        self.logout.visible = False
        self.login_status.content = (
            f"**Logged out**{': ' + markdown_escape(reason) if reason else '.'} "
            "Viewing only."
        )
        if was_in and self._on_logout is not None:
            self._on_logout(self)

    def _set_enabled(self, enabled: bool) -> None:
        for handle in self.controls.all():
            handle.disabled = not enabled
        if self._form is not None:
            self._form.set_disabled(not enabled)

    def _authorised(self) -> str | None:
        """The token, or None with the refusal shown."""
        token = self._token
        if token is None:
            self.show("**Refused**: log in first")
        return token

    def _done(self, result: ApiResult) -> ApiResult:
        self.show_result(result)
        if result.status_code == 401:
            self.log_out("the API no longer takes this token")
        return result

    # Status ------------------------------------------------------------------

    def show(self, markdown: str) -> None:
        if self.status.content != markdown:
            self.status.content = markdown

    def show_result(self, result: ApiResult) -> None:
        mark = "**OK**" if result.ok else "**Error**"
        self.show(f"{mark} {markdown_escape(result.message)}")

    # Scenario and parameters ---------------------------------------------------

    def _apply_catalog(self) -> None:
        """Offer the catalog's scenarios; rebuild the form if they changed."""
        version = self._catalog.version
        if version == self._catalog_version:
            return
        self._catalog_version = version
        names = self._catalog.names()
        if names:
            self.controls.scenario.options = names
        self._build_form()

    def _scenario_chosen(self) -> None:
        self._build_form()

    def _build_form(self) -> None:
        # the render loop (a new catalog) and a callback (a new choice) may race
        with self._form_lock:
            if self._form is not None:
                self._form.remove()
                self._form = None
            scenario = self._catalog.get(self.controls.scenario.value)
            if scenario is None:
                return
            with self._params_folder:
                self._form = ParameterForm(
                    self.client.gui,
                    field_specs(scenario.parameters),
                    self._parameter_changed,
                    lambda reason: self.show(f"**Refused**: {markdown_escape(reason)}"),
                    disabled=not self.logged_in,
                )

    def _parameter_changed(self, spec: FieldSpec, value: ParameterValue) -> None:
        token = self._authorised()
        if token is None:
            return
        mission = self._fleet.snapshot().mission
        if (
            mission is None
            or mission.message.scenario != self.controls.scenario.value
            or mission.message.phase not in ACTIVE_PHASES
        ):
            self.show(f"{markdown_escape(spec.label)} = {value}: applies at start")
            return
        self._done(self._api.update_mission({spec.name: value}, token=token))

    # Mission -------------------------------------------------------------------

    def start_mission(self) -> ApiResult | None:
        token = self._authorised()
        if token is None:
            return None
        name = self.controls.scenario.value
        try:
            parameters = self._form.values() if self._form is not None else {}
        except ValueError as exc:
            self.show(f"**Refused**: {markdown_escape(str(exc))}")
            return None
        return self._done(
            self._api.start_mission(
                name, parameters, self._mission_vehicles(name), token=token
            )
        )

    def _mission_vehicles(self, name: str) -> list[str] | None:
        """The live vehicles a scenario of at most N vehicles flies (the first N
        by id); None (all live vehicles) otherwise."""
        scenario = self._catalog.get(name)
        if scenario is None or scenario.max_vehicles is None:
            return None
        snapshot = self._fleet.snapshot()
        live = [v for v in snapshot.vehicles if snapshot.age_s(v) <= LIVE_AFTER_S]
        if len(live) <= scenario.max_vehicles:
            return None
        return live[: scenario.max_vehicles]

    def stop_mission(self) -> ApiResult | None:
        token = self._authorised()
        if token is None:
            return None
        return self._done(self._api.stop_mission(token=token))

    def _ask_emergency(self) -> None:
        if self._authorised() is None:
            return
        self.controls.emergency.visible = False
        self.confirm_emergency.visible = True
        self.cancel_emergency.visible = True
        self.show("**Confirm** the emergency: every vehicle lands where it is")

    def _cancel_emergency(self) -> None:
        self.confirm_emergency.visible = False
        self.cancel_emergency.visible = False
        self.controls.emergency.visible = True

    def emergency(self) -> ApiResult | None:
        self._cancel_emergency()
        token = self._authorised()
        if token is None:
            return None
        return self._done(self._api.land_all(token=token))

    # Vehicles ------------------------------------------------------------------

    def _vehicle_action(self, kind: CommandKind) -> Callable[[], object]:
        def action() -> ApiResult | None:
            return self.command_vehicle(kind)

        return action

    def command_vehicle(self, kind: CommandKind) -> ApiResult | None:
        token = self._authorised()
        if token is None:
            return None
        vehicle_id = self.controls.vehicle.value
        if vehicle_id not in self._vehicle_ids:
            self.show("**Refused**: choose a vehicle first")
            return None
        return self._done(self._api.vehicle_command(vehicle_id, kind, token=token))

    def _ask_kill(self) -> None:
        if self._authorised() is None:
            return
        if self.controls.kill is not None:
            self.controls.kill.visible = False
        set_value(self.kill_typed, "")
        self.kill_typed.visible = True
        self.confirm_kill.visible = True
        self.cancel_kill.visible = True
        self.show(
            f"**Confirm** killing {markdown_escape(self.controls.vehicle.value)}'s "
            "motors (it falls): type its id, then confirm"
        )

    def _cancel_kill(self) -> None:
        self.kill_typed.visible = False
        set_value(self.kill_typed, "")
        self.confirm_kill.visible = False
        self.cancel_kill.visible = False
        if self.controls.kill is not None:
            self.controls.kill.visible = True

    def kill_vehicle(self) -> ApiResult | None:
        """KILL the chosen vehicle once its id was typed; otherwise nothing is sent
        and the confirmation stays open."""
        chosen = self.controls.vehicle.value
        typed = self.kill_typed.value.strip()
        if typed != chosen:
            self.show(
                f"**Not sent**: type {markdown_escape(chosen)} to kill its motors"
                + (f" (typed {markdown_escape(typed)})" if typed else "")
            )
            return None
        self._cancel_kill()
        return self.command_vehicle(CommandKind.KILL)

    # Refresh and camera --------------------------------------------------------

    def refresh(self, snapshot: FleetSnapshot) -> None:
        """Vehicle choices, scenarios and the camera, from a fresh snapshot."""
        self.expire()
        self._apply_catalog()
        if not self._shown_mission:
            self._show_mission(snapshot)
        ids = list(snapshot.vehicles)
        if ids != self._vehicle_ids:
            self._vehicle_ids = ids
            vehicle = self.controls.vehicle
            chosen = vehicle.value
            vehicle.options = ids or ["–"]
            if chosen in ids:
                set_value(vehicle, chosen)
            follow = self.follow.value
            self.follow.options = [NO_FOLLOW, *ids]
            set_value(self.follow, follow if follow in ids else NO_FOLLOW)
        if self.follow.value != NO_FOLLOW:
            self.apply_camera("follow", snapshot)
        elif self.auto_frame.value:
            self.apply_camera("auto", snapshot)

    def _show_mission(self, snapshot: FleetSnapshot) -> None:
        """Once, when the browser arrives: the flying mission's scenario and
        values in the form, so that the page shows what flies."""
        mission = snapshot.mission
        if mission is None or not self._catalog.names():
            return
        self._shown_mission = True
        state = mission.message
        if (
            state.phase not in ACTIVE_PHASES
            or state.scenario not in self._catalog.names()
        ):
            return
        if self.controls.scenario.value != state.scenario:
            set_value(self.controls.scenario, state.scenario)
            self._build_form()
        with self._form_lock:
            if self._form is not None:
                self._form.set_values(state.parameters)

    def apply_camera(self, preset: str, snapshot: FleetSnapshot | None = None) -> None:
        """Point this browser's camera: ``fit``, ``top``, ``follow`` or ``auto``
        (fit, when the swarm moved out of the last fit)."""
        camera = self.client.camera
        if camera.update_timestamp == 0.0:
            return  # the browser has not reported its camera yet
        snapshot = snapshot or self._fleet.snapshot()
        fov, aspect = float(camera.fov), float(camera.aspect)
        points = points_of_interest(snapshot)
        if preset == "follow":
            view = snapshot.vehicles.get(self.follow.value)
            if view is None:
                return
            pose = follow_view(view.state.position_m)
        elif preset == "top":
            set_value(self.auto_frame, False)
            pose = top_view(points, fov, aspect)
        else:
            pose = fit_view(points, fov, aspect)
            if preset == "auto" and not moved_enough(self._camera_pose, pose):
                return
        self._camera_pose = pose
        with self.client.atomic():
            # the position setter moves look_at along with it: position first
            camera.position = pose.position_m
            camera.look_at = pose.look_at_m


def _is_button(event: Any) -> bool:
    return isinstance(getattr(event, "target", None), viser.GuiButtonHandle)
