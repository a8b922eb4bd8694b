"""Autopilots for the agent to fly: our imitation of ArduCopter or the real one.

``start_autopilots(kind, processes, count, params)`` starts one autopilot per
vehicle and returns, per vehicle, an :class:`Autopilot`: the MAVLink endpoint the
agent connects to (``tcp:127.0.0.1:PORT``), a second port for a watcher, and the
vehicle's home. The two kinds:

- ``"imitation"``: ``python -m simulator.sitl`` (``start_sitl``), one process for
  all vehicles, vehicle i on ``base + 10 i`` (several clients share a port, so the
  watcher's port is the agent's), homes 5 m apart eastwards;
- ``"arducopter"``: ArduPilot's Copter SITL binary named by ``PI_SWARM_ARDUCOPTER``
  (``shared/sitl/README.md`` beside the clone), one process per vehicle in a fresh
  directory of its own, with ``copter.parm`` (beside the binary) and the extra
  parameters appended; instance ``-I i`` serves the agent on TCP ``5760 + 10 i``
  (SERIAL0: its clock starts at the first connection) and the watcher on
  ``5762 + 10 i`` (SERIAL1, listening once SERIAL0 has been connected). Instances
  (1..199: the binary keeps ``-I`` in a byte) are drawn whose ports are free; homes
  5 m apart eastwards from CMAC, as the imitation's.

Both get the GCS failsafe on the agent's system id (``MAV_GCS_SYSID 245``,
``FS_GCS_ENABLE 5``: land); a test adds what it needs (``GUID_OPTIONS 8`` for the
attitude interface), by ArduPilot's parameter names, which the imitation takes
as its own flags. Without the binary the arducopter kind skips as a missing
optional piece (``tests/optional.py``).

:class:`AutopilotWatcher` is a pymavlink client on the watcher's port, with a
system id other than the agent's (it never beats as 245, which would keep the
GCS failsafe quiet), that records the autopilot's heartbeats (armed, mode), its
land detector (EXTENDED_SYS_STATE), height and readiness (the pre-arm checks'
health bit of SYS_STATUS, with the EKF and GPS); it reads in a thread of its own.
"""

from __future__ import annotations

import contextlib
import os
import random
import shutil
import socket
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pymavlink import mavutil

from simulator.sitl.geodetic import GeodeticPoint, enu_to_geodetic
from tests.conftest import Processes
from tests.integration.test_sitl import start_sitl
from tests.optional import skip_without

KINDS = ("imitation", "arducopter")
"""The autopilots a reference test flies."""
ARDUCOPTER_ENV = "PI_SWARM_ARDUCOPTER"
"""The path of ArduPilot's Copter SITL binary (``copter.parm`` beside it)."""

CMAC = GeodeticPoint(-35.363262, 149.165237, 584.0)
"""ArduPilot SITL's default home (CMAC), the first vehicle's home here."""
SPACING_M = 5.0
"""Vehicle i's home is ``SPACING_M * i`` east of CMAC, for both kinds [m]."""

AGENT_SYSTEM_ID = 245
"""The agent's MAVLink system id (its default), the GCS failsafe's."""
WATCHER_SYSTEM_ID = 250
"""The watcher's system id: anything but the agent's."""

BASE_PARAMS: dict[str, float] = {"MAV_GCS_SYSID": AGENT_SYSTEM_ID, "FS_GCS_ENABLE": 5}
"""Every autopilot's extra parameters: the GCS failsafe lands when the agent's
heartbeat stops."""

READY_TIMEOUT_S = 90.0
"""ArduCopter aligns its EKF and gets a 3D fix in 18-40 s on 2 cores; loaded, later."""

MAV = mavutil.mavlink
EKF_POS_HORIZ_ABS = 16
PREARM_CHECK = 0x10000000
"""MAV_SYS_STATUS_PREARM_CHECK: its health bit is set while pre-arm checks pass."""
MAV_LANDED_STATE_ON_GROUND = 1

_IMITATION_FLAGS = {
    "MAV_GCS_SYSID": "--gcs-sysid",
    "GUID_OPTIONS": "--guid-options",
    "FS_GCS_TIMEOUT": "--gcs-timeout",
    "GUID_TIMEOUT": "--guided-timeout",
}
"""ArduPilot's parameters the imitation takes, and its flag for each."""

_EXEC_IN = "import os, sys; os.chdir(sys.argv[1]); os.execv(sys.argv[2], sys.argv[2:])"
"""``Processes.start`` runs Python: this becomes the binary, in its directory, with
the same PID and session (stopped by PID as every child is)."""

