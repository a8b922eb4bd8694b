"""``groundstation demo``: the whole system on one machine, the embedded default.

One process holds the Zenoh router, the ground-station service (mission control,
the 15 Hz planner loop) and the REST API; the operator UI and the vehicle agents run
as separate processes connected to that router, exactly as they would on separate
machines. The agents fly simulated vehicles in-process (``backend="sim"``) or, over
MAVLink, the simulated ArduCopters of ``simulator sitl`` (``backend="sitl"``,
``groundstation.demo_sitl``) or ArduPilot's own Copter SITL binary, one process per
vehicle (``backend="arducopter"``, ``groundstation.demo_arducopter``). The demo
waits for the vehicles, starts the mission, shows one live status line, and at the
end (or on Ctrl-C) lands everyone, writes the report and stops every process by PID.
"""

import json
import logging
import os
import secrets
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import uvicorn

from groundstation.api.app import create_app
from groundstation.bus import open_router
from groundstation.demo_arducopter import (
    ArducopterBuild,
    arducopter_command,
    autopilot_params,
    endpoints,
    first_instance_of,
    instance_port,
    prepare_directory,
    vehicle_homes,
    wait_listening,
)
from groundstation.demo_sitl import (
    DEFAULT_ORIGIN,
    SitlEndpoint,
    Wgs84Point,
    mavlink_agent_command,
    sitl_command,
    sitl_home,
    wait_for_sitl,
)
from groundstation.mission.geofence import mission_geofence
from groundstation.processes import Child, spawn, stop_all
from groundstation.protocol import FlightMode, MissionPhase
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.scenarios import get_scenario
from groundstation.service import GroundstationService
from groundstation.settings import GroundstationSettings

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DemoOptions:
    vehicles: int = 10
    scenario: str = "holding"
    duration_s: float | None = None
    """Seconds of running mission before landing; None runs until Ctrl-C."""
    headless: bool = False
    report: Path | None = None
    namespace: str = "swarm"
    router_port: int = 7447
    api_port: int = 8000
    web_port: int = 8080
    host: str = "127.0.0.1"
    seed: int = 0
    swarm_process: bool = False
    """Run all simulated agents in one process (``vehicle-agent --swarm N``)."""
    log_dir: Path | None = None
    recordings_dir: Path | None = None
    """Where the mission's MCAP recording goes (None: the settings' default)."""
    planner_mode: Literal["exact", "swarm"] = "exact"
    """``exact`` (Algorithm 1) or ``swarm`` (neighbour cut-off, large M)."""
    sim_world: str = "realistic"
    """The agents' simulated world: ``realistic`` (wind, noisy sensors) or ``ideal``."""
    backend: Literal["sim", "sitl", "arducopter"] = "sim"
    """``sim``: agents simulate their vehicles; ``sitl``: ``simulator sitl`` serves
    them over MAVLink and each agent runs ``--backend mavlink``; ``arducopter``: as
    ``sitl``, on ArduPilot's Copter SITL binary (``arducopter``)."""
    arducopter: ArducopterBuild | None = None
    """``arducopter``: the SITL build each vehicle runs."""
    origin: Wgs84Point = DEFAULT_ORIGIN
    """The mission's WGS84 origin (``sitl``: the agents' ``--origin``)."""
    sitl_base_port: int = 5760
    """TCP port of the SITL's vehicle 0; vehicle i on ``+ 10 i`` (``sitl``; for
    ``arducopter`` it names the first SITL instance, ``5760 + 10 I``)."""
    mavlink_control: Literal["attitude", "velocity"] = "attitude"
    """``sitl``, ``arducopter``: the agents fly attitude targets from their own
    PID (the paper's path) or ArduCopter's GUIDED velocity loop (its velocity
    follows a target about 0.6 s late); on three vehicles both form the ring
    (docs/mavlink.md, "The whole system on real ArduCopter")."""

    @property
    def over_mavlink(self) -> bool:
        """Whether the agents fly autopilots over MAVLink (``sitl``, ``arducopter``)."""
        return self.backend in ("sitl", "arducopter")

    def __post_init__(self) -> None:
        if self.backend not in ("sim", "sitl", "arducopter"):
            raise ValueError(
                f"unknown backend {self.backend!r}: sim, sitl or arducopter"
            )
        if self.over_mavlink and self.swarm_process:
            raise ValueError("--swarm-process runs simulated agents: --backend sim")
        if self.backend == "arducopter":
            if self.arducopter is None:
                raise ValueError("--backend arducopter needs the ArduCopter build")
            first_instance_of(self.sitl_base_port, self.vehicles)
        if not 1 <= self.sitl_base_port <= 65535 - 10 * (self.vehicles - 1):
            raise ValueError(
                f"SITL ports {self.sitl_base_port} + 10 i do not fit "
                f"{self.vehicles} vehicles"
            )


