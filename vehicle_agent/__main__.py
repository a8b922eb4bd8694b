"""``vehicle-agent``: fly one vehicle (a MAVLink autopilot or a simulated one), or a
simulated swarm.

    vehicle-agent --id uav-01 --backend mavlink --mavlink tcp:127.0.0.1:5760 \
        --origin 47.397742,8.545594,488 --connect tcp/127.0.0.1:7447
    vehicle-agent --id uav-01 --backend sim --connect tcp/127.0.0.1:7447
    vehicle-agent --swarm 10 --connect tcp/127.0.0.1:7447

Flags override ``AGENT_*`` environment variables (``AgentSettings``). The process
builds its backend (for MAVLink: connects, waits for the autopilot's heartbeat and
checks its parameters, refusing to fly with a clear message when they do not
allow it), opens one Zenoh session, declares each vehicle's endpoints and its
liveliness token (the readiness signal), then runs the 50 Hz loop until SIGINT or
SIGTERM. Then a flying vehicle lands first (``--on-exit land``, the default; a
second signal exits at once), and the agent undeclares everything and closes the
session.

ArduCopter settings for the MAVLink backend (docs/mavlink.md):

- ``SYSID_MYGCS`` (``MAV_GCS_SYSID`` from 4.7) = the agent's system id (245 unless
  ``--mavlink-system-id``), with ``FS_GCS_ENABLE`` on: the autopilot then lands
  when the agent's heartbeat stops;
- ``GUID_OPTIONS`` bit 3 (8) for ``--mavlink-control attitude``, checked at start.

``--mavlink-signing-key FILE`` signs the link (MAVLink 2 signing; with
``--mavlink-install-signing-key`` the agent sends the key to the autopilot first).
A key file that cannot be used stops the start with exit status 2 and the reason.
"""

import argparse
import logging
import math
import secrets
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

from pydantic import ValidationError
from pydantic_settings import SettingsError

from groundstation.protocol.settings import add_zenoh_arguments, given_flags
from vehicle_agent.agent import AgentConfig, VehicleAgent
from vehicle_agent.backends.base import VehicleBackend
from vehicle_agent.clock import MonotonicClock
from vehicle_agent.control import PidGains
from vehicle_agent.runner import AgentLoop
from vehicle_agent.safety import FailsafeAction, FailsafeLimits
from vehicle_agent.settings import AgentSettings
from vehicle_agent.vehicle import ControlInterface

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