_instances_given: set[int] = set()


@dataclass(frozen=True)
class Autopilot:
    """One vehicle's autopilot, as the agent and a watcher reach it."""

    kind: str
    name: str
    """Its process's name in ``Processes`` (the log is ``<name>.log``)."""
    system_id: int
    endpoint: str
    """The agent's ``--mavlink`` connection string."""
    port: int
    """The agent's TCP port (in ``endpoint``)."""
    watch_port: int
    """A second client's TCP port (ArduCopter's ports take one client each: its
    SERIAL2, ``watch_port + 1``, is left for a third)."""
    home: GeodeticPoint

    @property
    def home_text(self) -> str:
        """``LAT,LON,ALT``, as the agent's ``--origin=`` takes it."""
        h = self.home
        return f"{h.lat_deg:.7f},{h.lon_deg:.7f},{h.alt_m:.1f}"


def arducopter_binary() -> Path:
    """The ArduCopter SITL binary, or a skip for the missing optional piece."""
    value = os.environ.get(ARDUCOPTER_ENV, "")
    if not value:
        skip_without("arducopter", f"{ARDUCOPTER_ENV} is not set")
    path = Path(value)
    if not (path.is_file() and os.access(path, os.X_OK)):
        skip_without("arducopter", f"{ARDUCOPTER_ENV}={value} is not an executable")
    if not (path.parent / "copter.parm").is_file():
        skip_without("arducopter", f"no copter.parm beside {path}")
    return path.resolve()


def homes(count: int) -> list[GeodeticPoint]:
    """Each vehicle's home: ``SPACING_M`` apart eastwards from CMAC."""
    return [enu_to_geodetic(CMAC, SPACING_M * i, 0.0, 0.0) for i in range(count)]


def start_autopilots(
    kind: str,
    processes: Processes,
    count: int = 1,
    params: Mapping[str, float] | None = None,
) -> list[Autopilot]:
    """Start ``count`` vehicles' autopilots of ``kind``; see the module docstring.

    Args:
        kind: ``"imitation"`` or ``"arducopter"`` (skips without the binary).
        processes: the test's children (logs in its tmp dir, stopped by PID).
        count: vehicles, system ids 1..count.
        params: ArduPilot parameters beyond :data:`BASE_PARAMS` (they win).
    """
    merged = {**BASE_PARAMS, **(params or {})}
    if kind == "imitation":
        return _start_imitation(processes, count, merged)
    if kind == "arducopter":
        return _start_arducopter(processes, count, merged)
    raise ValueError(f"unknown autopilot kind {kind!r}: {KINDS}")


def _start_imitation(
    processes: Processes, count: int, params: Mapping[str, float]
) -> list[Autopilot]:
    flags: list[str] = []
    for name, value in params.items():
        if name == "FS_GCS_ENABLE":
            if int(value) == 0:
                flags.append("--no-gcs-failsafe")
            elif int(value) != 5:
                raise ValueError("the imitation flies FS_GCS_ENABLE 0 or 5 (land)")
        elif name in _IMITATION_FLAGS:
            flags += [_IMITATION_FLAGS[name], f"{value:g}"]
        else:
            raise ValueError(f"the imitation does not take parameter {name}")
    home = CMAC
    base = start_sitl(
        processes,
        count,
        f"--home={home.lat_deg},{home.lon_deg},{home.alt_m}",
        "--spacing",
        f"{SPACING_M:g}",
        "--gps-fix",
        "0.5",
        "--ekf-settle",
        "0.5",
        *flags,
    )
    return [
        Autopilot(
            kind="imitation",
            name="sitl",
            system_id=1 + i,
            endpoint=f"tcp:127.0.0.1:{base + 10 * i}",
            port=base + 10 * i,
            watch_port=base + 10 * i,
            home=h,
        )
        for i, h in enumerate(homes(count))
    ]


def _ports_free(instance: int) -> bool:
    """Whether instance ``instance``'s TCP (5760, 5762, 5763 + 10 i) and UDP
    (RC input, 5501 + 10 i) ports are free now."""
    tcp = [5760 + 10 * instance + k for k in (0, 2, 3)]
    udp = [5501 + 10 * instance]
    try:
        for port, kind in [(p, socket.SOCK_STREAM) for p in tcp] + [
            (p, socket.SOCK_DGRAM) for p in udp
        ]:
            with socket.socket(socket.AF_INET, kind) as s:
                s.bind(("0.0.0.0", port))
    except OSError:
        return False
    return True


