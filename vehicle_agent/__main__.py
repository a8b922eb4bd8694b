"""``vehicle-agent``: run one simulated vehicle's agent, or a swarm of them.

    vehicle-agent --id uav-01 --backend sim --connect tcp/127.0.0.1:7447
    vehicle-agent --swarm 10 --connect tcp/127.0.0.1:7447

Flags override ``AGENT_*`` environment variables (``AgentSettings``). The process
builds its world, opens one Zenoh session, declares each vehicle's endpoints and
its liveliness token (the readiness signal), then runs the 50 Hz loop until SIGINT
or SIGTERM, when it undeclares everything and closes the session.
"""

import argparse
import logging
import math
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType
from typing import Any

from pydantic import ValidationError

from groundstation.protocol import Keys
from vehicle_agent.agent import AgentConfig, VehicleAgent
from vehicle_agent.clock import MonotonicClock
from vehicle_agent.runner import AgentLoop
from vehicle_agent.safety import FailsafeLimits
from vehicle_agent.settings import AgentSettings

_log = logging.getLogger("vehicle_agent")


def _enu_pair(text: str) -> tuple[float, float]:
    try:
        east, north = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected X,Y in metres, got {text!r}"
        ) from None
    if not (math.isfinite(east) and math.isfinite(north)):
        raise argparse.ArgumentTypeError("start position must be finite")
    return east, north


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vehicle-agent",
        description="Fly one vehicle (or --swarm N simulated vehicles) for the "
        "swarm planner over Zenoh.",
        argument_default=argparse.SUPPRESS,
    )
    p.add_argument("--id", dest="vehicle_id", help="vehicle id (default uav-01)")
    p.add_argument("--backend", choices=["sim", "mavlink"], help="default sim")
    p.add_argument("--namespace", help="swarm namespace (default swarm)")
    p.add_argument("--mode", choices=["peer", "client"], help="zenoh mode")
    p.add_argument(
        "--connect",
        action="append",
        metavar="LOCATOR",
        help="zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    p.add_argument(
        "--listen",
        action="append",
        metavar="LOCATOR",
        help="zenoh endpoint to listen on (repeatable)",
    )
    p.add_argument(
        "--zenoh-config",
        dest="zenoh_config",
        metavar="FILE",
        help="zenoh JSON5 config file, loaded before the flags above",
    )
    p.add_argument(
        "--start-enu",
        dest="start_enu",
        action="append",
        type=_enu_pair,
        metavar="X,Y",
        help="start east,north in metres; with --swarm N "
        "give it N times or not at all (a grid)",
    )
    p.add_argument(
        "--yaw-deg",
        dest="yaw_deg",
        type=float,
        help="start heading, degrees counter-clockwise from east",
    )
    p.add_argument(
        "--seed",
        type=int,
        help="seed of the simulated world, shared by all agents of a mission (0)",
    )
    p.add_argument(
        "--swarm",
        type=int,
        metavar="N",
        help="run N agents in this process, ids PREFIX-01..",
    )
    p.add_argument("--id-prefix", dest="id_prefix", help="swarm id prefix (uav)")
    p.add_argument(
        "--spacing-m",
        dest="spacing_m",
        type=float,
        help="swarm grid spacing in metres (3)",
    )
    p.add_argument("--rate-hz", dest="rate_hz", type=float, help="loop rate (50)")
    p.add_argument(
        "--state-rate-hz",
        dest="state_rate_hz",
        type=float,
        help="state publication rate (25)",
    )
    p.add_argument(
        "--time-scale",
        dest="time_scale",
        type=float,
        help="simulated seconds per real second (1)",
    )
    p.add_argument(
        "--no-process-noise",
        dest="process_noise",
        action="store_false",
        help="simulate without process noise",
    )
    p.add_argument(
        "--sim-world",
        dest="sim_world",
        choices=["realistic", "ideal"],
        help="realistic: wind, noisy sensors, battery, collisions (default); "
        "ideal: the bare model with perfect sensors",
    )
    p.add_argument(
        "--idle-hover-s",
        dest="idle_hover_s",
        type=float,
        help="land after hovering this long with no setpoint (60)",
    )
    p.add_argument(
        "--geofence-radius-m",
        dest="geofence_radius_m",
        type=float,
        help="horizontal geofence around the origin [m] (100)",
    )
    p.add_argument("--log-level", dest="log_level", help="logging level (INFO)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``vehicle-agent`` console script."""
    parser = build_parser()
    args = vars(parser.parse_args(argv))
    try:
        settings = AgentSettings(**args)
    except ValidationError as exc:
        parser.exit(2, f"vehicle-agent: invalid settings:\n{exc}\n")
    logging.basicConfig(
        level=settings.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    if settings.backend == "mavlink":
        parser.exit(
            2,
            "vehicle-agent: the mavlink backend is not available yet (issue 4); "
            "use --backend sim\n",
        )
    return run(settings)


def failsafe_limits(settings: AgentSettings) -> FailsafeLimits:
    """The failsafe thresholds the settings choose (the rest are the defaults)."""
    return FailsafeLimits(
        idle_hover_s=settings.idle_hover_s,
        geofence_radius_m=settings.geofence_radius_m,
    )


def run(settings: AgentSettings) -> int:
    """Run the agents of ``settings`` until SIGINT or SIGTERM."""
    # Imported here: the simulator (and numba) load only for the sim backend.
    from vehicle_agent.backends.sim import SimWorld
    from vehicle_agent.bus import AgentBus, open_session

    clock = MonotonicClock()
    ids = settings.vehicle_ids()
    starts = settings.starts()
    world = SimWorld(
        starts,
        [math.radians(settings.yaw_deg)] * len(ids),
        seed=settings.seed,
        vehicle_ids=ids,
        process_noise=settings.process_noise,
        time_scale=settings.time_scale,
        realistic=settings.sim_world == "realistic",
    )
    world.advance(0.0)
    limits = failsafe_limits(settings)
    config = AgentConfig(
        rate_hz=settings.rate_hz,
        state_rate_hz=min(settings.state_rate_hz, settings.rate_hz),
    )
    stop = threading.Event()

    def _stop(signum: int, frame: FrameType | None) -> None:
        _log.info("signal %d: stopping", signum)
        stop.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)

    session: Any = open_session(settings.endpoints())
    buses: list[AgentBus] = []
    try:
        keys = Keys(settings.namespace)
        agents = []
        for index, vehicle_id in enumerate(ids):
            bus = AgentBus(session, keys, vehicle_id, clock)
            buses.append(bus)
            agents.append(
                VehicleAgent(
                    vehicle_id,
                    world.backend(index),
                    bus,
                    clock,
                    limits=limits,
                    config=config,
                )
            )
        loop = AgentLoop(
            agents, clock, rate_hz=settings.rate_hz, steppers=[world.advance]
        )
        loop.run_once()  # every agent has a reading before it takes commands
        for bus, agent in zip(buses, agents, strict=True):
            bus.start(agent.handle_command_payload)
        _log.info(
            "%d agent(s) running (%s), sim backend, %s Hz",
            len(agents),
            ", ".join(ids),
            settings.rate_hz,
        )
        loop.run(stop)
    finally:
        for bus in buses:
            bus.close()
        session.close()
        _log.info("stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
