"""The ``groundstation`` command line: router, serve, demo, replay, bench, compile,
deploy, reproduce."""

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from groundstation.protocol.transport import ZenohEndpoints
    from groundstation.settings import GroundstationSettings


def _configure_threads() -> None:
    # numba's OpenMP layer busy-waits by default and steals the cores that Zenoh,
    # the API and the UI need (docs/architecture.md, "Planner"); passive waiting
    # costs nothing idle.
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")


_ROUTER_LISTEN = "tcp/127.0.0.1:7447"
"""Where ``groundstation router`` listens given neither --listen nor a file."""


def _add_zenoh_args(
    parser: argparse.ArgumentParser, fields: tuple[str, ...] | None = None
) -> None:
    from groundstation.protocol.settings import ZENOH_FLAGS, add_zenoh_arguments

    add_zenoh_arguments(parser, ZENOH_FLAGS if fields is None else fields)


def _wgs84(text: str) -> object:
    from groundstation.demo_sitl import Wgs84Point

    try:
        return Wgs84Point.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


class _SecretOnCommandLine(argparse.Action):
    """A secret given as a flag's value is refused: ``ps`` and the shell's history
    would show it. The error names where it goes instead."""

    def __init__(
        self, option_strings: list[str], dest: str, instead: str, **_: object
    ) -> None:
        super().__init__(
            option_strings,
            dest,
            nargs=1,
            default=argparse.SUPPRESS,
            help=argparse.SUPPRESS,
        )
        self.instead = instead

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        parser.error(
            f"{self.option_strings[0]} would put the secret on the command line "
            f"(ps shows it): {self.instead}"
        )


