"""AgentSettings: the process settings of ``vehicle-agent`` (env prefix ``AGENT_``).

Read once in ``__main__`` (command-line flags override the environment) and passed
down; tests build them directly. The Zenoh fields (``AGENT_NAMESPACE``,
``AGENT_MODE``, ``AGENT_CONNECT``, ``AGENT_LISTEN``, ``AGENT_ZENOH_CONFIG``,
``AGENT_MULTICAST_SCOUTING``) come from ``ZenohSettings``. Physics and control
tunables are not here: they are the frozen ``PidGains`` and ``FailsafeLimits``.
"""

import math
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol import validate_vehicle_id
from groundstation.protocol.settings import ZenohSettings


class AgentSettings(BaseSettings, ZenohSettings):
    """Settings of one agent process (one vehicle, or a swarm of N)."""

    model_config = SettingsConfigDict(env_prefix="AGENT_", extra="forbid")

    vehicle_id: str = "uav-01"
    """The vehicle's id (single-vehicle mode)."""
    backend: Literal["sim", "mavlink"] = "sim"
    start_enu: list[tuple[float, float]] = Field(default_factory=list)
    """Start (east, north) [m]: one for --id, N (or none, for a grid) for --swarm."""
    yaw_deg: float = 0.0
    """Start heading [deg], counter-clockwise from east."""
    seed: int = 0
    swarm: int | None = Field(default=None, ge=1, le=1000)
    """Run this many agents in one process, ids ``{id_prefix}-01`` and on."""
    id_prefix: str = "uav"
    spacing_m: float = Field(default=3.0, gt=0.0)
    """Grid spacing of the swarm's default start positions [m]."""
    rate_hz: float = Field(default=50.0, gt=0.0, le=500.0)
    state_rate_hz: float = Field(default=25.0, gt=0.0, le=500.0)
    time_scale: float = Field(default=1.0, gt=0.0, le=100.0)
    """Simulated seconds per real second (sim backend)."""
    process_noise: bool = True
    sim_world: Literal["realistic", "ideal"] = "realistic"
    """``realistic``: wind, turbulence, noisy sensors with GPS, battery and
    collisions (the agent flies on estimates, never the truth); ``ideal``: the
    bare model with perfect sensors, for tests that isolate the control."""
    idle_hover_s: float = Field(default=60.0, gt=0.0)
    """Hover after take-off without any setpoint for this long, then land [s]."""
    geofence_radius_m: float = Field(default=100.0, gt=2.0, le=10_000.0)
    """Horizontal geofence around the origin: outside it the vehicle returns [m]."""
    geofence_land_s: float = Field(default=20.0, gt=0.0, le=600.0)
    """Outside the fence this long (returning inside did not work): land [s]."""
    battery_takeoff_fraction: float = Field(default=0.4, ge=0.0, le=1.0)
    """No take-off below this charge."""
    battery_low_fraction: float = Field(default=0.25, ge=0.0, le=1.0)
    """Flying at or below this charge: ``battery_low_action``."""
    battery_critical_fraction: float = Field(default=0.12, ge=0.0, le=1.0)
    """Airborne at or below this charge: land where the vehicle is."""
    battery_low_action: Literal["rtl", "land"] = "rtl"
    """What a low battery does: return to launch and land there, or land."""
    on_exit: Literal["land", "hold"] = "land"
    """SIGTERM/SIGINT while flying: land first (default), or leave the vehicle to
    its autopilot (its guided timeout stops it; its GCS failsafe lands it)."""
    exit_landing_timeout_s: float = Field(default=60.0, gt=0.0, le=600.0)
    """Longest wait for the landing before the process exits anyway [s]."""
    sim_control: Literal["attitude", "velocity"] = "attitude"
    """Sim backend: fly the agent's attitude commands (the paper's PID), or its
    velocity targets through a stand-in velocity loop."""
    battery_initial: float = Field(default=1.0, ge=0.0, le=1.0)
    """Sim backend: the battery's charge at start (realistic world)."""
    start_height_m: float = Field(default=0.0, ge=0.0, le=100.0)
    """Sim backend: start hovering at this height (0: on the ground)."""
    mavlink: str | None = None
    """MAVLink backend: pymavlink connection string (``tcp:127.0.0.1:5760``,
    ``udpin:0.0.0.0:14550``, ``/dev/ttyACM0``)."""
    mavlink_baud: int = Field(default=115200, gt=0)
    """MAVLink backend: serial baud rate."""
    mavlink_control: Literal["velocity", "attitude"] = "velocity"
    """MAVLink backend: GUIDED velocity targets, or attitude targets from the
    agent's own PID (needs ``GUID_OPTIONS`` bit 3 on the autopilot)."""
    mavlink_target_system: int | None = Field(default=None, ge=1, le=255)
    """MAVLink backend: the autopilot's system id; default: its first heartbeat."""
    mavlink_system_id: int = Field(default=245, ge=1, le=255)
    """MAVLink backend: the agent's own system id (set ``MAV_GCS_SYSID`` to it)."""
    accept_autopilot_params: bool = False
    """MAVLink backend: fly although the audit of the autopilot's parameters
    refuses (docs/mavlink.md, "ArduCopter settings"); its reasons are logged."""
    mavlink_signing_key: Path | None = None
    """MAVLink backend: a file of 32 raw bytes, readable by its owner only: the
    link signs all it sends and drops unsigned or badly signed messages
    (docs/mavlink.md, "Signing")."""
    mavlink_install_signing_key: bool = False
    """MAVLink backend: send the key to the autopilot with SETUP_SIGNING (else
    the operator has provisioned it)."""
    mavlink_wait_s: float = Field(default=10.0, gt=0.0, le=600.0)
    """MAVLink backend: wait this long for the autopilot at start [s]; the agent
    runs on (reporting the link lost) if it does not answer."""
    origin: tuple[float, float, float] | None = None
    """The mission's WGS84 origin (latitude [deg], longitude [deg], altitude [m]):
    with it, a MAVLink vehicle's place comes from its EKF origin."""
    log_level: str = "INFO"

    @field_validator("vehicle_id", "id_prefix")
    @classmethod
    def _chunk(cls, value: str) -> str:
        return validate_vehicle_id(value)

    @model_validator(mode="after")
    def _starts(self) -> "AgentSettings":
        if self.backend == "mavlink":
            if not self.mavlink:
                raise ValueError("--backend mavlink needs --mavlink CONNECTION")
            if self.swarm is not None:
                raise ValueError(
                    "--swarm is for the sim backend: one agent per autopilot"
                )
        if self.mavlink_install_signing_key and self.mavlink_signing_key is None:
            raise ValueError(
                "--mavlink-install-signing-key needs --mavlink-signing-key FILE"
            )
        if self.origin is not None:
            lat, lon, _ = self.origin
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0) or not all(
                math.isfinite(v) for v in self.origin
            ):
                raise ValueError(f"origin {self.origin} is not a WGS84 position")
        count = self.swarm if self.swarm is not None else 1
        if self.start_enu and len(self.start_enu) != count:
            raise ValueError(
                f"{len(self.start_enu)} start positions for {count} vehicle(s)"
            )
        for east, north in self.start_enu:
            if not (math.isfinite(east) and math.isfinite(north)):
                raise ValueError("start positions must be finite")
        return self

    def vehicle_ids(self) -> list[str]:
        if self.swarm is None:
            return [self.vehicle_id]
        return [f"{self.id_prefix}-{i:02d}" for i in range(1, self.swarm + 1)]

    def starts(self) -> list[tuple[float, float]]:
        """Each vehicle's start (east, north): as given, else a centred grid."""
        if self.start_enu:
            return list(self.start_enu)
        count = len(self.vehicle_ids())
        columns = math.ceil(math.sqrt(count))
        rows = math.ceil(count / columns)
        east0 = -0.5 * (columns - 1) * self.spacing_m
        north0 = -0.5 * (rows - 1) * self.spacing_m
        return [
            (
                east0 + (i % columns) * self.spacing_m,
                north0 + (i // columns) * self.spacing_m,
            )
            for i in range(count)
        ]
