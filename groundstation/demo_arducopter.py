"""The demo on real ArduCopter: ArduPilot's Copter SITL binary, one process per vehicle.

``groundstation demo --backend arducopter --arducopter PATH`` runs ``PATH`` (an
ArduCopter SITL build, ``copter.parm`` beside it; ``shared/sitl/README.md``) once per
vehicle, each in a fresh directory of its own under the demo's log directory (the
binary writes ``eeprom.bin`` and its logs to its working directory, and parameters set
over MAVLink persist there). Vehicle i is SITL instance ``first_instance + i``: it
serves MAVLink on TCP ``5760 + 10 (first_instance + i)`` (SERIAL0, the agent's; its
clock starts at the first connection), system id ``1 + i``, and stands where the
``simulator sitl`` demo puts vehicle i (``demo_sitl.sitl_home``: a row
``SITL_SPACING_M`` apart, centred on the origin, south of the take-off layout).

Each instance's ``copter.parm`` is ArduPilot's stock file with the demo's lines
appended (:func:`autopilot_params`): the GCS failsafe on the agents' system id (it
lands a vehicle whose agent stops), and, for the attitude interface, ``GUID_OPTIONS``
bit 3 (thrust as thrust). ArduCopter needs 18-40 s after boot to align its EKF; the
mission's preflight waits while the autopilots say they are initialising.
"""

import os
import shutil
import socket
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from groundstation.demo_sitl import (
    GCS_SYSTEM_ID,
    GUID_OPTIONS_THRUST_AS_THRUST,
    SITL_PORT_STEP,
    SITL_SPACING_M,
    SitlEndpoint,
    Wgs84Point,
    log_tail,
)
from groundstation.processes import Child

ARDUCOPTER_ENV = "PI_SWARM_ARDUCOPTER"
"""The variable naming the ArduCopter SITL binary when ``--arducopter`` is not given."""
INSTANCE_0_PORT = 5760
"""TCP port of SITL instance 0's SERIAL0; instance i's is ``+ 10 i``."""
MAX_INSTANCE = 199
"""The largest instance number: the SITL binary keeps ``-I`` in a byte."""
FS_GCS_ENABLE_LAND = 5
"""ArduCopter's ``FS_GCS_ENABLE`` 5: on a lost GCS heartbeat, land."""


@dataclass(frozen=True)
class ArducopterBuild:
    """An ArduCopter SITL binary and the stock ``copter.parm`` beside it."""

    binary: Path
    defaults: Path

    @classmethod
    def find(cls, path: Path | None) -> "ArducopterBuild":
        """The build at ``path``, else at ``$PI_SWARM_ARDUCOPTER``.

        Raises:
            ValueError: neither is given, the path is not an executable, or no
                ``copter.parm`` lies beside it; the message says which.
        """
        if path is None:
            value = os.environ.get(ARDUCOPTER_ENV, "")
            if not value:
                raise ValueError(
                    f"--backend arducopter needs --arducopter PATH or {ARDUCOPTER_ENV}"
                )
            path = Path(value)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise ValueError(f"ArduCopter SITL binary {path} is not an executable")
        defaults = path.parent / "copter.parm"
        if not defaults.is_file():
            raise ValueError(f"no copter.parm beside the ArduCopter binary {path}")
        return cls(path.resolve(), defaults.resolve())


def autopilot_params(control: str) -> dict[str, float]:
    """The parameters the demo appends to each vehicle's ``copter.parm``.

    ``control`` is the agents' ``--mavlink-control``; ``attitude`` needs thrust as
    thrust in SET_ATTITUDE_TARGET (``GUID_OPTIONS`` bit 3).
    """
    params = {
        "MAV_GCS_SYSID": float(GCS_SYSTEM_ID),
        "FS_GCS_ENABLE": float(FS_GCS_ENABLE_LAND),
    }
    if control == "attitude":
        params["GUID_OPTIONS"] = float(GUID_OPTIONS_THRUST_AS_THRUST)
    return params