class _VersionAction(argparse.Action):
    """``--version``: computed when asked (argparse's own takes a fixed string)."""

    def __init__(self, option_strings: list[str], dest: str, help: str) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help
        )

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        from groundstation.provenance import version_line

        print(version_line())
        parser.exit()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groundstation",
        description="Path-integral ground station for quadrotor swarms.",
    )
    parser.add_argument("--log-level", default="INFO")
    parser.add_argument(
        "--version",
        action=_VersionAction,
        help="the package's version and the uv.lock it was installed from",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    router = sub.add_parser(
        "router",
        help="run a Zenoh router in this process",
        description="A Zenoh router; without --listen it listens where the "
        f"--zenoh-config file says, else on {_ROUTER_LISTEN}.",
    )
    _add_zenoh_args(router, ("listen", "zenoh_config"))

    serve = sub.add_parser(
        "serve",
        help="planner service and REST API",
        description="Flags override the GS_* environment variables when given.",
        argument_default=argparse.SUPPRESS,
    )
    _add_zenoh_args(serve)
    serve.add_argument(
        "--host", dest="api_host", metavar="HOST", help="API address (127.0.0.1)"
    )
    serve.add_argument(
        "--planner-mode", choices=["exact", "swarm"], help="planner mode (exact)"
    )
    serve.add_argument(
        "--port", dest="api_port", type=int, metavar="PORT", help="API port (8000)"
    )
    serve.add_argument(
        "--api-token",
        action=_SecretOnCommandLine,
        instead="set GS_API_TOKEN, or keep it in a file (--api-token-file)",
    )
    serve.add_argument(
        "--api-tls-cert",
        dest="api_tls_cert_file",
        type=Path,
        metavar="PEM",
        help="serve the API over HTTPS with this certificate, with --api-tls-key "
        "($GS_API_TLS_CERT_FILE; deploy init --tls writes api.pem)",
    )
    serve.add_argument(
        "--api-tls-key",
        dest="api_tls_key_file",
        type=Path,
        metavar="PEM",
        help="the certificate's private key ($GS_API_TLS_KEY_FILE; api.key)",
    )
    serve.add_argument(
        "--api-token-file",
        type=Path,
        metavar="FILE",
        help="the bearer token's file: read it, or write a generated one (mode "
        "0600) that a restart reads again ($GS_API_TOKEN_FILE; default: "
        "$GS_API_TOKEN, else $XDG_STATE_HOME/pi-swarm/api-token)",
    )

    serve.add_argument(
        "--planner-shards",
        action="store_true",
        help="plan in the planner-shard processes found on the network, and "
        "here only while there is none ($GS_PLANNER_SHARDS)",
    )

    shard = sub.add_parser(
        "planner-shard",
        help="one planner shard: plans the vehicles the leader assigns it",
        description="Plans its part of the swarm at each tick of the ground "
        "station that leads (serve --planner-shards), against the other shards' "
        "plans. Flags override the SHARD_* environment variables when given.",
        argument_default=argparse.SUPPRESS,
    )
    shard.add_argument(
        "--shard",
        required=True,
        metavar="NAME",
        help="this shard's name: 1-64 letters, digits, '-' or '_'",
    )
    _add_zenoh_args(shard)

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
        "--recordings-dir",
        type=Path,
        default=None,
        help="where the mission's MCAP recording goes (default $GS_RECORDINGS_DIR, "
        "else ~/.local/state/pi-swarm/missions)",
    )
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
        choices=["sim", "sitl", "arducopter"],
        default="sim",
        help="sim: agents simulate their vehicles (default); sitl: 'simulator sitl' "
        "serves ArduCopter-like autopilots and each agent flies one over MAVLink; "
        "arducopter: as sitl, on ArduPilot's Copter SITL binary (--arducopter), "
        "one process per vehicle",
    )
    demo.add_argument(
        "--arducopter",
        type=Path,
        default=None,
        metavar="PATH",
        help="--backend arducopter: the ArduCopter SITL binary, copter.parm beside "
        "it (default $PI_SWARM_ARDUCOPTER)",
    )
    demo.add_argument(
        "--mavlink-control",
        choices=["attitude", "velocity"],
        default="attitude",
        help="--backend sitl or arducopter: the agents' PID as attitude targets "
        "(default) or ArduCopter's GUIDED velocity loop",
    )
    demo.add_argument(
        "--origin",
        type=_wgs84,
        default=None,
        metavar="LAT,LON,ALT",
        help="the mission's WGS84 origin for --backend sitl or arducopter (default "
        "ArduPilot SITL's home, CMAC)",
    )
    demo.add_argument(
        "--sitl-base-port",
        type=int,
        default=5760,
        help="TCP port of the SITL's vehicle 0; vehicle i on + 10 i (5760); for "
        "--backend arducopter, 5760 + 10 I names the first SITL instance I",
    )

    replay = sub.add_parser(
        "replay",
        help="put a mission recording (MCAP) on Zenoh again, at its pace",
        description="Republish a mission's recorded wire messages so the web UI "
        "shows the flight again. Refuses a namespace with live agents or a planner "
        "(replayed setpoints would reach them) unless --allow-live.",
    )
    replay.add_argument("file", type=Path, help="the .mcap recording")
    replay.add_argument(
        "--speed", type=float, default=1.0, help="pace multiplier (default 1)"
    )
    replay.add_argument(
        "--allow-live",
        action="store_true",
        help="replay even where agents or a planner are alive",
    )
    _add_zenoh_args(replay)

    sub.add_parser(
        "compile",
        help="compile the planner's kernels into numba's cache",
        description="Compile (or check in numba's on-disk cache) the planner "
        "kernels of every scenario in both planner modes, so that the first "
        "`serve` or `demo` after an install or an edit does not spend a minute "
        "compiling. `make test` runs it; the simulator has `simulator compile`.",
    )

    bench = sub.add_parser("bench", help="benchmarks")
    bench.add_argument("what", choices=["planner", "flight", "scenarios", "soak", "ui"])
    bench.add_argument("rest", nargs=argparse.REMAINDER)

    reproduce = sub.add_parser(
        "reproduce",
        help="the paper's figures: PI against iLQG (docs/reproduction.md)",
        description="Run the paper's experiments (drunken: Figs 3 and 4; holding: "
        "Fig. 5a-d; catmouse: Fig. 7), write each one's numbers as JSON and its "
        "figures as PNG into --out, and print every claim with holds / does not "
        "hold. Progress goes to stderr. The figures need the reproduce extra "
        "(matplotlib).",
    )
    reproduce.add_argument(
        "experiment", choices=["drunken", "holding", "catmouse", "all"]
    )
    reproduce.add_argument("--out", type=Path, required=True, help="output folder")
    reproduce.add_argument(
        "--size",
        choices=["tiny", "full"],
        default="full",
        help="tiny: seconds each (the smoke test); full: the paper's sizes, "
        "reduced where noted in docs/reproduction.md (default)",
    )
    reproduce.add_argument("--seed", type=int, default=0, help="first seed")
    reproduce.add_argument(
        "--no-figures", action="store_true", help="JSON only (no matplotlib needed)"
    )

    deploy = sub.add_parser("deploy", help="a deployment's Zenoh configs and secrets")
    deploy_sub = deploy.add_subparsers(dest="deploy_command", required=True)
    from groundstation.deploy.init import add_init_arguments

    add_init_arguments(
        deploy_sub.add_parser(
            "init",
            help="write the router's access control and one credential per process",
            description="Write a router config (access control per process, "
            "default deny), one client config per process with its own "
            "credential, and the secrets, into DIR.",
        )
    )
    return parser