class _ApiServer:
    def __init__(self, app: Any, host: str, port: int) -> None:
        self._server = uvicorn.Server(
            uvicorn.Config(
                app, host=host, port=port, log_level="warning", access_log=False
            )
        )
        self._thread = threading.Thread(
            target=self._server.run, name="api", daemon=True
        )

    def start(self, timeout_s: float = 10.0) -> None:
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the REST API did not start (is the port free?)")
            time.sleep(0.05)

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(5.0)


def geofence_radius_m(scenario_name: str, num_vehicles: int) -> float:
    """The demo agents' local geofence: 100 m, or the mission's fence if larger.

    A ring of d = M metres beyond ten vehicles (the scaling run) flies outside
    the agents' default 100 m fence; their local fence grows to the fence mission
    control publishes for the scenario (``groundstation.mission.geofence``), so
    that the mission's fence is the one that applies.
    """
    scenario = get_scenario(scenario_name)
    params = scenario.default_params(num_vehicles)
    fence = mission_geofence(scenario, params, scenario.heights_m(num_vehicles))
    return max(100.0, fence.radius_m)


def _vehicle_ids(count: int) -> list[str]:
    return [f"uav-{i + 1:02d}" for i in range(count)]


def _zenoh_agent_args(opts: DemoOptions, router: str) -> list[str]:
    """The agents' options shared by both backends: network and local fence."""
    return [
        "--namespace",
        opts.namespace,
        "--mode",
        "peer",
        "--connect",
        router,
        f"--geofence-radius-m={geofence_radius_m(opts.scenario, opts.vehicles):.1f}",
    ]


def _sitl_command(opts: DemoOptions) -> list[str]:
    layout = get_scenario(opts.scenario).layout_m(opts.vehicles)
    return sitl_command(
        sys.executable,
        opts.vehicles,
        opts.sitl_base_port,
        sitl_home(opts.origin, layout),
        opts.sim_world,
        opts.seed,
    )


def _start_sitl_agents(
    opts: DemoOptions, router: str, log_dir: Path, children: list[Child]
) -> None:
    """Start the SITL, wait for its endpoints, start one MAVLink agent each.

    Raises:
        RuntimeError: the SITL did not get ready.
    """
    sitl = spawn("sitl", _sitl_command(opts), log_dir)
    children.append(sitl)
    print("waiting for simulator sitl ...", flush=True)
    _start_mavlink_agents(
        opts, router, log_dir, children, wait_for_sitl(sitl, opts.vehicles)
    )


def _start_mavlink_agents(
    opts: DemoOptions,
    router: str,
    log_dir: Path,
    children: list[Child],
    autopilots: list[SitlEndpoint],
) -> None:
    """One ``vehicle-agent --backend mavlink`` per autopilot endpoint."""
    zenoh_args = _zenoh_agent_args(opts, router)
    for vehicle_id, endpoint in zip(
        _vehicle_ids(opts.vehicles), autopilots, strict=True
    ):
        argv = mavlink_agent_command(
            sys.executable,
            vehicle_id,
            endpoint,
            opts.origin,
            zenoh_args,
            control=opts.mavlink_control,
            # a SITL binary under load can take seconds to its first heartbeat
            wait_s=60.0 if opts.backend == "arducopter" else 10.0,
        )
        children.append(spawn(f"agent-{vehicle_id}", argv, log_dir))


def _start_arducopter_agents(
    opts: DemoOptions, router: str, log_dir: Path, children: list[Child]
) -> None:
    """Start one ArduCopter SITL per vehicle, then one MAVLink agent each.

    Raises:
        RuntimeError: an instance exited or did not listen; its directory exists
            from an earlier run.
    """
    build = opts.arducopter
    assert build is not None  # DemoOptions checked it
    first = first_instance_of(opts.sitl_base_port, opts.vehicles)
    layout = get_scenario(opts.scenario).layout_m(opts.vehicles)
    homes = vehicle_homes(sitl_home(opts.origin, layout), opts.vehicles)
    params = autopilot_params(opts.mavlink_control)
    instances: list[Child] = []
    for i, home in enumerate(homes):
        workdir = log_dir / f"arducopter-{i + 1}"
        try:
            prepare_directory(workdir, build, params)
        except FileExistsError:
            raise RuntimeError(
                f"{workdir} exists: an old eeprom.bin would keep its parameters"
            ) from None
        argv = arducopter_command(build, first + i, 1 + i, home)
        child = spawn(f"arducopter-{i + 1}", argv, log_dir, cwd=workdir)
        children.append(child)
        instances.append(child)
    ports = [instance_port(first + i) for i in range(opts.vehicles)]
    print(f"waiting for {opts.vehicles} ArduCopter SITL instances ...", flush=True)
    wait_listening(instances, ports)
    _start_mavlink_agents(
        opts, router, log_dir, children, endpoints(first, opts.vehicles)
    )