def instance_port(instance: int) -> int:
    """SERIAL0's TCP port of SITL instance ``instance``."""
    return INSTANCE_0_PORT + SITL_PORT_STEP * instance


def first_instance_of(base_port: int, vehicles: int) -> int:
    """The instance whose SERIAL0 is ``base_port`` (the demo's ``--sitl-base-port``).

    Raises:
        ValueError: ``base_port`` is no instance's port, or the last vehicle's
            instance would be beyond :data:`MAX_INSTANCE`.
    """
    offset = base_port - INSTANCE_0_PORT
    if offset < 0 or offset % SITL_PORT_STEP:
        raise ValueError(
            f"--sitl-base-port {base_port} is no ArduCopter SITL port "
            f"({INSTANCE_0_PORT} + {SITL_PORT_STEP} i)"
        )
    first = offset // SITL_PORT_STEP
    if first + vehicles - 1 > MAX_INSTANCE:
        raise ValueError(
            f"instances {first}..{first + vehicles - 1} exceed the SITL's "
            f"{MAX_INSTANCE}"
        )
    return first


def prepare_directory(
    workdir: Path, build: ArducopterBuild, params: Mapping[str, float]
) -> None:
    """A fresh working directory with ``copter.parm`` and ``params`` appended.

    Raises:
        FileExistsError: ``workdir`` exists (an old ``eeprom.bin`` would carry
            parameters of an earlier run).
    """
    workdir.mkdir(parents=True)
    parm = workdir / "copter.parm"
    shutil.copy(build.defaults, parm)
    with parm.open("a") as f:
        f.write("\n# groundstation demo\n")
        for name, value in params.items():
            f.write(f"{name} {value:g}\n")


def arducopter_command(
    build: ArducopterBuild, instance: int, system_id: int, home: Wgs84Point
) -> list[str]:
    """The argv of one SITL instance, run in its prepared directory."""
    return [
        str(build.binary),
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
        f"--home={home.text()},0",
    ]


def vehicle_homes(row_start: Wgs84Point, vehicles: int) -> list[Wgs84Point]:
    """Vehicle i's home: ``SITL_SPACING_M * i`` east of vehicle 0's."""
    return [row_start.offset(SITL_SPACING_M * i, 0.0) for i in range(vehicles)]


def endpoints(first_instance: int, vehicles: int) -> list[SitlEndpoint]:
    """Each vehicle's MAVLink endpoint: SERIAL0 of its instance, system id 1 + i."""
    return [
        SitlEndpoint(i, 1 + i, f"tcp:127.0.0.1:{instance_port(first_instance + i)}")
        for i in range(vehicles)
    ]


def wait_listening(
    children: list[Child], ports: list[int], timeout_s: float = 30.0
) -> None:
    """Wait until every instance listens on its port (checked by binding, not by
    connecting: SERIAL0's first connection starts the SITL's clock).

    Raises:
        RuntimeError: an instance exited, or a port did not open in ``timeout_s``;
            the message carries the end of its log.
    """
    deadline = time.monotonic() + timeout_s
    waiting = list(zip(children, ports, strict=True))
    while waiting:
        for child, port in list(waiting):
            if not child.alive:
                raise RuntimeError(
                    f"{child.name} exited with status {child.process.returncode}:\n"
                    f"{log_tail(child.log_path)}"
                )
            if _bound(port):
                waiting.remove((child, port))
        if waiting and time.monotonic() > deadline:
            names = ", ".join(f"{c.name} (port {p})" for c, p in waiting)
            raise RuntimeError(
                f"not listening after {timeout_s:.0f} s: {names}\n"
                f"{log_tail(waiting[0][0].log_path)}"
            )
        time.sleep(0.1)


def _bound(port: int) -> bool:
    """Whether something listens on TCP ``port`` (binding it fails)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False