def _run_router(args: argparse.Namespace) -> int:
    from groundstation.bus import listen_endpoints, open_router
    from groundstation.protocol.zenoh_config import zenoh_config

    endpoints = _router_endpoints(args)
    session = open_router(endpoints)
    listening = listen_endpoints(zenoh_config(endpoints))
    print(f"zenoh router listening on {listening}", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with contextlib.suppress(KeyboardInterrupt):
        stop.wait()
    session.close()
    return 0


def _router_endpoints(args: argparse.Namespace) -> "ZenohEndpoints":
    """Router mode; --listen if given, else the config file's, else the default."""
    from groundstation.protocol.transport import ZenohEndpoints

    config_file: Path | None = getattr(args, "zenoh_config", None)
    listen = tuple(getattr(args, "listen", ()))
    if not listen and config_file is None:
        listen = (_ROUTER_LISTEN,)
    return ZenohEndpoints(mode="router", listen=listen, config_file=config_file)


def _serve_settings(args: argparse.Namespace) -> "GroundstationSettings":
    """The flags given over the ``GS_*`` variables over the defaults.

    Raises:
        pydantic.ValidationError: a value is invalid.
        pydantic_settings.SettingsError: a ``GS_*`` variable cannot be parsed.
    """
    from groundstation.protocol.settings import given_flags
    from groundstation.settings import GroundstationSettings

    return GroundstationSettings(**given_flags(args, GroundstationSettings))


def _run_serve(args: argparse.Namespace) -> int:
    from pydantic import ValidationError
    from pydantic_settings import SettingsError

    try:
        settings = _serve_settings(args)
    except (ValidationError, SettingsError) as exc:
        print(f"groundstation serve: invalid settings:\n{exc}", file=sys.stderr)
        return 2

    # After the settings: a mistake is reported before numba and FastAPI load.
    import uvicorn

    from groundstation.api.app import create_app

    try:
        token, origin = settings.resolved_token()
    except (OSError, ValueError) as exc:
        print(f"groundstation serve: API token: {exc}", file=sys.stderr)
        return 2
    settings = settings.model_copy(update={"api_token": token})
    print(f"API token {origin}", flush=True)  # where it is, never the token
    for path in (settings.api_tls_cert_file, settings.api_tls_key_file):
        if path is not None and not path.is_file():
            print(f"groundstation serve: no such file: {path}", file=sys.stderr)
            return 2
    print(
        f"REST API on {settings.api_scheme()}://{settings.api_host}:"
        f"{settings.api_port} (OpenAPI at /docs); warming up the planner ...",
        flush=True,
    )
    # uvicorn handles SIGINT and SIGTERM: the app's lifespan then lands any
    # active mission and closes the service
    uvicorn.run(
        create_app(settings),
        host=settings.api_host,
        port=settings.api_port,
        log_level="warning",
        ssl_certfile=settings.api_tls_cert_file,
        ssl_keyfile=settings.api_tls_key_file,
    )
    return 0


def _run_demo(args: argparse.Namespace) -> int:
    from groundstation.demo import DemoOptions, run_demo
    from groundstation.demo_arducopter import ArducopterBuild
    from groundstation.demo_sitl import DEFAULT_ORIGIN
    from groundstation.scenarios import get_scenario

    if args.vehicles < 1:
        print("--vehicles must be at least 1", file=sys.stderr)
        return 2
    if args.origin is not None and args.backend == "sim":
        print(
            "groundstation demo: --origin needs --backend sitl or arducopter",
            file=sys.stderr,
        )
        return 2
    if args.arducopter is not None and args.backend != "arducopter":
        print(
            "groundstation demo: --arducopter needs --backend arducopter",
            file=sys.stderr,
        )
        return 2
    try:
        build = (
            ArducopterBuild.find(args.arducopter)
            if args.backend == "arducopter"
            else None
        )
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
            recordings_dir=args.recordings_dir,
            sim_world=args.sim_world,
            planner_mode=args.planner_mode,
            backend=args.backend,
            arducopter=build,
            origin=args.origin or DEFAULT_ORIGIN,
            sitl_base_port=args.sitl_base_port,
            mavlink_control=args.mavlink_control,
        )
    except (KeyError, ValueError) as exc:
        print(f"groundstation demo: {exc.args[0]}", file=sys.stderr)
        return 2
    return run_demo(opts)