def agent_commands(opts: DemoOptions, router: str) -> list[tuple[str, list[str]]]:
    """The simulated agents' processes (``backend="sim"``): name and argv each."""
    layout = get_scenario(opts.scenario).layout_m(opts.vehicles)
    common = [
        "--backend",
        "sim",
        *_zenoh_agent_args(opts, router),
        "--sim-world",
        opts.sim_world,
    ]
    exe = [sys.executable, "-m", "vehicle_agent"]
    if opts.swarm_process:
        starts: list[str] = []
        for east, north in layout:
            starts.append(f"--start-enu={east:.3f},{north:.3f}")
        return [
            (
                "agents",
                [
                    *exe,
                    "--swarm",
                    str(opts.vehicles),
                    *common,
                    *starts,
                    "--seed",
                    str(opts.seed),
                ],
            )
        ]
    return [
        (
            f"agent-uav-{i + 1:02d}",
            [
                *exe,
                "--id",
                f"uav-{i + 1:02d}",
                *common,
                f"--start-enu={east:.3f},{north:.3f}",
                "--seed",
                str(opts.seed),
            ],
        )
        for i, (east, north) in enumerate(layout)
    ]


def _status_line(service: GroundstationService, started_s: float) -> str:
    mission = service.control.current()
    phase = mission.phase if mission else MissionPhase.IDLE
    report = service.control.last_report
    states = [e.message for e in service.bus.latest_states().values()]
    tracking = sum(s.mode == FlightMode.TRACKING for s in states)
    flying = [
        s
        for s in states
        if s.mode in (FlightMode.TRACKING, FlightMode.HOLD, FlightMode.HOVER)
    ]
    min_sep = float("nan")
    if len(flying) >= 2:
        p = np.array([s.position_m[:2] for s in flying])
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        min_sep = float(np.min(d[np.triu_indices(len(flying), 1)]))
    loop = service.loop.stats()
    text = f"[{time.monotonic() - started_s:6.1f} s] {phase:<9}"
    if report is not None:
        text += (
            f" tick {loop.running_ticks:5d}  replan {report.replan_ms:5.1f} ms"
            f"  ESS {report.ess:7.1f}"
        )
    text += (
        f"  tracking {tracking}/{len(states)}  min sep {min_sep:5.2f} m"
        f"  misses {loop.deadline_misses}"
    )
    return text


def run_demo(opts: DemoOptions) -> int:
    """Run the demo; returns the process exit code."""
    log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="pi-swarm-demo-"))
    router_locator = f"tcp/{opts.host}:{opts.router_port}"
    token = secrets.token_urlsafe(16)
    children: list[Child] = []
    router = open_router(ZenohEndpoints(mode="router", listen=(router_locator,)))
    service: GroundstationService | None = None
    api: _ApiServer | None = None
    exit_code = 0
    try:
        if opts.backend == "sitl":
            _start_sitl_agents(opts, router_locator, log_dir, children)
        elif opts.backend == "arducopter":
            _start_arducopter_agents(opts, router_locator, log_dir, children)
        else:
            for name, argv in agent_commands(opts, router_locator):
                children.append(spawn(name, argv, log_dir))
        settings = GroundstationSettings(
            namespace=opts.namespace,
            mode="peer",
            connect=[router_locator],
            api_host=opts.host,
            api_port=opts.api_port,
            api_token=token,
            planner_mode=opts.planner_mode,
            planner_seed=opts.seed,
        )
        if opts.recordings_dir is not None:
            settings = settings.model_copy(
                update={"recordings_dir": opts.recordings_dir}
            )
        app = create_app(settings)
        print("warming up the planner kernels ...", flush=True)
        api = _ApiServer(app, opts.host, opts.api_port)
        api.start(timeout_s=300.0)
        service = app.state.service
        assert service is not None
        api_url = f"http://{opts.host}:{opts.api_port}"
        if not opts.headless:
            children.append(
                spawn(
                    "web",
                    [
                        sys.executable,
                        "-m",
                        "web",
                        "--host",
                        opts.host,
                        "--port",
                        str(opts.web_port),
                        "--api",
                        api_url,
                        "--namespace",
                        opts.namespace,
                        "--mode",
                        "peer",
                        "--connect",
                        router_locator,
                    ],
                    log_dir,
                )
            )
        print(f"zenoh router   {router_locator}")
        print(f"REST API       {api_url}/api/v1/health   (OpenAPI: {api_url}/docs)")
        print(f"API token      {token}")
        if not opts.headless:
            print(
                f"operator UI    http://{opts.host}:{opts.web_port}"
                "   (log in with the API token)"
            )
        print(f"process logs   {log_dir}", flush=True)
        exit_code = _fly(opts, service, children)
    except KeyboardInterrupt:
        print("\ninterrupted: landing and stopping", flush=True)
        if service is not None:
            _land(service)
    except RuntimeError as exc:
        print(f"groundstation demo: {exc}", file=sys.stderr, flush=True)
        exit_code = 1
    finally:
        if service is not None:
            _finish(opts, service)
        stop_all(children)
        if api is not None:
            api.stop()  # its lifespan closes the service
        router.close()
    return exit_code


