"""Events of the simulated world: crashes and empty batteries.

Past-tense nouns, frozen dataclasses, ENU. :meth:`PelicanSwarm.drain_events`
returns them in the order they happened; :func:`decode_events` builds them from
the kernel's event buffers. Leaf module: numpy only.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from simulator import frames
from simulator.kernels import layout as lay

__all__ = [
    "BatteryDepleted",
    "CrashCause",
    "SimEvent",
    "VehicleCrashed",
    "decode_events",
]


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


_CRASH_CAUSES = {
    lay.KIND_CRASH_VEHICLE: CrashCause.VEHICLE,
    lay.KIND_CRASH_OBSTACLE: CrashCause.OBSTACLE,
    lay.KIND_CRASH_GROUND: CrashCause.GROUND,
}


def decode_events(
    ev_int: npt.NDArray[np.int64],
    ev_float: npt.NDArray[np.float64],
    obstacles: Sequence[Any],
) -> list[SimEvent]:
    """Build the events the kernel recorded (``kernels.world.record_event``).

    Args:
        ev_int: (E, 3) kind, vehicle, other, for the E recorded events.
        ev_float: (E, 5) time [s], NED position [m], speed [m/s].
        obstacles: the world's boxes, whose ``name`` labels obstacle crashes.

    Returns:
        The events in the order they were recorded.
    """
    events: list[SimEvent] = []
    for row_int, row_float in zip(ev_int, ev_float, strict=True):
        kind, vehicle, other = (int(v) for v in row_int)
        t_s, pn, pe, pd, speed = (float(v) for v in row_float)
        position = frames.ned_to_enu((pn, pe, pd))
        position.setflags(write=False)
        if kind == lay.KIND_BATTERY_DEPLETED:
            events.append(
                BatteryDepleted(
                    vehicle_index=vehicle, time_s=t_s, position_enu_m=position
                )
            )
            continue
        cause = _CRASH_CAUSES[kind]
        is_obstacle = cause is CrashCause.OBSTACLE
        events.append(
            VehicleCrashed(
                vehicle_index=vehicle,
                time_s=t_s,
                position_enu_m=position,
                speed_mps=speed,
                cause=cause,
                other_vehicle=other if cause is CrashCause.VEHICLE else None,
                obstacle_index=other if is_obstacle else None,
                obstacle_name=(
                    str(obstacles[other].name)
                    if is_obstacle and 0 <= other < len(obstacles)
                    else None
                ),
            )
        )
    return events
