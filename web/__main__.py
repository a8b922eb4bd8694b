"""``python -m web``: serve the operator page for one swarm namespace.

Opens the Zenoh session (subscribers only), the Viser server, the API client and
the API's event stream, draws the page at ``--render-rate`` and runs until SIGINT
or SIGTERM, then closes everything in reverse order. The process holds no API
token: each browser's operator logs in with theirs.
"""

import argparse
import logging
import os
import signal
import threading
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

from pydantic import ValidationError
from pydantic_settings import SettingsError

from groundstation.protocol.settings import add_zenoh_arguments, given_flags
from web.settings import WebSettings

_log = logging.getLogger("web")


def parse_args(argv: Sequence[str] | None = None) -> WebSettings:
    """Flags (those given) over ``WEB_*`` environment variables over defaults."""
    parser = argparse.ArgumentParser(
        prog="python -m web",
        description="Operator UI: the swarm live in 3D; each browser logs in to act.",
        argument_default=argparse.SUPPRESS,
    )
    parser.add_argument(
        "--host", metavar="HOST", help="address to bind (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=int, metavar="PORT", help="page port (default 8080)"
    )
    parser.add_argument(
        "--api",
        dest="api_url",
        metavar="URL",
        help="ground station REST API root (default http://127.0.0.1:8000)",
    )
    parser.add_argument(
        "--api-ca",
        dest="api_ca_file",
        type=Path,
        metavar="PEM",
        help="for an https API, the CA its certificate is checked against "
        "(a deployment's ca.pem; default: the system's)",
    )
    parser.add_argument(
        "--view-requires-login",
        dest="view_requires_login",
        action="store_const",
        const=True,
        help="show the swarm only after login (default: read-only viewing for all)",
    )
    parser.add_argument(
        "--session-ttl",
        dest="session_ttl_s",
        type=float,
        metavar="S",
        help="how long an operator's login lasts, in seconds (default 28800: 8 h)",
    )
    add_zenoh_arguments(parser)
    parser.add_argument(
        "--render-rate",
        dest="render_rate_hz",
        type=float,
        metavar="HZ",
        help="scene refresh rate (default 15)",
    )
    parser.add_argument(
        "--nice",
        type=int,
        metavar="N",
        help="lower the UI server's CPU priority by N at start (default 10; 0 keeps "
        "it), so that it yields to a planner on the same host",
    )
    parser.add_argument("--log-level", default="INFO", help="logging level")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=args.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    try:
        return WebSettings(**given_flags(args, WebSettings))
    except (ValidationError, SettingsError) as exc:
        parser.exit(2, f"python -m web: invalid settings:\n{exc}\n")


def run(settings: WebSettings, stop: threading.Event) -> None:
    """Serve the page until ``stop`` is set."""
    # Imported here, not at the top, so that the signal handlers are in place
    # before the second or so that Viser and Zenoh take to load.
    import viser

    from web.api_client import ApiClient
    from web.app import RenderLoop, ScenarioLoader, build_ui
    from web.bus import WebBus
    from web.events import EventFeed, EventLog
    from web.fleet_view import FleetView

    keys = settings.keys()
    fleet_view = FleetView(
        trail_length=settings.trail_length, trail_period_s=settings.trail_period_s
    )
    bus = WebBus(settings.endpoints(), keys, fleet_view)
    api_client = ApiClient(settings.api_url, ca_file=settings.api_ca_file)
    events = EventLog()
    server = viser.ViserServer(
        host=settings.host, port=settings.port, label=f"{keys.root} ground station"
    )
    try:
        ui = build_ui(
            server,
            fleet_view,
            api_client,
            view_requires_login=settings.view_requires_login,
            events=events,
            session_ttl_s=settings.session_ttl_s,
        )
        bus.open()
        loops = [
            RenderLoop(
                ui,
                stop,
                rate_hz=settings.render_rate_hz,
                vehicle_timeout_s=settings.vehicle_timeout_s,
            ),
            ScenarioLoader(ui, stop),
            EventFeed(settings.api_url, events, stop, ca_file=settings.api_ca_file),
        ]
        for loop in loops:
            loop.start()
        _log.info(
            "operator UI at http://%s:%d/ (swarm %s, API %s)",
            settings.host,
            server.get_port(),
            keys.root,
            settings.api_url,
        )
        stop.wait()
        for loop in loops:
            loop.join(timeout=2.0)
    finally:
        bus.close()
        server.stop()
        api_client.close()
        _log.info("operator UI stopped")


def main(argv: Sequence[str] | None = None) -> None:
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        _log.info("%s: stopping", signal.Signals(signum).name)
        stop.set()

    # First, so that a stop asked for during start-up is not lost.
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    settings = parse_args(argv)
    yield_cpu(settings.nice)
    run(settings, stop)


def yield_cpu(nice: int) -> None:
    """Lower this process's CPU priority by ``nice``, before any thread starts
    (Viser's, Zenoh's and the render loop inherit it)."""
    if nice > 0:
        _log.info("CPU priority lowered to nice %d", os.nice(nice))


if __name__ == "__main__":
    main()
