"""The whole system started with its real commands on a ``Topology``.

The deployment is written by ``groundstation deploy init`` (per-process
credentials, access control per vehicle, default deny), and every process runs
with nothing but its own generated config: hosts ``router`` runs ``groundstation
router --zenoh-config router.json5``; ``gs`` runs ``groundstation serve
--zenoh-config groundstation.json5`` (its API on the host's own 127.0.0.1);
``agents`` runs ``vehicle_agent --id uav-01`` and ``--id uav-02``, each with its
own ``agent-<id>.json5``; ``solo`` runs ``uav-03``, alone in its namespace so that
its link can be cut without touching the others'. Every Zenoh session is a client
of the one router, as the configs say (no ``--mode``, no ``--connect``).

The API is reached with ``Topology.http`` (curl inside ``gs``). What the agents
did is read from their logs (``agent_log``): a cut link keeps their states from
the ground station, so their own log is the only witness of a hold or a landing
during the fault. Log times are the agents' wall clock, the same machine's as the
test's ``time.time()``.
"""

import datetime as dt
import re
import secrets
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.scenarios.holding import takeoff_layout_m
from tests.integration.netns.topology import Response, Topology

PYTHON = sys.executable
ZENOH_PORT = 7447
API_PORT = 8000
IDS = ("uav-01", "uav-02", "uav-03")
SOLO = "uav-03"
HOSTS = ("gs", "agents", "solo", "gs2")
"""``gs2`` holds the hot standby's ground station when a test starts one."""

_LINE = re.compile(
    r"^(?P<stamp>\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) \w+ [\w.]+: "
    r"(?P<vid>[\w-]+): (?P<what>.*)$"
)
_MODE = re.compile(r"^mode (?P<old>\w+) -> (?P<new>\w+) \((?P<why>.*)\)$")
_FAILSAFE = re.compile(r"^failsafe (?P<verb>entered|left): (?P<failsafe>\w+)")


@dataclass(frozen=True)
class ModeChange:
    wall_s: float
    vehicle_id: str
    old: str
    new: str
    why: str


@dataclass(frozen=True)
class FailsafeChange:
    wall_s: float
    vehicle_id: str
    entered: bool
    failsafe: str


@dataclass
class AgentLog:
    modes: list[ModeChange] = field(default_factory=list)
    failsafes: list[FailsafeChange] = field(default_factory=list)

    def modes_of(self, vehicle_id: str, since_s: float = 0.0) -> list[ModeChange]:
        return [
            m for m in self.modes if m.vehicle_id == vehicle_id and m.wall_s >= since_s
        ]

    def entered(self, vehicle_id: str, since_s: float = 0.0) -> dict[str, float]:
        """Failsafe -> the first time it was entered since ``since_s``."""
        out: dict[str, float] = {}
        for f in self.failsafes:
            if f.vehicle_id == vehicle_id and f.entered and f.wall_s >= since_s:
                out.setdefault(f.failsafe, f.wall_s)
        return out

    def mode_at(self, vehicle_id: str, wall_s: float) -> str | None:
        mode = None
        for m in self.modes:
            if m.vehicle_id == vehicle_id and m.wall_s <= wall_s:
                mode = m.new
        return mode


def parse_agent_log(text: str) -> AgentLog:
    out = AgentLog()
    for line in text.splitlines():
        match = _LINE.match(line)
        if match is None:
            continue
        stamp = dt.datetime.strptime(match["stamp"], "%Y-%m-%d %H:%M:%S,%f")
        wall_s = stamp.timestamp()
        vid, what = match["vid"], match["what"]
        if (m := _MODE.match(what)) is not None:
            out.modes.append(ModeChange(wall_s, vid, m["old"], m["new"], m["why"]))
        elif (f := _FAILSAFE.match(what)) is not None:
            out.failsafes.append(
                FailsafeChange(wall_s, vid, f["verb"] == "entered", f["failsafe"])
            )
    return out


@dataclass(frozen=True)
class Sample:
    """One GET /vehicles answer, by vehicle id, with the wall time it was asked."""

    wall_s: float
    vehicles: dict[str, dict[str, Any]]


