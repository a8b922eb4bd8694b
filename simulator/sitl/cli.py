"""Command line of the SITL: ``python -m simulator.sitl`` and ``simulator sitl``.

Each vehicle ``i`` is a MAVLink 2 endpoint on TCP ``--base-port + 10 i`` with system
id ``1 + i`` (with ``--serial-ports 3`` also on ``+ 2`` and ``+ 3``, ArduCopter
SITL's SERIAL1 and SERIAL2; ``--signing-key FILE`` signs every vehicle's link from
the start, as SETUP_SIGNING does at run time); connect with e.g.
``mavutil.mavlink_connection("tcp:127.0.0.1:5760")`` or
``mavproxy.py --master tcp:127.0.0.1:5760``. Runs until SIGINT or SIGTERM (or
``--duration`` sim seconds). Prints one line per endpoint on stdout once every
port listens; logs go to stderr.

:func:`add_subcommand` hangs the same options under ``simulator sitl`` in the
package's own command line; pymavlink is imported only when the SITL runs.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from simulator.sitl.config import DEFAULT_HOME, AutopilotConfig, SitlConfig
from simulator.sitl.estimate import BootConfig
from simulator.sitl.geodetic import GeodeticPoint
from simulator.sitl.signing import load_key

__all__ = [
    "add_arguments",
    "add_subcommand",
    "build_parser",
    "config_from_args",
    "main",
    "run",
]


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _port(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"not a TCP port: {value}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _fraction(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be 0..1, got {text}")
    return value


def _int_in(low: int, high: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        value = int(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be {low}..{high}, got {value}")
        return value

    return parse


def _signing_key(text: str) -> bytes:
    try:
        return load_key(Path(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _home(text: str) -> GeodeticPoint:
    try:
        return GeodeticPoint.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the SITL's options to ``parser`` (shared with ``simulator sitl``)."""
    parser.add_argument("--vehicles", type=_positive_int, default=1)
    parser.add_argument(
        "--base-port",
        type=_port,
        default=5760,
        help="TCP port of vehicle 0; vehicle i uses base + 10 i (default 5760)",
    )
    parser.add_argument("--host", default="127.0.0.1", help="listen address")
    parser.add_argument(
        "--home",
        type=_home,
        default=DEFAULT_HOME,
        metavar="LAT,LON,ALT",
        help="WGS84 origin where vehicle 0 starts (default ArduPilot's CMAC)",
    )
    parser.add_argument(
        "--spacing",
        type=_non_negative_float,
        default=5.0,
        help="metres between vehicles",
    )
    parser.add_argument(
        "--speed", type=_positive_float, default=1.0, help="sim seconds per wall second"
    )
    parser.add_argument(
        "--rate", type=_positive_float, default=200.0, help="physics Hz"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--no-process-noise", action="store_true", help="switch the model's noise off"
    )
    parser.add_argument(
        "--world",
        choices=("realistic", "ideal"),
        default="realistic",
        help="realistic: wind, sensor noise, battery, collisions (default); "
        "ideal: calm air, perfect sensors",
    )
    parser.add_argument(
        "--gps-fix", type=_non_negative_float, default=3.0, help="s to a 3D GPS fix"
    )
    parser.add_argument(
        "--ekf-settle",
        type=_non_negative_float,
        default=2.0,
        help="s of good GPS before the EKF has a position",
    )
    parser.add_argument(
        "--gcs-timeout",
        type=_positive_float,
        default=5.0,
        help="GCS heartbeat silence that lands an armed vehicle (s)",
    )
    parser.add_argument(
        "--no-gcs-failsafe", action="store_true", help="switch the GCS failsafe off"
    )
    parser.add_argument(
        "--gcs-sysid",
        type=_int_in(1, 255),
        default=255,
        metavar="N",
        help="SYSID_MYGCS: the system id whose heartbeats (any MAV_TYPE) keep the "
        "GCS failsafe quiet (default 255)",
    )
    parser.add_argument(
        "--guid-options",
        type=_int_in(0, 255),
        default=0,
        metavar="N",
        help="GUID_OPTIONS bitmask; 8: SET_ATTITUDE_TARGET's thrust is collective "
        "thrust, not a climb rate (default 0)",
    )
    parser.add_argument(
        "--battery-initial",
        type=_fraction,
        default=1.0,
        metavar="FRACTION",
        help="charge of every pack at start, 0..1 (default 1); below 1 the ideal "
        "world's pack drains too",
    )
    parser.add_argument(
        "--guided-timeout",
        type=_positive_float,
        default=3.0,
        help="GUID_TIMEOUT: s without velocity (attitude) targets before GUIDED "
        "stops (levels) the vehicle",
    )
    parser.add_argument(
        "--land-speed", type=_positive_float, default=0.5, help="final descent m/s"
    )
    parser.add_argument(
        "--serial-ports",
        type=_int_in(1, 3),
        default=1,
        metavar="N",
        help="MAVLink ports per vehicle, as ArduCopter SITL's SERIAL0..2: base + "
        "10 i, then + 2 and + 3 (default 1); once signing is on only SERIAL0 takes "
        "unsigned messages",
    )
    parser.add_argument(
        "--signing-key",
        type=_signing_key,
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key of every vehicle from the start: 32 raw bytes, "
        "owner-only (a client can also install one with SETUP_SIGNING)",
    )
    parser.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        help="stop after this many sim s",
    )