def _run_planner_shard(args: argparse.Namespace) -> int:
    from pydantic import ValidationError
    from pydantic_settings import SettingsError

    from groundstation.protocol import validate_vehicle_id
    from groundstation.protocol.settings import given_flags
    from groundstation.sharding.settings import ShardSettings

    try:
        validate_vehicle_id(args.shard)
    except ValueError:
        print(
            f"groundstation planner-shard: invalid shard name {args.shard!r}: use "
            "1-64 letters, digits, '-' or '_'",
            file=sys.stderr,
        )
        return 2
    try:
        settings = ShardSettings(**given_flags(args, ShardSettings))
    except ValueError as exc:  # pydantic's ValidationError is a ValueError
        what = exc if isinstance(exc, ValidationError) else exc.args[0]
        print(f"groundstation planner-shard: {what}", file=sys.stderr)
        return 2
    except SettingsError as exc:
        print(f"groundstation planner-shard: invalid settings: {exc}", file=sys.stderr)
        return 2
    from groundstation.sharding.service import run_shard

    return run_shard(args.shard, settings.endpoints(), settings.keys())


def _run_replay(args: argparse.Namespace) -> int:
    from groundstation.protocol.settings import ZenohSettings, given_flags
    from groundstation.recording.replay import run_replay

    zenoh = ZenohSettings(**given_flags(args, ZenohSettings))
    namespace = getattr(args, "namespace", None)
    return run_replay(
        args.file,
        zenoh.endpoints(),
        namespace=namespace,
        speed=args.speed,
        allow_live=args.allow_live,
    )


def _run_bench(args: argparse.Namespace) -> int:
    import importlib

    module = {
        "planner": "groundstation.benchmarks.bench",
        "flight": "groundstation.benchmarks.flight_bench",
        "scenarios": "groundstation.benchmarks.scenarios_bench",
        "soak": "groundstation.benchmarks.soak",
        "ui": "groundstation.benchmarks.ui_load",
    }[args.what]
    bench = importlib.import_module(module)
    return int(bench.main(args.rest) or 0)


def _run_reproduce(args: argparse.Namespace) -> int:
    import importlib

    # by name, as _run_bench: the benchmarks may fly the simulator, the CLI not
    runner = importlib.import_module("groundstation.benchmarks.reproduce.runner")
    names = list(runner.EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    try:
        results = runner.run(
            names, args.out, size=args.size, seed=args.seed, figures=not args.no_figures
        )
    except RuntimeError as exc:
        print(f"groundstation reproduce: {exc}", file=sys.stderr)
        return 2
    print(runner.summary_table(results), flush=True)
    return 0


def _run_deploy(args: argparse.Namespace) -> int:
    from groundstation.deploy.init import run_init

    return run_init(args)


def _run_compile(args: argparse.Namespace) -> int:
    import time

    from groundstation.mission.planning import planner_factory_for, warm_up_planners

    for mode in ("exact", "swarm"):
        t0 = time.perf_counter()
        warm_up_planners(planner_factory_for(mode))
        print(
            f"planner kernels ({mode} mode) compiled or loaded from the cache in "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    return 0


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
        "planner-shard": _run_planner_shard,
        "demo": _run_demo,
        "replay": _run_replay,
        "bench": _run_bench,
        "compile": _run_compile,
        "deploy": _run_deploy,
        "reproduce": _run_reproduce,
    }
    return handlers[args.command](args)
