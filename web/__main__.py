"""``python -m web``: serve the operator page for one swarm namespace.

Opens the Zenoh session (subscribers only), the Viser server and the API client,
draws the page at ``--render-rate`` and runs until SIGINT or SIGTERM, then closes
everything in reverse order.
"""

import argparse
import logging
import signal
import threading
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

from web.settings import WebSettings

_log = logging.getLogger("web")


def parse_args(argv: Sequence[str] | None = None) -> WebSettings:
    """Flags over ``WEB_*`` environment variables over defaults."""
    defaults = WebSettings()
    parser = argparse.ArgumentParser(
        prog="python -m web",
        description="Operator UI: the swarm live in 3D, mission start and stop.",
    )
    parser.add_argument("--host", default=defaults.host, help="address to bind")
    parser.add_argument("--port", type=int, default=defaults.port, help="page port")
    parser.add_argument(
        "--api", default=defaults.api_url, help="ground station REST API root"
    )
    parser.add_argument(
        "--api-token", default=defaults.api_token, help="bearer token for the API"
    )
    parser.add_argument(
        "--namespace", default=defaults.namespace, help="swarm namespace"
    )
    parser.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="LOCATOR",
        help="Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    parser.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="LOCATOR",
        help="Zenoh endpoint to listen on (repeatable)",
    )
    parser.add_argument(
        "--mode", choices=["peer", "client"], default=defaults.mode, help="Zenoh mode"
    )
    parser.add_argument(
        "--zenoh-config",
        type=Path,
        default=defaults.zenoh_config,
        metavar="FILE",
        help="JSON5 Zenoh config loaded before the flags above",
    )
    parser.add_argument(
        "--render-rate",
        type=float,
        default=defaults.render_rate_hz,
        metavar="HZ",
        help="scene refresh rate",
    )
    parser.add_argument("--log-level", default="INFO", help="logging level")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=args.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    return defaults.model_copy(
        update={
            "host": args.host,
            "port": args.port,
            "api_url": args.api,
            "api_token": args.api_token,
            "namespace": args.namespace,
            "connect": args.connect if args.connect is not None else defaults.connect,
            "listen": args.listen if args.listen is not None else defaults.listen,
            "mode": args.mode,
            "zenoh_config": args.zenoh_config,
            "render_rate_hz": args.render_rate,
        }
    )


def run(settings: WebSettings, stop: threading.Event) -> None:
    """Serve the page until ``stop`` is set."""
    # Imported here, not at the top, so that the signal handlers are in place
    # before the second or so that Viser and Zenoh take to load.
    import viser

    from groundstation.protocol import Keys
    from web.api_client import ApiClient
    from web.app import RenderLoop, ScenarioLoader, build_ui
    from web.bus import WebBus
    from web.fleet_view import FleetView

    keys = Keys(settings.namespace)
    fleet_view = FleetView(
        trail_length=settings.trail_length, trail_period_s=settings.trail_period_s
    )
    bus = WebBus(settings.endpoints(), keys, fleet_view)
    api_client = ApiClient(settings.api_url, token=settings.api_token)
    server = viser.ViserServer(
        host=settings.host, port=settings.port, label=f"{keys.root} ground station"
    )
    try:
        ui = build_ui(server, fleet_view, api_client)
        bus.open()
        loops = [
            RenderLoop(
                ui,
                stop,
                rate_hz=settings.render_rate_hz,
                vehicle_timeout_s=settings.vehicle_timeout_s,
            ),
            ScenarioLoader(ui, stop),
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
    run(parse_args(argv), stop)


if __name__ == "__main__":
    main()
