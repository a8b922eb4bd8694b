"""Autopilots for the agent to fly: our imitation of ArduCopter or the real one.

``start_autopilots(kind, processes, count, params)`` starts one autopilot per
vehicle and returns, per vehicle, an :class:`Autopilot`: the MAVLink endpoint the
agent connects to (``tcp:127.0.0.1:PORT``), a second port for a watcher, and the
vehicle's home. The two kinds:

- ``"imitation"``: ``python -m simulator.sitl`` (``start_sitl``), one process for
  all vehicles, vehicle i on ``base + 10 i`` (several clients share a port, so the
  watcher's port and the spare one are the agent's), homes 5 m apart eastwards;
- ``"arducopter"``: ArduPilot's Copter SITL binary named by ``PI_SWARM_ARDUCOPTER``
  (``shared/sitl/README.md`` beside the clone), one process per vehicle in a fresh
  directory of its own, with ``copter.parm`` (beside the binary) and the extra
  parameters appended; instance ``-I i`` serves the agent on TCP ``5760 + 10 i``
  (SERIAL0: its clock starts at the first connection) and the watcher on
  ``5762 + 10 i`` (SERIAL1, listening once SERIAL0 has been connected), with
  ``5763 + 10 i`` (SERIAL2) spare for a third client and the pilot's sticks on UDP
  ``5501 + 10 i`` (SITL's RC input: 8 or 16 little-endian PWM values, 0 leaves a
  channel as it was; by default the throttle stick is low, 1000). Instances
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
health bit of SYS_STATUS, with the EKF and GPS); it reads in a thread of its own,
and sends what a test asks (a pilot's mode switch) from it.

:class:`ForeignSystem` is another vehicle's autopilot, as a misconfigured radio
network would put it on the link: a pymavlink client on the spare port that
claims a system id of its own. :func:`centre_sticks` gives ArduCopter's SITL a
pilot who holds the sticks centred.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import queue
import random
import socket
import struct
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pymavlink import mavutil

from groundstation.demo_arducopter import (
    ArducopterBuild,
    arducopter_command,
    prepare_directory,
)
from groundstation.demo_sitl import Wgs84Point
from simulator.sitl.geodetic import GeodeticPoint, enu_to_geodetic, geodetic_to_enu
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
    """A second client's TCP port (ArduCopter's ports take one client each)."""
    spare_port: int
    """A third client's TCP port (ArduCopter's SERIAL2, ``watch_port + 1``)."""
    home: GeodeticPoint
    rc_port: int | None = None
    """SITL's UDP RC input (ArduCopter's; the imitation has no pilot's sticks)."""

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
    try:
        return ArducopterBuild.find(Path(value)).binary
    except ValueError as exc:
        skip_without("arducopter", f"{ARDUCOPTER_ENV}={value}: {exc}")


def homes(count: int) -> list[GeodeticPoint]:
    """Each vehicle's home: ``SPACING_M`` apart eastwards from CMAC."""
    return [enu_to_geodetic(CMAC, SPACING_M * i, 0.0, 0.0) for i in range(count)]


def start_autopilots(
    kind: str,
    processes: Processes,
    count: int = 1,
    params: Mapping[str, float] | None = None,
    serials: bool = False,
) -> list[Autopilot]:
    """Start ``count`` vehicles' autopilots of ``kind``; see the module docstring.

    Args:
        kind: ``"imitation"`` or ``"arducopter"`` (skips without the binary).
        processes: the test's children (logs in its tmp dir, stopped by PID).
        count: vehicles, system ids 1..count.
        params: ArduPilot parameters beyond :data:`BASE_PARAMS` (they win).
        serials: the imitation serves SERIAL1 and SERIAL2 too, as ArduCopter
            does (``--serial-ports 3``): its watcher's and spare ports are then
            those, ``port + 2`` and ``port + 3``, as ArduCopter's (where signing
            is enforced, unlike on SERIAL0).
    """
    merged = {**BASE_PARAMS, **(params or {})}
    if kind == "imitation":
        return _start_imitation(processes, count, merged, serials)
    if kind == "arducopter":
        return _start_arducopter(processes, count, merged)
    raise ValueError(f"unknown autopilot kind {kind!r}: {KINDS}")


