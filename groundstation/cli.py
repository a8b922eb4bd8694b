"""The ``groundstation`` command line: router, serve, demo, bench."""

import argparse
import contextlib
import logging
import os
import secrets
import signal
import sys
import threading
from pathlib import Path


def _configure_threads() -> None:
    # numba's OpenMP layer busy-waits by default and steals the cores that Zenoh,
    # the API and the UI need (DESIGN §5); passive waiting costs nothing idle.
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")


def _add_zenoh_args(parser: argparse.ArgumentParser, mode: bool = True) -> None:
    parser.add_argument("--namespace", default="swarm", help="swarm namespace")
    if mode:
        parser.add_argument("--mode", choices=["peer", "client"], default="peer")
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="LOCATOR",
        help="e.g. tcp/127.0.0.1:7447",
    )
    parser.add_argument("--listen", action="append", default=[], metavar="LOCATOR")
    parser.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        help="a Zenoh JSON5 config file, loaded first",
    )


def _wgs84(text: str) -> object:
    from groundstation.demo_sitl import Wgs84Point

    try:
        return Wgs84Point.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groundstation",
        description="Path-integral ground station for quadrotor swarms.",
    )
    parser.add_argument("--log-level", default="INFO")
    sub = parser.add_subparsers(dest="command", required=True)

    router = sub.add_parser("router", help="run a Zenoh router in this process")
    router.add_argument("--listen", action="append", default=[], metavar="LOCATOR")
    router.add_argument("--zenoh-config", type=Path, default=None)

    serve = sub.add_parser("serve", help="planner service and REST API")
    _add_zenoh_args(serve)
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--planner-mode", choices=["exact", "swarm"], default="exact")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument(
        "--api-token",
        default=os.environ.get("GS_API_TOKEN"),
        help="bearer token (default: $GS_API_TOKEN, else generated)",
    )

    demo = sub.add_parser("demo", help="the whole system on this machine")
    demo.add_argument("--vehicles", type=int, default=10)
    demo.add_argument("--scenario", default="holding")
    demo.add_argument(
        "--duration",
        type=float,
        default=None,
        help="seconds of running mission, then land (default: Ctrl-C)",
    )
    demo.add_argument("--headless", action="store_true", help="no web UI")
    demo.add_argument("--report", type=Path, default=None, help="JSON report file")
    demo.add_argument("--namespace", default="swarm")
    demo.add_argument("--router-port", type=int, default=7447)
    demo.add_argument("--api-port", type=int, default=8000)
    demo.add_argument("--web-port", type=int, default=8080)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument(
        "--swarm-process",
        action="store_true",
        help="run all simulated agents in one process",
    )
    demo.add_argument("--log-dir", type=Path, default=None)
    demo.add_argument(
        "--mode",
        dest="planner_mode",
        choices=["exact", "swarm"],
        default="exact",
        help="planner mode: exact (Algorithm 1) or swarm (large M)",
    )
    demo.add_argument(
        "--sim-world",
        choices=["realistic", "ideal"],
        default="realistic",
        help="the simulated vehicles' world: wind, noisy sensors, battery "
        "(realistic, default) or the bare model with perfect sensors (ideal)",
    )

    demo.add_argument(
        "--backend",
        choices=["sim", "sitl"],
        default="sim",
        help="sim: agents simulate their vehicles (default); sitl: 'simulator sitl' "
        "serves ArduCopter-like autopilots and each agent flies one over MAVLink",
    )
    demo.add_argument(
        "--mavlink-control",
        choices=["attitude", "velocity"],
        default="attitude",
        help="--backend sitl: the agents' PID as attitude targets (default) or "
        "ArduCopter's GUIDED velocity loop",
    )
    demo.add_argument(
        "--origin",
        type=_wgs84,
        default=None,
        metavar="LAT,LON,ALT",
        help="the mission's WGS84 origin for --backend sitl (default ArduPilot "
        "SITL's home, CMAC)",
    )
    demo.add_argument(
        "--sitl-base-port",
        type=int,
        default=5760,
        help="TCP port of the SITL's vehicle 0; vehicle i on + 10 i (5760)",
    )

    bench = sub.add_parser("bench", help="benchmarks")
    bench.add_argument("what", choices=["planner", "flight", "scenarios"])
    bench.add_argument("rest", nargs=argparse.REMAINDER)
    return parser


