"""Settings of a SITL run, as one frozen dataclass (no pymavlink here).

Kept apart from :mod:`simulator.sitl.server` so that the command line can build
and validate a configuration without loading pymavlink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from simulator.sitl.autopilot import AutopilotConfig
from simulator.sitl.estimate import BootConfig
from simulator.sitl.geodetic import GeodeticPoint

__all__ = ["DEFAULT_HOME", "SitlConfig"]

DEFAULT_HOME = GeodeticPoint(-35.363261, 149.165230, 584.0)
"""ArduPilot SITL's default home (CMAC, Canberra)."""


@dataclass(frozen=True)
class SitlConfig:
    """Settings of a SITL run."""

    vehicles: int = 1
    """Number of simulated vehicles."""
    base_port: int = 5760
    """TCP port of vehicle 0; vehicle i listens on ``base_port + port_step i``."""
    port_step: int = 10
    """Port spacing between vehicles (ArduPilot SITL: 10)."""
    host: str = "127.0.0.1"
    """Address the endpoints listen on."""
    home: GeodeticPoint = DEFAULT_HOME
    """WGS84 point of the world's ENU origin, where vehicle 0 starts."""
    spacing_m: float = 5.0
    """Vehicles start on a line towards east, this far apart [m]."""
    heading_deg: float = 0.0
    """Initial heading of every vehicle, clockwise from north [deg]."""
    rate_hz: float = 200.0
    """Physics step rate [Hz]."""
    control_rate_hz: float = 50.0
    """Autopilot loop rate [Hz] (also the finest telemetry interval)."""
    speed: float = 1.0
    """Sim seconds per wall second."""
    seed: int = 0
    """Seed of the simulation."""
    process_noise: bool = True
    """The model's process noise (spec)."""
    realistic: bool = True
    """The spec's world (wind, noisy sensors and estimator, a draining battery,
    collisions: ``SimConfig()``); False flies ``SimConfig.ideal()``."""
    boot: BootConfig = field(default_factory=BootConfig)
    """GPS and EKF start-up times."""
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    """ArduCopter parameters."""

    def __post_init__(self) -> None:
        if self.vehicles < 1:
            raise ValueError(f"vehicles must be >= 1, got {self.vehicles}")
        last = self.base_port + self.port_step * (self.vehicles - 1)
        if not (self.base_port >= 0 and last <= 65535 and self.port_step >= 1):
            raise ValueError("ports out of range")
        for name in ("rate_hz", "control_rate_hz", "speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.rate_hz < self.control_rate_hz:
            raise ValueError("rate_hz must be >= control_rate_hz")

    def port(self, index: int) -> int:
        """TCP port of vehicle ``index``."""
        return self.base_port + self.port_step * index