def _geodetic(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected LAT,LON,ALT in degrees and metres, got {text!r}"
        ) from None
    return lat, lon, alt


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vehicle-agent",
        description="Fly one vehicle (or --swarm N simulated vehicles) for the "
        "swarm planner over Zenoh.",
        argument_default=argparse.SUPPRESS,
    )
    p.add_argument("--id", dest="vehicle_id", help="vehicle id (default uav-01)")
    p.add_argument("--backend", choices=["sim", "mavlink"], help="default sim")
    add_zenoh_arguments(p)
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
    p.add_argument(
        "--geofence-land-s",
        dest="geofence_land_s",
        type=float,
        help="land after this long outside the geofence (20)",
    )
    for name, default in (("takeoff", 0.4), ("low", 0.25), ("critical", 0.12)):
        p.add_argument(
            f"--battery-{name}-fraction",
            dest=f"battery_{name}_fraction",
            type=float,
            help=f"battery {name} threshold, 0..1 ({default})",
        )
    p.add_argument(
        "--battery-low-action",
        dest="battery_low_action",
        choices=["rtl", "land"],
        help="what a low battery does (rtl)",
    )
    p.add_argument(
        "--on-exit",
        dest="on_exit",
        choices=["land", "hold"],
        help="SIGTERM/SIGINT while flying: land first (default) or leave the "
        "vehicle to its autopilot",
    )
    p.add_argument(
        "--exit-landing-timeout-s",
        dest="exit_landing_timeout_s",
        type=float,
        help="longest wait for that landing (60)",
    )
    sim = p.add_argument_group("sim backend")
    sim.add_argument(
        "--sim-control",
        dest="sim_control",
        choices=["attitude", "velocity"],
        help="fly attitude commands (default) or velocity targets",
    )
    sim.add_argument(
        "--battery-initial",
        dest="battery_initial",
        type=float,
        help="battery charge at start, 0..1 (1)",
    )
    sim.add_argument(
        "--start-height-m",
        dest="start_height_m",
        type=float,
        help="start hovering at this height (0: on the ground)",
    )
    mav = p.add_argument_group("mavlink backend")
    mav.add_argument(
        "--mavlink",
        metavar="CONNECTION",
        help="pymavlink connection string: tcp:HOST:PORT, udpin:HOST:PORT, "
        "udpout:HOST:PORT or a serial device",
    )
    mav.add_argument(
        "--mavlink-baud", dest="mavlink_baud", type=int, help="serial baud (115200)"
    )
    mav.add_argument(
        "--mavlink-control",
        dest="mavlink_control",
        choices=["velocity", "attitude"],
        help="GUIDED velocity targets (default) or the agent's PID as attitude "
        "targets (needs GUID_OPTIONS bit 3)",
    )
    mav.add_argument(
        "--mavlink-target-system",
        dest="mavlink_target_system",
        type=int,
        help="the autopilot's system id (default: from its first heartbeat)",
    )
    mav.add_argument(
        "--mavlink-system-id",
        dest="mavlink_system_id",
        type=int,
        help="the agent's own system id (245); set MAV_GCS_SYSID to it",
    )
    mav.add_argument(
        "--accept-autopilot-params",
        dest="accept_autopilot_params",
        action="store_true",
        help="fly although the audit of the autopilot's failsafe parameters "
        "refuses (its reasons are logged as warnings)",
    )
    mav.add_argument(
        "--mavlink-signing-key",
        dest="mavlink_signing_key",
        metavar="FILE",
        help="MAVLink 2 signing key: a file of exactly 32 raw bytes, readable by "
        "its owner only (head -c 32 /dev/urandom > FILE; chmod 600 FILE). The "
        "link signs everything it sends and drops unsigned or badly signed "
        "messages; the timestamp is kept in FILE.timestamp",
    )
    mav.add_argument(
        "--mavlink-install-signing-key",
        dest="mavlink_install_signing_key",
        action="store_true",
        help="send the key to the autopilot (SETUP_SIGNING, disarmed only) "
        "before anything else; otherwise it is assumed provisioned by the operator",
    )
    mav.add_argument(
        "--mavlink-wait-s",
        dest="mavlink_wait_s",
        type=float,
        help="wait this long for the autopilot at start (10)",
    )
    mav.add_argument(
        "--origin",
        type=_geodetic,
        metavar="LAT,LON,ALT",
        help="the mission's WGS84 origin: the vehicle's place in the mission frame "
        "comes from its EKF origin",
    )
    p.add_argument("--log-level", dest="log_level", help="logging level (INFO)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``vehicle-agent`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        settings = AgentSettings(**given_flags(args, AgentSettings))
    except (ValidationError, SettingsError) as exc:
        parser.exit(2, f"vehicle-agent: invalid settings:\n{exc}\n")
    logging.basicConfig(
        level=settings.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    return run(settings)


def failsafe_limits(settings: AgentSettings) -> FailsafeLimits:
    """The failsafe thresholds the settings choose (the rest are the defaults)."""
    return FailsafeLimits(
        idle_hover_s=settings.idle_hover_s,
        geofence_radius_m=settings.geofence_radius_m,
        geofence_land_s=settings.geofence_land_s,
        battery_takeoff_fraction=settings.battery_takeoff_fraction,
        battery_low_fraction=settings.battery_low_fraction,
        battery_critical_fraction=settings.battery_critical_fraction,
        battery_low_action=FailsafeAction.RETURN_TO_LAUNCH
        if settings.battery_low_action == "rtl"
        else FailsafeAction.LAND,
    )


class _Backends:
    """The vehicles of the process: a simulated world, or one autopilot."""

    def __init__(self, settings: AgentSettings, ids: list[str]) -> None:
        self.steppers: list[Callable[[float], None]] = []
        self.backends: list[VehicleBackend] = []
        self._closers: list[Callable[[], None]] = []
        self.gains: PidGains | None = None
        """The PID's gains where the vehicle's own differ from the defaults."""
        if settings.backend == "mavlink":
            self._mavlink(settings)
        else:
            self._sim(settings, ids)

    def _sim(self, settings: AgentSettings, ids: list[str]) -> None:
        # Imported here: the simulator (and numba) load only for the sim backend.
        from vehicle_agent.backends.sim import SimWorld

        world = SimWorld(
            settings.starts(),
            [math.radians(settings.yaw_deg)] * len(ids),
            seed=settings.seed,
            vehicle_ids=ids,
            process_noise=settings.process_noise,
            time_scale=settings.time_scale,
            realistic=settings.sim_world == "realistic",
            battery_initial=settings.battery_initial,
            start_heights_m=[settings.start_height_m] * len(ids),
        )
        world.advance(0.0)
        interface = ControlInterface(settings.sim_control)
        self.backends = [world.backend(i, interface) for i in range(len(ids))]
        self.steppers = [world.advance]

    def _mavlink(self, settings: AgentSettings) -> None:
        from vehicle_agent.backends.mavlink import LinkConfig, MavlinkBackend
        from vehicle_agent.backends.mavlink.signing import (
            SigningConfig,
            SigningKeyError,
        )

        assert settings.mavlink is not None
        signing = None
        if settings.mavlink_signing_key is not None:
            try:
                signing = SigningConfig.from_file(
                    settings.mavlink_signing_key,
                    install=settings.mavlink_install_signing_key,
                )
            except SigningKeyError as exc:
                raise _Refused(str(exc)) from None
            _log.info(
                "MAVLink signing on (%s): key %s",
                "installing it on the autopilot"
                if signing.install
                else "provisioned by the operator",
                settings.mavlink_signing_key,
            )
        origin = settings.origin
        start = settings.start_enu[0] if settings.start_enu else (0.0, 0.0)
        backend = MavlinkBackend(
            LinkConfig(
                url=settings.mavlink,
                baud=settings.mavlink_baud,
                system_id=settings.mavlink_system_id,
                target_system=settings.mavlink_target_system,
                signing=signing,
            ),
            ControlInterface(settings.mavlink_control),
            mission_origin_deg=None if origin is None else (origin[0], origin[1]),
            origin_enu_m=start,
            accept_autopilot_params=settings.accept_autopilot_params,
            max_height_m=failsafe_limits(settings).max_height_m,
            battery_fractions=(
                settings.battery_critical_fraction,
                settings.battery_low_fraction,
            ),
        )
        self._closers.append(backend.close)
        if not backend.start(settings.mavlink_wait_s):
            _log.warning(
                "no autopilot heartbeat on %s within %.0f s: running on, reconnecting",
                settings.mavlink,
                settings.mavlink_wait_s,
            )
        else:
            refusal = backend.check_configuration(settings.mavlink_system_id)
            if refusal is not None:
                backend.close()
                raise _Refused(refusal)
            if backend.interface is ControlInterface.ATTITUDE:
                hover = backend.hover_throttle()
                if hover is None:
                    _log.warning(
                        "MOT_THST_HOVER unread: the PID hovers at the Pelican's "
                        "throttle, %.2f",
                        PidGains().hover_throttle,
                    )
                else:
                    _log.info("hover throttle %.3f (MOT_THST_HOVER)", hover)
                    self.gains = PidGains(hover_throttle=hover)
        self.backends = [backend]

    def close(self) -> None:
        for close in self._closers:
            close()


class _Refused(RuntimeError):
    """The vehicle cannot be flown as configured (the message says why)."""


def run(settings: AgentSettings) -> int:
    """Run the agents of ``settings`` until SIGINT or SIGTERM."""
    from vehicle_agent.bus import AgentBus, SessionEndpoints, open_session

    clock = MonotonicClock()
    ids = settings.vehicle_ids()
    stop = threading.Event()
    urgent = threading.Event()

    def _stop(signum: int, frame: FrameType | None) -> None:
        if stop.is_set():
            _log.warning("signal %d again: exiting now", signum)
            urgent.set()
        else:
            _log.info("signal %d: stopping", signum)
        stop.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)  # before connecting: startup can be slow

    try:
        limits = failsafe_limits(settings)
    except ValueError as exc:
        _log.error("invalid failsafe limits: %s", exc)
        return 2
    try:
        vehicles = _Backends(settings, ids)
    except _Refused as exc:
        _log.error("refusing to fly: %s", exc)
        return 2
    config = AgentConfig(
        rate_hz=settings.rate_hz,
        state_rate_hz=min(settings.state_rate_hz, settings.rate_hz),
    )
    session: Any = open_session(settings.endpoints())
    shared = SessionEndpoints(session, settings.keys(), clock)
    buses: list[AgentBus] = []
    agents: list[VehicleAgent] = []
    try:
        for vehicle_id, backend in zip(ids, vehicles.backends, strict=True):
            instance_id = secrets.token_hex(4)
            bus = AgentBus(shared, vehicle_id, clock, instance_id)
            buses.append(bus)
            agents.append(
                VehicleAgent(
                    vehicle_id,
                    backend,
                    bus,
                    clock,
                    gains=vehicles.gains,
                    limits=limits,
                    config=config,
                    instance_id=instance_id,
                )
            )
        loop = AgentLoop(
            agents, clock, rate_hz=settings.rate_hz, steppers=vehicles.steppers
        )
        for bus in buses:
            bus.declare_publishers()
        loop.run_once()  # every agent has a reading before it takes commands
        if settings.backend == "sim":
            _wait_for_positions(loop, vehicles.backends, settings.rate_hz)
        shared.start()
        for bus, agent in zip(buses, agents, strict=True):
            bus.start(agent.handle_command_payload)
        _log.info(
            "%d agent(s) running (%s), %s backend, %s Hz",
            len(agents),
            ", ".join(ids),
            settings.backend,
            settings.rate_hz,
        )
        loop.run(stop)
        if settings.on_exit == "land" and not urgent.is_set():
            _land_before_exit(loop, agents, urgent, settings.exit_landing_timeout_s)
    finally:
        for agent in agents:
            agent.close()
        for bus in buses:
            bus.close()
        shared.close()
        session.close()
        vehicles.close()
        _log.info("stopped")
    return 0


def _wait_for_positions(
    loop: AgentLoop, backends: list[VehicleBackend], rate_hz: float
) -> None:
    """Tick until every simulated vehicle has its first GPS fix (a fraction of a
    second), so that a take-off right after the token does not fail pre-arm."""
    deadline_s = time.monotonic() + 5.0
    while time.monotonic() < deadline_s:
        if all(backend.read().position_valid for backend in backends):
            return
        loop.run_once()
        time.sleep(1.0 / rate_hz)
    _log.warning("no position fix within 5 s: take-offs will be refused until one")


def _land_before_exit(
    loop: AgentLoop,
    agents: list[VehicleAgent],
    urgent: threading.Event,
    timeout_s: float,
) -> None:
    """Land every flying vehicle, ticking on, until all are down (or time is up)."""
    flying = [agent for agent in agents if agent.airborne]
    if not flying:
        return
    _log.warning(
        "landing %s before exiting (a second signal exits now)",
        ", ".join(a.vehicle_id for a in flying),
    )
    for agent in flying:
        agent.land_for_exit()
    done = threading.Event()
    deadline_s = time.monotonic() + timeout_s

    def check(period_s: float) -> None:
        del period_s
        if urgent.is_set() or not any(a.airborne for a in agents):
            done.set()
        elif time.monotonic() > deadline_s:
            _log.error("not landed within %.0f s: exiting anyway", timeout_s)
            done.set()

    loop.add_stepper(check)
    loop.run(done)


if __name__ == "__main__":
    sys.exit(main())