def _run_router(args: argparse.Namespace) -> int:
    from groundstation.bus import open_router
    from groundstation.protocol.transport import ZenohEndpoints

    listen = tuple(args.listen) or ("tcp/127.0.0.1:7447",)
    session = open_router(
        ZenohEndpoints(mode="router", listen=listen, config_file=args.zenoh_config)
    )
    print(f"zenoh router listening on {', '.join(listen)}", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with contextlib.suppress(KeyboardInterrupt):
        stop.wait()
    session.close()
    return 0


def _run_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from groundstation.api.app import create_app
    from groundstation.service import GroundstationService
    from groundstation.settings import GroundstationSettings

    token = args.api_token or secrets.token_urlsafe(16)
    settings = GroundstationSettings(
        namespace=args.namespace,
        mode=args.mode,
        connect=args.connect,
        listen=args.listen,
        zenoh_config=args.zenoh_config,
        api_host=args.host,
        api_port=args.port,
        api_token=token,
        planner_mode=args.planner_mode,
    )
    service = GroundstationService(settings)
    service.start()
    if not args.api_token:
        print(f"API token (generated): {token}", flush=True)
    print(f"REST API on http://{args.host}:{args.port} (OpenAPI at /docs)", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))
    try:
        uvicorn.run(
            create_app(service, token),
            host=args.host,
            port=args.port,
            log_level="warning",
        )
    except KeyboardInterrupt:
        pass
    finally:
        service.close()
    return 0


def _run_demo(args: argparse.Namespace) -> int:
    from groundstation.demo import DemoOptions, run_demo
    from groundstation.demo_sitl import DEFAULT_ORIGIN
    from groundstation.mission.scenarios import get_scenario

    if args.vehicles < 1:
        print("--vehicles must be at least 1", file=sys.stderr)
        return 2
    if args.origin is not None and args.backend != "sitl":
        print("groundstation demo: --origin needs --backend sitl", file=sys.stderr)
        return 2
    try:
        get_scenario(args.scenario).check_vehicle_count(args.vehicles)
        opts = DemoOptions(
            vehicles=args.vehicles,
            scenario=args.scenario,
            duration_s=args.duration,
            headless=args.headless,
            report=args.report,
            namespace=args.namespace,
            router_port=args.router_port,
            api_port=args.api_port,
            web_port=args.web_port,
            seed=args.seed,
            swarm_process=args.swarm_process,
            log_dir=args.log_dir,
            sim_world=args.sim_world,
            planner_mode=args.planner_mode,
            backend=args.backend,
            origin=args.origin or DEFAULT_ORIGIN,
            sitl_base_port=args.sitl_base_port,
            mavlink_control=args.mavlink_control,
        )
    except (KeyError, ValueError) as exc:
        print(f"groundstation demo: {exc.args[0]}", file=sys.stderr)
        return 2
    return run_demo(opts)


def _run_bench(args: argparse.Namespace) -> int:
    import importlib

    module = {
        "planner": "groundstation.planner.bench",
        "flight": "groundstation.benchmarks.flight_bench",
        "scenarios": "groundstation.benchmarks.scenarios_bench",
    }[args.what]
    bench = importlib.import_module(module)
    return int(bench.main(args.rest) or 0)


def main(argv: list[str] | None = None) -> int:
    _configure_threads()
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=args.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    handlers = {
        "router": _run_router,
        "serve": _run_serve,
        "demo": _run_demo,
        "bench": _run_bench,
    }
    return handlers[args.command](args)