def _fly(
    opts: DemoOptions, service: GroundstationService, children: list[Child]
) -> int:
    started_s = time.monotonic()
    deadline = started_s + 120.0
    while len(service.bus.alive_vehicles()) < opts.vehicles:
        dead = [c.name for c in children if not c.alive]
        if dead or time.monotonic() > deadline:
            print(
                f"vehicles did not come up (exited: {dead}); "
                f"alive: {service.bus.alive_vehicles()}",
                flush=True,
            )
            return 1
        time.sleep(0.2)
    time.sleep(0.5)  # first states in
    mission = service.control.start(opts.scenario, {}, None, time.monotonic())
    print(
        f"mission {mission.mission_id}: {opts.scenario} with "
        f"{len(mission.vehicles)} vehicles",
        flush=True,
    )
    running_since: float | None = None
    last_print = 0.0
    tty = sys.stdout.isatty()
    while True:
        now = time.monotonic()
        current = service.control.current()
        if current is None:
            print("\nmission ended", flush=True)
            return 1
        if current.phase == MissionPhase.RUNNING and running_since is None:
            running_since = now
        if current.phase == MissionPhase.LANDING:
            print(f"\nmission is landing: {current.reason or 'stopped'}", flush=True)
            _land(service)
            return 1
        if (
            opts.duration_s is not None
            and running_since is not None
            and now - running_since >= opts.duration_s
        ):
            break
        if now - last_print >= (0.5 if tty else 5.0):
            line = _status_line(service, started_s)
            print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
            last_print = now
        time.sleep(0.1)
    print("\nduration reached: landing", flush=True)
    _land(service)
    return 0


def _land(service: GroundstationService, timeout_s: float = 30.0) -> None:
    mission = service.control.current()
    if mission is None:
        return
    if mission.phase != MissionPhase.LANDING:
        service.control.stop(time.monotonic(), "demo finished")
    deadline = time.monotonic() + timeout_s
    while service.control.current() is not None and time.monotonic() < deadline:
        time.sleep(0.2)


def _finish(opts: DemoOptions, service: GroundstationService) -> None:
    """Print where the mission was recorded; write ``--report`` from its summary."""
    mission = service.control.last()
    if mission is None:
        return
    deadline = time.monotonic() + 10.0
    summary = service.control.summaries.get(mission.mission_id)
    while summary is None and time.monotonic() < deadline:
        time.sleep(0.1)
        summary = service.control.summaries.get(mission.mission_id)
    path: Path | None = None
    try:
        path = service.recording_path(mission.mission_id)
        _wait_finished(path.with_suffix(".json"), deadline)
    except KeyError:
        pass
    if opts.report is not None:
        report = {
            **(summary or {"mission_id": mission.mission_id, "complete": False}),
            "backend": opts.backend,
            "duration_s": opts.duration_s,
            "recording": str(path) if path is not None else None,
        }
        _write_json_atomically(opts.report, report)
        print(f"report written to {opts.report}", flush=True)
    if path is not None:
        print(f"mission recording {path}", flush=True)


def _wait_finished(sidecar: Path, deadline_s: float) -> None:
    while not sidecar.exists() and time.monotonic() < deadline_s:
        time.sleep(0.1)


def _write_json_atomically(path: Path, value: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    with partial.open("w") as f:
        json.dump(value, f, indent=2)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)