class Swarm:
    """Router, ground station and three agents on a ``Topology``."""

    def __init__(
        self,
        topo: Topology,
        tmp: Path,
        shards: tuple[str, ...] = (),
        spare: tuple[str, ...] = (),
    ) -> None:
        """``shards``: planner shards of the deployment (``deploy init --shards``),
        each run by ``start_shard`` in host ``shard-<name>``. ``spare``: more
        vehicles in the deployment (their own credentials and rules) that
        ``start_agents`` does not start."""
        self.topo = topo
        self.tmp = tmp
        self.locator = f"tcp/{topo.addr('router')}:{ZENOH_PORT}"
        self.api = f"http://127.0.0.1:{API_PORT}"
        self.token_file = tmp / "api-token"
        self.env_token = secrets.token_urlsafe(16)
        self.site = tmp / "site"
        subprocess.run(
            [
                PYTHON, "-m", "groundstation", "deploy", "init", str(self.site),
                "--vehicles", ",".join((*IDS, *spare)),
                "--router-endpoint", self.locator, "--listen", self.locator,
                "--standby", "--insecure-usrpwd",
                *(["--shards", ",".join(shards)] if shards else []),
            ],
            check=True,
            capture_output=True,
        )  # fmt: skip
        self.samples: list[Sample] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._poller: threading.Thread | None = None

    # ------------------------------------------------------------ processes

    def start_router(self) -> Any:
        return self.topo.start(
            "router",
            "router",
            PYTHON, "-m", "groundstation", "router",
            "--zenoh-config", str(self.site / "router.json5"),
        )  # fmt: skip

    def start_gs(
        self,
        *,
        token_file: bool = False,
        standby: bool = False,
        planner_shards: bool = False,
    ) -> Any:
        """``serve`` with the token in ``GS_API_TOKEN``, or (``token_file``) kept in
        ``GS_API_TOKEN_FILE``: read from it, or generated and written there once.

        ``standby``: the second ground station, in ``gs2`` with the standby's
        config and instance id ``gs-standby`` (the first is ``gs-main``).
        ``planner_shards``: ``GS_PLANNER_SHARDS=1`` (plan in the shards)."""
        env: dict[str, str | None] = {"GS_API_TOKEN_FILE": None, "GS_API_TOKEN": None}
        if token_file:
            env["GS_API_TOKEN_FILE"] = str(self.token_file)
        else:
            env["GS_API_TOKEN"] = self.env_token
        host, config = (
            ("gs2", "groundstation-standby") if standby else ("gs", "groundstation")
        )
        env["GS_INSTANCE_ID"] = "gs-standby" if standby else "gs-main"
        if planner_shards:
            env["GS_PLANNER_SHARDS"] = "1"
        return self.topo.start(
            host,
            host,
            PYTHON, "-m", "groundstation", "serve",
            "--zenoh-config", str(self.site / f"{config}.json5"),
            "--port", str(API_PORT),
            env=env,
        )  # fmt: skip

    def start_shard(self, shard: str) -> Any:
        """``planner-shard --shard S`` in host ``shard-S``, its log ``shard-S``."""
        name = f"shard-{shard}"
        return self.topo.start(
            name,
            name,
            PYTHON, "-m", "groundstation", "planner-shard", "--shard", shard,
            "--zenoh-config", str(self.site / f"planner-shard-{shard}.json5"),
        )  # fmt: skip

    def start_agents(self) -> list[Any]:
        layout = takeoff_layout_m(len(IDS))
        agents = []
        for vehicle_id, (east, north) in zip(IDS, layout, strict=True):
            host = "solo" if vehicle_id == SOLO else "agents"
            config = self.site / f"agent-{vehicle_id}.json5"
            argv = [
                PYTHON, "-m", "vehicle_agent", "--id", vehicle_id,
                "--zenoh-config", str(config),
                "--backend", "sim", "--sim-world", "ideal", "--seed", "0",
                f"--start-enu={east:.2f},{north:.2f}",
            ]  # fmt: skip
            agents.append(self.topo.start(host, host, *argv))
        return agents

    def start_all(self, *, token_file: bool = False) -> None:
        self.start_router()
        self.start_agents()
        self.start_gs(token_file=token_file)

    def agent_log(self) -> AgentLog:
        return parse_agent_log(self.topo.log("agents") + "\n" + self.topo.log("solo"))

    # ------------------------------------------------------------------- api

    @property
    def token(self) -> str:
        if self.token_file.exists():
            return self.token_file.read_text().strip()
        return self.env_token

    def get(self, path: str, host: str = "gs") -> Response:
        return self.topo.http(host, "GET", self.api + path)

    def post(
        self, path: str, body: Any = None, token: str | None = None, host: str = "gs"
    ) -> Response:
        return self.topo.http(
            host,
            "POST",
            self.api + path,
            token=self.token if token is None else token,
            body=body,
        )

    def vehicles(self) -> dict[str, dict[str, Any]]:
        r = self.get("/api/v1/vehicles")
        if r.status != 200 or not isinstance(r.body, list):
            return {}
        return {v["vehicle_id"]: v for v in r.body}

    def api_ready(self) -> bool:
        r = self.get("/api/v1/health")
        return (
            r.status == 200
            and isinstance(r.body, dict)
            and r.body.get("status") == "ok"
            and r.body.get("vehicles_alive") == len(IDS)
        )

    def modes(self) -> dict[str, str | None]:
        return {v: s.get("mode") for v, s in self.vehicles().items()}

    def all_tracking(self, ids: tuple[str, ...] = IDS) -> bool:
        vehicles = self.vehicles()
        return all(
            v in vehicles
            and vehicles[v]["mode"] == "tracking"
            and vehicles[v]["alive"]
            and (vehicles[v]["state_age_s"] or 99.0) < 1.0
            for v in ids
        )

    def mission_phase(self, host: str = "gs") -> str | None:
        r = self.get("/api/v1/missions/current", host)
        if r.status != 200 or not isinstance(r.body, dict):
            return None
        phase = r.body.get("phase")
        return str(phase) if phase is not None else None

    def start_mission(self) -> Response:
        return self.post("/api/v1/missions", {"scenario": "holding"})

    # ---------------------------------------------------------------- poller

    def start_polling(self, period_s: float = 0.25) -> None:
        """Record GET /vehicles every ``period_s`` into ``samples``."""

        def poll() -> None:
            while not self._stop.is_set():
                t = time.time()
                vehicles = self.vehicles()
                if vehicles:
                    with self._lock:
                        self.samples.append(Sample(t, vehicles))
                self._stop.wait(max(0.0, period_s - (time.time() - t)))

        self._poller = threading.Thread(target=poll, name="vehicles-poll", daemon=True)
        self._poller.start()

    def samples_between(self, start_s: float, end_s: float) -> list[Sample]:
        with self._lock:
            return [s for s in self.samples if start_s <= s.wall_s <= end_s]

    def __enter__(self) -> "Swarm":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_polling()

    def stop_polling(self) -> None:
        self._stop.set()
        if self._poller is not None:
            self._poller.join(10)