def add_subcommand(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``sitl`` to ``simulator``'s sub-commands (the result of
    ``ArgumentParser.add_subparsers``); it dispatches through ``args.func``."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "sitl",
        help="serve N simulated ArduCopters over MAVLink 2 on TCP",
        description="Serve N simulated ArduCopters over MAVLink 2 on TCP "
        "(vehicle i on --base-port + 10 i, system id 1 + i).",
    )
    add_arguments(parser)
    parser.set_defaults(func=run)
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m simulator.sitl``."""
    parser = argparse.ArgumentParser(
        prog="simulator sitl",
        description="Serve N simulated ArduCopters over MAVLink 2 on TCP.",
    )
    parser.add_argument("--log-level", default="INFO", help="logging level (INFO)")
    add_arguments(parser)
    return parser


def config_from_args(args: argparse.Namespace) -> SitlConfig:
    """The :class:`SitlConfig` of parsed arguments."""
    return SitlConfig(
        vehicles=args.vehicles,
        base_port=args.base_port,
        host=args.host,
        home=args.home,
        spacing_m=args.spacing,
        speed=args.speed,
        rate_hz=args.rate,
        seed=args.seed,
        process_noise=not args.no_process_noise,
        realistic=args.world == "realistic",
        battery_initial=args.battery_initial,
        serial_ports=args.serial_ports,
        signing_key=args.signing_key,
        boot=BootConfig(
            gps_detect_s=min(0.5, args.gps_fix),
            gps_fix_s=args.gps_fix,
            ekf_settle_s=args.ekf_settle,
        ),
        autopilot=AutopilotConfig(
            guided_velocity_timeout_s=args.guided_timeout,
            guided_attitude_timeout_s=args.guided_timeout,
            gcs_failsafe=not args.no_gcs_failsafe,
            gcs_timeout_s=args.gcs_timeout,
            gcs_sysid=args.gcs_sysid,
            guided_options=args.guid_options,
            land_speed_mps=args.land_speed,
        ),
    )


def run(args: argparse.Namespace) -> int:
    """Serve the SITL described by ``args`` until interrupted."""
    from simulator.sitl.server import SitlServer

    config = config_from_args(args)
    try:
        server = SitlServer(config)
    except OSError as exc:
        print(f"simulator sitl: cannot listen: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()

    def _on_signal(signum: int, frame: FrameType | None) -> None:
        del signum, frame
        stop.set()

    previous = {
        sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        for i, endpoint in enumerate(server.endpoints):
            port, *others = endpoint.ports
            serials = "".join(
                f", SERIAL{k} on tcp:{config.host}:{other}"
                for k, other in enumerate(others, start=1)
            )
            print(
                f"vehicle {i} (system id {i + 1}) on tcp:{config.host}:{port}{serials}",
                flush=True,
            )
        server.serve(stop, duration_s=args.duration)
    finally:
        server.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m simulator.sitl``.

    Args:
        argv: the arguments (``sys.argv[1:]`` when None).

    Returns:
        The exit status.
    """
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=args.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