def _free_instance() -> int:
    """An instance number not handed out before whose ports are free (drawn at
    random, so parallel runs seldom pick the same; the binary keeps ``-I`` in a
    byte, and 0 is left to a user's own SITL on 5760)."""
    candidates = [i for i in range(1, 200) if i not in _instances_given]
    random.shuffle(candidates)
    for instance in candidates:
        if _ports_free(instance):
            _instances_given.add(instance)
            return instance
    raise RuntimeError("no ArduCopter SITL instance with free ports")


def _start_arducopter(
    processes: Processes, count: int, params: Mapping[str, float]
) -> list[Autopilot]:
    binary = arducopter_binary()
    parm = binary.parent / "copter.parm"
    autopilots = []
    for i, home in enumerate(homes(count)):
        instance = _free_instance()
        system_id = 1 + i
        name = f"arducopter-{system_id}"
        workdir = processes.log_dir / name
        workdir.mkdir()
        shutil.copy(parm, workdir / "copter.parm")
        with (workdir / "copter.parm").open("a") as f:
            f.write("\n# the test's own\n")
            for key, value in params.items():
                f.write(f"{key} {value:g}\n")
        processes.start(
            name,
            "-c",
            _EXEC_IN,
            str(workdir),
            str(binary),
            "--model",
            "+",
            "--speedup",
            "1",
            "--defaults",
            "copter.parm",
            "-I",
            str(instance),
            "--sysid",
            str(system_id),
            f"--home={home.lat_deg:.7f},{home.lon_deg:.7f},{home.alt_m:.1f},0",
        )
        port = 5760 + 10 * instance
        autopilots.append(
            Autopilot(
                kind="arducopter",
                name=name,
                system_id=system_id,
                endpoint=f"tcp:127.0.0.1:{port}",
                port=port,
                watch_port=port + 2,
                home=home,
            )
        )
    return autopilots


