"""The demo over MAVLink: ``simulator sitl`` and one ``--backend mavlink`` agent each.

``groundstation demo --backend sitl --vehicles N`` starts the SITL with N simulated
ArduCopters (vehicle i on TCP ``base_port + 10 i``, system id ``1 + i``, placed
``SITL_SPACING_M`` east of the previous one), waits for the SITL's ready lines,
then starts one agent per vehicle, connected to the demo's router and mapping its
vehicle's EKF frame into the mission's ENU frame with the mission origin. The SITL's
home (where vehicle 0 stands) is chosen so that the row of vehicles is centred
east-west on the origin, as far south of it as the scenario's own take-off layout
reaches from the origin: a single vehicle starts at the origin, and no vehicle of
a ring starts at the ring's centre.

Positions near the origin use the flat-earth approximation on ArduPilot's sphere,
as the SITL does (``simulator/sitl/geodetic.py``; the ground station does not
import the simulator).
"""

import math
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groundstation.processes import Child

GCS_SYSTEM_ID = 245
"""MAVLink system id of the agents (``vehicle-agent --mavlink-system-id``) and the
one whose heartbeats the SITL's GCS failsafe watches (``simulator sitl
--gcs-sysid``; on ArduCopter, ``SYSID_MYGCS``): an agent that stops lands its
vehicle."""
GUID_OPTIONS_THRUST_AS_THRUST = 8
"""ArduCopter's ``GUID_OPTIONS`` bit 3: SET_ATTITUDE_TARGET's thrust is thrust, as
the agents' attitude interface needs (``simulator sitl --guid-options``)."""
SITL_SPACING_M = 5.0
"""Distance between neighbouring SITL vehicles (``simulator sitl --spacing``) [m]."""
SITL_PORT_STEP = 10
"""Vehicle i of the SITL listens on ``base_port + SITL_PORT_STEP * i``."""
EARTH_RADIUS_M = 6_378_100.0
"""ArduPilot's ``RADIUS_OF_EARTH`` [m] (``AP_Math/definitions.h``)."""

_READY_LINE = re.compile(
    r"^vehicle (?P<index>\d+) \(system id (?P<sysid>\d+)\) on (?P<url>tcp:\S+)\s*$"
)


@dataclass(frozen=True)
class Wgs84Point:
    """A WGS84 position: latitude and longitude [deg], altitude AMSL [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        values = (self.lat_deg, self.lon_deg, self.alt_m)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"non-finite position {values}")
        if not -89.0 <= self.lat_deg <= 89.0:
            raise ValueError(f"latitude must be within ±89 deg, got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise ValueError(f"longitude must be within ±180 deg, got {self.lon_deg}")
        if not -1000.0 <= self.alt_m <= 10_000.0:
            raise ValueError(f"altitude must be within -1000..10000 m: {self.alt_m}")

    @classmethod
    def parse(cls, text: str) -> "Wgs84Point":
        """``"LAT,LON,ALT"`` (degrees, degrees, metres AMSL).

        Raises:
            ValueError: anything else, with the reason.
        """
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != 3:
            raise ValueError(f"expected LAT,LON,ALT, got {text!r}")
        try:
            lat, lon, alt = (float(p) for p in parts)
        except ValueError:
            raise ValueError(
                f"expected three numbers LAT,LON,ALT, got {text!r}"
            ) from None
        return cls(lat, lon, alt)

    def text(self) -> str:
        """``"LAT,LON,ALT"`` to 1e-8 degrees (about a millimetre) and a centimetre."""
        return f"{self.lat_deg:.8f},{self.lon_deg:.8f},{self.alt_m:.2f}"

    def offset(self, east_m: float, north_m: float) -> "Wgs84Point":
        """The point ``east_m`` east and ``north_m`` north of this one (flat earth)."""
        lat = self.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(
            east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))
        )
        return Wgs84Point(lat, (lon + 180.0) % 360.0 - 180.0, self.alt_m)


DEFAULT_ORIGIN = Wgs84Point(-35.363261, 149.165230, 584.0)
"""The mission origin by default: ArduPilot SITL's home (CMAC, Canberra)."""


