"""The operator page: shared views, one session per browser, the render loop.

``build_ui(server, fleet_view, api_client, ...)`` returns an ``OperatorUi`` that
gives every browser that connects its own ``OperatorSession`` (login, controls,
camera) and shows the swarm through ``Viewer`` s: the 3D scene and the read-only
panels. With read-only viewing allowed (the default) one viewer on the server's
scene and GUI serves every browser; with ``view_requires_login`` each browser
gets its own viewer once its token is accepted, and sees nothing before.

``RenderLoop`` redraws viewers and sessions from fleet-view snapshots at 10-20 Hz
inside one ``server.atomic()`` block, so a frame's updates go out as one batch.
Nothing here publishes on Zenoh: the sessions act through the REST API.
"""

import logging
import math
import threading
import time
from dataclasses import dataclass, field

import viser

from web.api_client import ApiClient
from web.camera import CameraPose, fit_view, moved_enough, points_of_interest
from web.events import EventLog
from web.fleet_view import FleetSnapshot, FleetView
from web.panels import Panels, PlotHistory
from web.scene import FleetScene
from web.session import SESSION_TTL_S, OperatorSession, ScenarioCatalog

_log = logging.getLogger(__name__)


class Viewer:
    """The scene and the read-only panels on one (scene, GUI) pair."""

    def __init__(
        self,
        scene: viser.SceneApi,
        gui: viser.GuiApi,
        events: EventLog,
        history: PlotHistory,
    ) -> None:
        # plans and trails at 5 Hz (a trail grows a point every 0.2 s), the
        # vehicles at the render rate
        self.scene = FleetScene(scene, plan_period_s=0.2, trail_period_s=0.2)
        # the texts once a second, like the plots: at 100 vehicles, redrawing
        # the vehicle table 4 times a second cost a software-rendered page
        # about a quarter of its frame time
        self.panels = Panels(gui, events, history, text_period_s=1.0)

    def refresh(self, snapshot: FleetSnapshot) -> None:
        self.scene.render(snapshot)
        self.panels.refresh(snapshot)


@dataclass
class OperatorUi:
    """What ``build_ui`` made: shared state, the sessions and their viewers."""

    server: viser.ViserServer
    fleet_view: FleetView
    api_client: ApiClient
    catalog: ScenarioCatalog
    events: EventLog
    history: PlotHistory
    view_requires_login: bool
    shared: Viewer | None
    session_ttl_s: float = SESSION_TTL_S
    sessions: dict[int, OperatorSession] = field(default_factory=dict)
    viewers: dict[int, Viewer] = field(default_factory=dict)
    initial_pose: CameraPose | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def connect(self, client: viser.ClientHandle) -> None:
        """A browser arrived: its session (and, once logged in, its viewer)."""
        session = OperatorSession(
            client,
            self.api_client,
            self.fleet_view,
            self.catalog,
            on_login=self._logged_in,
            on_logout=self._logged_out,
            session_ttl_s=self.session_ttl_s,
        )
        if self.view_requires_login:
            session.show("_This page shows the swarm after login._")
        with self.lock:
            self.sessions[client.client_id] = session

    def disconnect(self, client: viser.ClientHandle) -> None:
        """A browser left: forget its session, its token with it."""
        with self.lock:
            self.sessions.pop(client.client_id, None)
            self.viewers.pop(client.client_id, None)

    def _logged_in(self, session: OperatorSession) -> None:
        if not self.view_requires_login:
            return
        session.show("_Logged in: the swarm is shown._")
        viewer = Viewer(
            session.client.scene, session.client.gui, self.events, self.history
        )
        with self.lock:
            self.viewers[session.client.client_id] = viewer

    def _logged_out(self, session: OperatorSession) -> None:
        if not self.view_requires_login:
            return
        with self.lock:
            viewer = self.viewers.pop(session.client.client_id, None)
        if viewer is not None:
            # the browser must reload to lose what it was shown
            session.show("_Logged out: reload the page to clear the view._")

    def refresh(self, snapshot: FleetSnapshot) -> None:
        """Redraw every viewer and session from ``snapshot``."""
        if snapshot.stats is not None:
            self.history.add(
                snapshot.stats.message, snapshot.stats.version, time.time()
            )
        # a browser that connects next starts with whatever flies in view
        pose = fit_view(points_of_interest(snapshot))
        if moved_enough(self.initial_pose, pose):
            self.initial_pose = pose
            self.server.initial_camera.position = pose.position_m
            self.server.initial_camera.look_at = pose.look_at_m
        with self.lock:
            viewers = list(self.viewers.values())
            sessions = list(self.sessions.values())
        if self.shared is not None:
            self.shared.refresh(snapshot)
        for viewer in viewers:
            viewer.refresh(snapshot)
        for session in sessions:
            try:
                session.refresh(snapshot)
            except Exception:  # a browser that just left must not stop the others
                _log.debug("session refresh failed", exc_info=True)


def build_ui(
    server: viser.ViserServer,
    fleet_view: FleetView,
    api_client: ApiClient,
    view_requires_login: bool = False,
    events: EventLog | None = None,
    session_ttl_s: float = SESSION_TTL_S,
) -> OperatorUi:
    """Lay out the operator page on ``server``.

    Args:
        server: the Viser server.
        fleet_view: what the page shows; read, never written, here.
        api_client: the API, without a credential: each session brings its own.
        view_requires_login: show the swarm only to browsers that logged in.
        events: the event log the panels show (an ``EventFeed`` fills it).
        session_ttl_s: how long an operator's login lasts [s].

    Returns:
        The UI, whose ``refresh`` the render loop calls.
    """
    server.gui.configure_theme(control_layout="fixed", control_width="large")
    server.scene.set_up_direction("+z")
    events = events or EventLog()
    history = PlotHistory()
    shared = (
        None
        if view_requires_login
        else Viewer(server.scene, server.gui, events, history)
    )
    ui = OperatorUi(
        server=server,
        fleet_view=fleet_view,
        api_client=api_client,
        catalog=ScenarioCatalog(),
        events=events,
        history=history,
        view_requires_login=view_requires_login,
        shared=shared,
        session_ttl_s=session_ttl_s,
    )
    server.on_client_connect(ui.connect)
    server.on_client_disconnect(ui.disconnect)
    return ui


class ScenarioLoader(threading.Thread):
    """Asks the API for its scenarios until it answers, off the page's threads.

    Where the API's reads need a token, it gives up and the first session to
    log in loads them with its own.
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
            listed = self._ui.api_client.scenario_list()
            if listed:
                self._ui.catalog.set(listed)
                _log.info("scenarios from the API: %s", [s.name for s in listed])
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