class AutopilotWatcher:
    """A pymavlink client of one autopilot on its watcher's port; see the module
    docstring.

    Args:
        autopilot: whom to watch.
        heartbeat_hz: beat as a MAV_TYPE_GCS of ``system_id`` at this rate (None:
            silent). Never as the agent's id: that would keep the failsafe quiet.
        system_id: the watcher's own system id.
        connect_timeout_s: how long the port may take to listen (ArduCopter's
            SERIAL1 opens once the agent has connected to SERIAL0).
    """

    STREAMS_HZ: ClassVar[dict[int, float]] = {
        MAV.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
        MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 2.0,
        MAV.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
        MAV.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
        MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
        MAV.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    }
    """What it asks for: the agent's own rates, so that an autopilot that keeps
    one rate per vehicle (not per link) streams the agent as it asked."""

    def __init__(
        self,
        autopilot: Autopilot,
        heartbeat_hz: float | None = None,
        system_id: int = WATCHER_SYSTEM_ID,
        connect_timeout_s: float = 30.0,
    ) -> None:
        if system_id == AGENT_SYSTEM_ID:
            raise ValueError("a watcher with the agent's system id hides its death")
        self.autopilot = autopilot
        self.heartbeat_hz = heartbeat_hz
        self._lock = threading.Lock()
        self.latest: dict[str, Any] = {}
        self.heartbeats: list[tuple[float, bool, int]] = []
        """(monotonic time, armed, custom_mode) of every autopilot heartbeat."""
        self.landed_states: list[tuple[float, int]] = []
        self.texts: list[tuple[float, str]] = []
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                with socket.create_connection(
                    ("127.0.0.1", autopilot.watch_port), timeout=1.0
                ):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.m: Any = mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{autopilot.watch_port}",
            source_system=system_id,
            source_component=MAV.MAV_COMP_ID_MISSIONPLANNER,
            autoreconnect=False,
            dialect="ardupilotmega",
        )
        self._stop = threading.Event()
        self._requested_s = -1.0e9
        self._beat_s = -1.0e9
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        with contextlib.suppress(Exception):
            self.m.close()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._step()
        except Exception:  # the autopilot went away: nothing more to see
            return

    def _step(self) -> None:
        now = time.monotonic()
        if self.heartbeat_hz and now - self._beat_s >= 1.0 / self.heartbeat_hz:
            self._beat_s = now
            self.m.mav.heartbeat_send(
                MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )
        if now - self._requested_s > 5.0 and (
            "EXTENDED_SYS_STATE" not in self.latest
            or "GLOBAL_POSITION_INT" not in self.latest
        ):
            self._requested_s = now
            for msg_id, rate_hz in self.STREAMS_HZ.items():
                self.m.mav.command_long_send(
                    self.autopilot.system_id,
                    MAV.MAV_COMP_ID_AUTOPILOT1,
                    MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                    0,
                    msg_id,
                    1.0e6 / rate_hz,
                    0,
                    0,
                    0,
                    0,
                    0,
                )
        msg = self.m.recv_match(blocking=True, timeout=0.05)
        while msg is not None:
            self._remember(msg, time.monotonic())
            msg = self.m.recv_match(blocking=False)

    def _remember(self, msg: Any, now: float) -> None:
        if (
            msg.get_srcSystem() != self.autopilot.system_id
            or msg.get_srcComponent() != MAV.MAV_COMP_ID_AUTOPILOT1
        ):
            return  # the agent's and the watcher's own, routed by ArduPilot
        kind = msg.get_type()
        with self._lock:
            self.latest[kind] = msg
            if kind == "HEARTBEAT":
                armed = bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
                self.heartbeats.append((now, armed, int(msg.custom_mode)))
            elif kind == "EXTENDED_SYS_STATE":
                self.landed_states.append((now, int(msg.landed_state)))
            elif kind == "STATUSTEXT":
                self.texts.append((now, str(msg.text)))

    # ------------------------------------------------------------ reading

    def ready(self) -> bool:
        """Ready to arm: the pre-arm checks pass (SYS_STATUS), the EKF has an
        absolute position and the GPS a 3D fix."""
        with self._lock:
            sys_status = self.latest.get("SYS_STATUS")
            ekf = self.latest.get("EKF_STATUS_REPORT")
            gps = self.latest.get("GPS_RAW_INT")
        return (
            sys_status is not None
            and ekf is not None
            and gps is not None
            and bool(sys_status.onboard_control_sensors_present & PREARM_CHECK)
            and bool(sys_status.onboard_control_sensors_health & PREARM_CHECK)
            and bool(ekf.flags & EKF_POS_HORIZ_ABS)
            and gps.fix_type >= 3
        )

    def armed(self) -> bool | None:
        with self._lock:
            return self.heartbeats[-1][1] if self.heartbeats else None

    def height_m(self) -> float | None:
        """Height above home (GLOBAL_POSITION_INT.relative_alt) [m]."""
        with self._lock:
            gp = self.latest.get("GLOBAL_POSITION_INT")
        return None if gp is None else gp.relative_alt / 1000.0

    def first_mode_after(self, custom_mode: int, since_s: float) -> float | None:
        """When a heartbeat first said ``custom_mode`` at or after ``since_s``."""
        with self._lock:
            return next(
                (t for t, _, m in self.heartbeats if t >= since_s and m == custom_mode),
                None,
            )

    def down_after(self, since_s: float) -> float | None:
        """When the vehicle was first on the ground and disarmed after ``since_s``:
        a heartbeat without the armed bit, or the land detector's ON_GROUND."""
        with self._lock:
            times = [t for t, armed, _ in self.heartbeats if t >= since_s and not armed]
            times += [
                t
                for t, state in self.landed_states
                if t >= since_s and state == MAV_LANDED_STATE_ON_GROUND
            ]
        return min(times) if times else None

    def texts_since(self, since_s: float) -> list[str]:
        with self._lock:
            return [text for t, text in self.texts if t >= since_s]

    def describe(self) -> str:
        """What it saw last, for a failure's message."""
        with self._lock:
            hb = self.heartbeats[-1] if self.heartbeats else None
            landed = self.landed_states[-1][1] if self.landed_states else None
            texts = [text for _, text in self.texts[-8:]]
            sys_status = self.latest.get("SYS_STATUS")
            ekf = self.latest.get("EKF_STATUS_REPORT")
            gps = self.latest.get("GPS_RAW_INT")
        prearm = None
        if sys_status is not None:
            prearm = bool(sys_status.onboard_control_sensors_health & PREARM_CHECK)
        return (
            f"heartbeat (armed, mode) {hb and hb[1:]}, landed_state {landed}, "
            f"height {self.height_m()} m, pre-arm checks pass {prearm}, "
            f"ekf flags {ekf and ekf.flags}, gps fix {gps and gps.fix_type}, "
            f"texts {texts}"
        )


__all__ = [
    "AGENT_SYSTEM_ID",
    "ARDUCOPTER_ENV",
    "CMAC",
    "KINDS",
    "READY_TIMEOUT_S",
    "Autopilot",
    "AutopilotWatcher",
    "arducopter_binary",
    "homes",
    "start_autopilots",
]