def sitl_home(
    origin: Wgs84Point, layout_m: np.ndarray, spacing_m: float = SITL_SPACING_M
) -> Wgs84Point:
    """Where the SITL puts vehicle 0 so that the row sits as the module says.

    Args:
        origin: the mission's origin.
        layout_m: the scenario's take-off layout (M, 2) [m]; its size sets M and
            its farthest point from the origin how far south the row stands.
        spacing_m: the SITL's spacing between vehicles [m].
    """
    count = len(layout_m)
    south_m = float(np.max(np.hypot(layout_m[:, 0], layout_m[:, 1]))) if count else 0.0
    return origin.offset(east_m=-spacing_m * (count - 1) / 2.0, north_m=-south_m)


def sitl_command(
    python: str,
    vehicles: int,
    base_port: int,
    home: Wgs84Point,
    world: str,
    seed: int,
    spacing_m: float = SITL_SPACING_M,
) -> list[str]:
    """The argv of ``simulator sitl`` for the demo."""
    return [
        python,
        "-m",
        "simulator",
        "sitl",
        "--vehicles",
        str(vehicles),
        "--base-port",
        str(base_port),
        f"--home={home.text()}",  # one token: the value may start with '-'
        "--spacing",
        f"{spacing_m:g}",
        "--world",
        world,
        "--seed",
        str(seed),
        "--gcs-sysid",
        str(GCS_SYSTEM_ID),
        "--guid-options",
        str(GUID_OPTIONS_THRUST_AS_THRUST),
    ]


@dataclass(frozen=True)
class SitlEndpoint:
    """One simulated autopilot as the SITL announced it."""

    index: int
    system_id: int
    url: str
    """A pymavlink connection string, ``tcp:HOST:PORT``."""


def parse_ready_lines(lines: Sequence[str]) -> list[SitlEndpoint]:
    """The endpoints announced in the SITL's output (other lines are skipped)."""
    found = []
    for line in lines:
        match = _READY_LINE.match(line)
        if match is not None:
            found.append(
                SitlEndpoint(int(match["index"]), int(match["sysid"]), match["url"])
            )
    return sorted(found, key=lambda e: e.index)


def wait_for_sitl(
    child: Child, vehicles: int, timeout_s: float = 60.0
) -> list[SitlEndpoint]:
    """Wait until the SITL has announced ``vehicles`` endpoints; return them.

    Raises:
        RuntimeError: the SITL exited or did not get ready in ``timeout_s``; the
            message carries the end of its log.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        text = _read(child.log_path)
        endpoints = parse_ready_lines(text.splitlines())
        if len(endpoints) >= vehicles:
            return endpoints[:vehicles]
        if not child.alive:
            raise RuntimeError(
                f"simulator sitl exited with status {child.process.returncode} "
                f"before it was ready:\n{_tail(text)}"
            )
        if time.monotonic() > deadline:
            raise RuntimeError(
                f"simulator sitl announced {len(endpoints)} of {vehicles} endpoints "
                f"in {timeout_s:.0f} s:\n{_tail(text)}"
            )
        time.sleep(0.1)


def mavlink_agent_command(
    python: str,
    vehicle_id: str,
    endpoint: SitlEndpoint,
    origin: Wgs84Point,
    zenoh_args: Sequence[str],
    control: str = "attitude",
    wait_s: float = 10.0,
) -> list[str]:
    """The argv of one ``vehicle-agent --backend mavlink`` for ``endpoint``.

    ``control`` is the agent's ``--mavlink-control``: ``attitude`` (the agents'
    velocity-height PID, the paper's path) or ``velocity`` (ArduCopter's GUIDED
    velocity loop). ``wait_s`` is how long it waits for the autopilot's first
    heartbeat (``--mavlink-wait-s``).
    """
    return [
        python,
        "-m",
        "vehicle_agent",
        "--id",
        vehicle_id,
        "--backend",
        "mavlink",
        "--mavlink",
        endpoint.url,
        "--mavlink-target-system",
        str(endpoint.system_id),
        "--mavlink-system-id",
        str(GCS_SYSTEM_ID),
        f"--origin={origin.text()}",
        "--mavlink-control",
        control,
        "--mavlink-wait-s",
        f"{wait_s:g}",
        *zenoh_args,
    ]


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except FileNotFoundError:
        return ""


def _tail(text: str, lines: int = 15) -> str:
    return "\n".join(text.splitlines()[-lines:]) or "(no output)"


def log_tail(path: Path, lines: int = 15) -> str:
    """The last ``lines`` of a child's log, for an error message."""
    return _tail(_read(path), lines)