def _start_imitation(
    processes: Processes,
    count: int,
    params: Mapping[str, float],
    serials: bool = False,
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
        serial_ports=3 if serials else 1,
    )
    serial1, serial2 = (2, 3) if serials else (0, 0)
    return [
        Autopilot(
            kind="imitation",
            name="sitl",
            system_id=1 + i,
            endpoint=f"tcp:127.0.0.1:{base + 10 * i}",
            port=base + 10 * i,
            watch_port=base + 10 * i + serial1,
            spare_port=base + 10 * i + serial2,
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


def free_instances(count: int) -> int:
    """The first of ``count`` consecutive instances not handed out before whose
    ports are free (``groundstation demo --backend arducopter`` numbers its
    vehicles' instances from one)."""
    firsts = list(range(1, 200 - count + 1))
    random.shuffle(firsts)
    for first in firsts:
        block = range(first, first + count)
        if not _instances_given.intersection(block) and all(map(_ports_free, block)):
            _instances_given.update(block)
            return first
    raise RuntimeError(f"no {count} consecutive ArduCopter SITL instances free")


def _start_arducopter(
    processes: Processes, count: int, params: Mapping[str, float]
) -> list[Autopilot]:
    build = ArducopterBuild.find(arducopter_binary())
    autopilots = []
    for i, home in enumerate(homes(count)):
        instance = _free_instance()
        system_id = 1 + i
        name = f"arducopter-{system_id}"
        workdir = processes.log_dir / name
        prepare_directory(workdir, build, params)
        point = Wgs84Point(home.lat_deg, home.lon_deg, home.alt_m)
        argv = arducopter_command(build, instance, system_id, point)
        processes.start(name, "-c", _EXEC_IN, str(workdir), *argv)
        port = 5760 + 10 * instance
        autopilots.append(
            Autopilot(
                kind="arducopter",
                name=name,
                system_id=system_id,
                endpoint=f"tcp:127.0.0.1:{port}",
                port=port,
                watch_port=port + 2,
                spare_port=port + 3,
                home=home,
                rc_port=5501 + 10 * instance,
            )
        )
    return autopilots


def _connect(port: int, system_id: int, component_id: int, timeout_s: float) -> Any:
    """A pymavlink connection to the autopilot's TCP ``port`` once it listens."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1.0):
                break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    return mavutil.mavlink_connection(
        f"tcp:127.0.0.1:{port}",
        source_system=system_id,
        source_component=component_id,
        autoreconnect=False,
        dialect="ardupilotmega",
    )


def centre_sticks(autopilot: Autopilot) -> None:
    """The pilot's roll, pitch, throttle and yaw sticks centred (1500), the other
    channels as they were: what a pilot holds when switching to LOITER, which
    would descend on SITL's default low throttle. The imitation has no sticks."""
    if autopilot.rc_port is None:
        return
    packet = struct.pack("<8H", 1500, 1500, 1500, 1500, 0, 0, 0, 0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _ in range(3):  # UDP: one of them arrives
            s.sendto(packet, ("127.0.0.1", autopilot.rc_port))
            time.sleep(0.05)


class AutopilotWatcher:
    """A pymavlink client of one autopilot on its watcher's port; see the module
    docstring.

    Args:
        autopilot: whom to watch.
        heartbeat_hz: beat as a MAV_TYPE_GCS of ``system_id`` at this rate (None:
            silent). Never as the agent's id: that would keep the failsafe quiet.
        system_id: the watcher's own system id.
        streams_hz: rates by message id beyond :attr:`STREAMS_HZ` (they win),
            e.g. heartbeats at 10 Hz to time a disarm.
        connect_timeout_s: how long the port may take to listen (ArduCopter's
            SERIAL1 opens once the agent has connected to SERIAL0).
        port: the port to watch on (default ``autopilot.watch_port``).
        signing_key: sign what it sends with this MAVLink 2 key (it reads
            everything, signed or not), as an operator's GCS holding the key.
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
        streams_hz: Mapping[int, float] | None = None,
        port: int | None = None,
        signing_key: bytes | None = None,
    ) -> None:
        if system_id == AGENT_SYSTEM_ID:
            raise ValueError("a watcher with the agent's system id hides its death")
        self.autopilot = autopilot
        self.heartbeat_hz = heartbeat_hz
        self.system_id = system_id
        self.streams_hz = {**self.STREAMS_HZ, **(streams_hz or {})}
        self._lock = threading.Lock()
        self.latest: dict[str, Any] = {}
        self.heartbeats: list[tuple[float, bool, int]] = []
        """(monotonic time, armed, custom_mode) of every autopilot heartbeat."""
        self.landed_states: list[tuple[float, int]] = []
        self.texts: list[tuple[float, str]] = []
        self.acks: list[tuple[float, int, int]] = []
        """(monotonic time, command, result) of the acks addressed to the watcher."""
        self.foreign: dict[int, set[str]] = {}
        """The message types seen per other system id (routed by the autopilot)."""
        self._outbox: queue.SimpleQueue[Callable[[Any], None]] = queue.SimpleQueue()
        self.m: Any = _connect(
            autopilot.watch_port if port is None else port,
            system_id,
            MAV.MAV_COMP_ID_MISSIONPLANNER,
            connect_timeout_s,
        )
        self._signing_key = signing_key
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
        if self._signing_key is not None and self.m.mav.signing.secret_key is None:
            # (again) after pymavlink's switch to MAVLink 2, which replaces its
            # encoder at the first MAVLink 2 byte heard
            self.m.setup_signing(
                self._signing_key,
                sign_outgoing=True,
                allow_unsigned_callback=lambda mav, msg_id: True,
            )
        while not self._outbox.empty():
            self._outbox.get()(self.m.mav)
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
            for msg_id, rate_hz in self.streams_hz.items():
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
        kind = msg.get_type()
        if (
            msg.get_srcSystem() != self.autopilot.system_id
            or msg.get_srcComponent() != MAV.MAV_COMP_ID_AUTOPILOT1
        ):
            # the agent's and other systems', routed by ArduPilot
            with self._lock:
                self.foreign.setdefault(msg.get_srcSystem(), set()).add(kind)
            return
        with self._lock:
            self.latest[kind] = msg
            if kind == "HEARTBEAT":
                armed = bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
                self.heartbeats.append((now, armed, int(msg.custom_mode)))
            elif kind == "EXTENDED_SYS_STATE":
                self.landed_states.append((now, int(msg.landed_state)))
            elif kind == "STATUSTEXT":
                self.texts.append((now, str(msg.text)))
            elif kind == "COMMAND_ACK" and msg.target_system == self.system_id:
                self.acks.append((now, int(msg.command), int(msg.result)))

    # ------------------------------------------------------------ sending

    def set_mode(self, custom_mode: int) -> float:
        """Switch the autopilot to ``custom_mode`` (MAV_CMD_DO_SET_MODE), as a
        pilot's ground station does; when it was queued (the ack: :meth:`ack`)."""
        target = self.autopilot.system_id
        self._outbox.put(
            lambda mav: mav.command_long_send(
                target,
                MAV.MAV_COMP_ID_AUTOPILOT1,
                MAV.MAV_CMD_DO_SET_MODE,
                0,
                MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                custom_mode,
                0,
                0,
                0,
                0,
                0,
            )
        )
        return time.monotonic()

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

    def heartbeats_since(self, since_s: float) -> list[tuple[float, bool, int]]:
        """(time, armed, custom_mode) of the heartbeats at or after ``since_s``."""
        with self._lock:
            return [h for h in self.heartbeats if h[0] >= since_s]

    def heartbeat_period_s(self) -> float | None:
        """The median interval of the last ten heartbeats [s]."""
        with self._lock:
            times = [t for t, _, _ in self.heartbeats[-11:]]
        gaps = sorted(b - a for a, b in itertools.pairwise(times))
        return gaps[len(gaps) // 2] if gaps else None

    def first_disarmed_after(self, since_s: float) -> float | None:
        """When a heartbeat first had the armed bit clear at or after ``since_s``."""
        with self._lock:
            return next(
                (t for t, armed, _ in self.heartbeats if t >= since_s and not armed),
                None,
            )

    def ack(self, command: int, since_s: float) -> int | None:
        """The result of the first ack to the watcher for ``command`` since then."""
        with self._lock:
            return next(
                (r for t, c, r in self.acks if t >= since_s and c == command), None
            )

    def position_enu_m(self) -> tuple[float, float, float] | None:
        """East, north of home and height above it (GLOBAL_POSITION_INT) [m]: the
        agent's frame, whose origin is the autopilot's home."""
        with self._lock:
            gp = self.latest.get("GLOBAL_POSITION_INT")
        if gp is None:
            return None
        home = self.autopilot.home
        point = GeodeticPoint(gp.lat / 1.0e7, gp.lon / 1.0e7, home.alt_m)
        east, north, _ = geodetic_to_enu(home, point)
        return (east, north, gp.relative_alt / 1000.0)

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


class ForeignSystem:
    """Another vehicle's autopilot on the link (system ``system_id``, component 1),
    on the autopilot's spare port: for ``duration_s`` at ``rate_hz`` it sends what
    would mislead a link that is not pinned to its autopilot, in a thread of its
    own (and reads, so the autopilot never waits on it):

    - HEARTBEAT: a quadrotor ArduPilot, disarmed, in LAND (custom mode 9);
    - LOCAL_POSITION_NED: ``offset_m`` north of the EKF origin, at 3 m;
    - COMMAND_ACK: MAV_CMD_NAV_LAND and MAV_CMD_COMPONENT_ARM_DISARM accepted,
      addressed to the agent (routed to it by ArduPilot, which knows its port).
    """

    LAND = 9

    def __init__(
        self,
        autopilot: Autopilot,
        system_id: int = 77,
        rate_hz: float = 5.0,
        duration_s: float = 5.0,
        offset_m: float = 50.0,
    ) -> None:
        if system_id in (autopilot.system_id, AGENT_SYSTEM_ID, WATCHER_SYSTEM_ID):
            raise ValueError(f"system id {system_id} is taken on this link")
        self.rate_hz = rate_hz
        self.duration_s = duration_s
        self.offset_m = offset_m
        self.sent = 0
        self.m: Any = _connect(
            autopilot.spare_port, system_id, MAV.MAV_COMP_ID_AUTOPILOT1, 30.0
        )
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def running(self) -> bool:
        return self._thread.is_alive()

    def close(self) -> None:
        self._thread.join(self.duration_s + 5.0)
        with contextlib.suppress(Exception):
            self.m.close()

    def _send_all(self, boot_ms: int) -> None:
        mav = self.m.mav
        mav.heartbeat_send(
            MAV.MAV_TYPE_QUADROTOR,
            MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
            MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,  # the armed flag clear
            self.LAND,
            MAV.MAV_STATE_STANDBY,
        )
        mav.local_position_ned_send(boot_ms, self.offset_m, 0.0, -3.0, 0, 0, 0)
        for command in (MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_COMPONENT_ARM_DISARM):
            mav.command_ack_send(
                command,
                MAV.MAV_RESULT_ACCEPTED,
                0,
                0,
                AGENT_SYSTEM_ID,
                MAV.MAV_COMP_ID_ONBOARD_COMPUTER,
            )
        self.sent += 4

    def _run(self) -> None:
        started = time.monotonic()
        next_s = started
        with contextlib.suppress(Exception):  # the autopilot went away
            while (now := time.monotonic()) - started < self.duration_s:
                if now >= next_s:
                    next_s += 1.0 / self.rate_hz
                    self._send_all(int((now - started) * 1000))
                while self.m.recv_match(blocking=False) is not None:
                    pass
                time.sleep(0.01)


def signing_key_file(path: Path) -> bytes:
    """A fresh MAVLink 2 signing key (32 random bytes), written to ``path``
    (owner-only, as the agent requires); the key."""
    key = os.urandom(32)
    path.write_bytes(key)
    path.chmod(0o600)
    return key


class UnsignedInjector:
    """An intruder on the autopilot's spare port (SERIAL2, where ArduCopter
    enforces signing) who sends, unsigned, as the agent itself (system 245,
    component 191), at ``rate_hz`` until closed, in a thread of its own:

    - HEARTBEAT as a GCS: would keep the GCS failsafe quiet;
    - MAV_CMD_COMPONENT_ARM_DISARM 1, forced (21196): would arm, checks or not;
    - MAV_CMD_DO_SET_MODE and SET_MODE to ``mode`` (LOITER by default).

    ``acks`` holds the results of the acks addressed to it (none, when ignored).
    """

    def __init__(self, autopilot: Autopilot, rate_hz: float = 5.0, mode: int = 5):
        self.autopilot = autopilot
        self.rate_hz = rate_hz
        self.mode = mode
        self.sent = 0
        self.acks: list[tuple[int, int]] = []
        self.m: Any = _connect(
            autopilot.spare_port,
            AGENT_SYSTEM_ID,
            MAV.MAV_COMP_ID_ONBOARD_COMPUTER,
            30.0,
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        with contextlib.suppress(Exception):
            self.m.close()

    def _send_all(self) -> None:
        mav, target = self.m.mav, self.autopilot.system_id
        mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        mav.command_long_send(
            target,
            MAV.MAV_COMP_ID_AUTOPILOT1,
            MAV.MAV_CMD_COMPONENT_ARM_DISARM,
            0,
            1,
            21196,
            0,
            0,
            0,
            0,
            0,
        )
        mav.command_long_send(
            target,
            MAV.MAV_COMP_ID_AUTOPILOT1,
            MAV.MAV_CMD_DO_SET_MODE,
            0,
            MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            self.mode,
            0,
            0,
            0,
            0,
            0,
        )
        mav.set_mode_send(target, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, self.mode)
        self.sent += 4

    def _run(self) -> None:
        next_s = time.monotonic()
        with contextlib.suppress(Exception):  # the autopilot went away
            while not self._stop.is_set():
                # MAVLink 2 frames, unsigned (pymavlink speaks 1 until it hears 2)
                if self.m.WIRE_PROTOCOL_VERSION == "2.0" and time.monotonic() >= next_s:
                    next_s += 1.0 / self.rate_hz
                    self._send_all()
                while (msg := self.m.recv_match(blocking=False)) is not None:
                    if (
                        msg.get_type() == "COMMAND_ACK"
                        and msg.target_system == AGENT_SYSTEM_ID
                    ):
                        self.acks.append((int(msg.command), int(msg.result)))
                time.sleep(0.01)


__all__ = [
    "AGENT_SYSTEM_ID",
    "ARDUCOPTER_ENV",
    "CMAC",
    "KINDS",
    "MAV",
    "READY_TIMEOUT_S",
    "Autopilot",
    "AutopilotWatcher",
    "ForeignSystem",
    "UnsignedInjector",
    "arducopter_binary",
    "centre_sticks",
    "homes",
    "signing_key_file",
    "start_autopilots",
]
