"""Events of the simulated world: crashes and empty batteries.

Past-tense nouns, frozen dataclasses, ENU. :meth:`PelicanSwarm.drain_events`
returns them in the order they happened. Leaf module: numpy only.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["BatteryDepleted", "CrashCause", "SimEvent", "VehicleCrashed"]


class CrashCause(enum.Enum):
    """What a vehicle crashed into."""

    VEHICLE = "vehicle"
    """Another vehicle came closer than the collision distance."""
    OBSTACLE = "obstacle"
    """The vehicle touched a box obstacle."""
    GROUND = "ground"
    """The vehicle met the ground faster than the touchdown limit."""


@dataclass(frozen=True, eq=False)
class VehicleCrashed:
    """A vehicle crashed: its motors stop, it falls and stays on the ground."""

    vehicle_index: int
    """Index of the crashed vehicle in its swarm."""
    time_s: float
    """Simulated time of the crash [s]."""
    position_enu_m: npt.NDArray[np.float64]
    """(3,) where it crashed, ENU [m]."""
    speed_mps: float
    """Its ground speed at the crash [m/s]."""
    cause: CrashCause
    """What it crashed into."""
    other_vehicle: int | None = None
    """Index of the other vehicle, for a vehicle-vehicle collision."""
    obstacle_index: int | None = None
    """Index of the box in ``WorldConfig.obstacles``, for an obstacle."""
    obstacle_name: str | None = None
    """Name of that box."""

    @property
    def with_what(self) -> str:
        """A short description of what was hit: ``vehicle 3``, ``obstacle
        building``, ``ground``."""
        if self.cause is CrashCause.VEHICLE:
            return f"vehicle {self.other_vehicle}"
        if self.cause is CrashCause.OBSTACLE:
            label = self.obstacle_name or str(self.obstacle_index)
            return f"obstacle {label}"
        return "ground"


@dataclass(frozen=True, eq=False)
class BatteryDepleted:
    """A vehicle's battery ran empty: the motors are cut."""

    vehicle_index: int
    """Index of the vehicle in its swarm."""
    time_s: float
    """Simulated time [s]."""
    position_enu_m: npt.NDArray[np.float64]
    """(3,) where it was, ENU [m]."""


SimEvent = VehicleCrashed | BatteryDepleted
"""Any event :meth:`PelicanSwarm.drain_events` returns."""
