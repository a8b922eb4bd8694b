"""What the UI knows about the swarm: plain data, filled from Zenoh, read by the page.

The bus writes here from Zenoh's callback threads and the render loop reads
consistent snapshots at its own rate, so every method is short and takes one lock;
nothing here blocks or does I/O. Each item carries a version number that grows on
every change, which lets the scene touch only the nodes whose data changed.

Imports the protocol only (no zenoh, no viser), so it is unit-tested without either.
"""

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from groundstation.protocol import (
    MissionState,
    Plan,
    PlannerStats,
    VehicleState,
    World,
)

Point3_m = tuple[float, float, float]
T = TypeVar("T")


@dataclass(frozen=True)
class VehicleView:
    """One vehicle as the page shows it."""

    state: VehicleState
    received_s: float
    """Receiver monotonic time of the newest state."""
    trail_m: tuple[Point3_m, ...]
    """Past ENU positions, oldest first, one every ``trail_period_s`` at most."""
    state_version: int
    """Grows on every accepted state."""
    trail_version: int
    """Grows when a point is added to the trail."""


@dataclass(frozen=True)
class Versioned(Generic[T]):
    """A message with the receiver time and a change counter."""

    message: T
    received_s: float
    version: int


@dataclass(frozen=True)
class FleetSnapshot:
    """A consistent copy of everything the page shows, taken at ``now_s``."""

    now_s: float
    vehicles: dict[str, VehicleView]
    stats: Versioned[PlannerStats] | None
    plan: Versioned[Plan] | None
    mission: Versioned[MissionState] | None
    world: Versioned[World] | None
    trail_length: int = 50
    """The most points a trail holds (``FleetView``'s ``trail_length``)."""

    def age_s(self, vehicle_id: str) -> float:
        """Seconds since the newest state of ``vehicle_id`` arrived."""
        return self.now_s - self.vehicles[vehicle_id].received_s


class _Track:
    __slots__ = (
        "last_trail_s",
        "received_s",
        "state",
        "trail",
        "trail_version",
        "version",
    )

    def __init__(
        self, state: VehicleState, received_s: float, trail_length: int
    ) -> None:
        self.state = state
        self.received_s = received_s
        self.trail: deque[Point3_m] = deque(maxlen=trail_length)
        self.last_trail_s = -1.0e18
        self.version = 0
        self.trail_version = 0


class FleetView:
    """Latest state, trail, plan, stats, mission and world, behind one lock.

    Args:
        trail_length: points kept per trail (a bounded deque); with the default
            period that is 10 s of flight, under half a lap of the 7 m ring.
        trail_period_s: minimum time between two trail points, so that a 50 Hz
            agent does not make the trail (and the page's traffic) 50 Hz.
        clock: monotonic seconds; injected for tests.
    """

    def __init__(
        self,
        trail_length: int = 50,
        trail_period_s: float = 0.2,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if trail_length < 2:
            raise ValueError("trail_length must be at least 2")
        if trail_period_s < 0.0:
            raise ValueError("trail_period_s must not be negative")
        self._trail_length = trail_length
        self._trail_period_s = trail_period_s
        self._clock = clock
        self._lock = threading.Lock()
        self._tracks: dict[str, _Track] = {}
        self._version = 0
        self._stats: Versioned[PlannerStats] | None = None
        self._plan: Versioned[Plan] | None = None
        self._mission: Versioned[MissionState] | None = None
        self._world: Versioned[World] | None = None

    def _next_version(self) -> int:
        self._version += 1
        return self._version

    def update_state(self, state: VehicleState) -> None:
        """Store ``state`` as the newest of its vehicle and extend its trail."""
        now = self._clock()
        with self._lock:
            track = self._tracks.get(state.vehicle_id)
            if track is None:
                track = self._tracks[state.vehicle_id] = _Track(
                    state, now, self._trail_length
                )
            elif state.seq < track.state.seq and state.stamp_s <= track.state.stamp_s:
                # An older sample overtaken by a newer one (or a restarted agent
                # whose clock also went back): keep what we have.
                return
            track.state = state
            track.received_s = now
            track.version = self._next_version()
            if now - track.last_trail_s >= self._trail_period_s:
                track.trail.append(state.position_m)
                track.last_trail_s = now
                track.trail_version = self._next_version()

    def update_stats(self, stats: PlannerStats) -> None:
        now = self._clock()
        with self._lock:
            self._stats = Versioned(stats, now, self._next_version())

    def update_plan(self, plan: Plan) -> None:
        now = self._clock()
        with self._lock:
            self._plan = Versioned(plan, now, self._next_version())

    def update_mission(self, mission: MissionState) -> None:
        now = self._clock()
        with self._lock:
            self._mission = Versioned(mission, now, self._next_version())

    def update_world(self, world: World) -> None:
        now = self._clock()
        with self._lock:
            self._world = Versioned(world, now, self._next_version())

    def prune(self, max_age_s: float) -> list[str]:
        """Forget vehicles silent for more than ``max_age_s``; return their ids."""
        now = self._clock()
        with self._lock:
            gone = [
                vehicle_id
                for vehicle_id, track in self._tracks.items()
                if now - track.received_s > max_age_s
            ]
            for vehicle_id in gone:
                del self._tracks[vehicle_id]
        return gone

    def snapshot(self) -> FleetSnapshot:
        """A consistent copy of everything, cheap enough to take at 20 Hz."""
        now = self._clock()
        with self._lock:
            vehicles = {
                vehicle_id: VehicleView(
                    state=track.state,
                    received_s=track.received_s,
                    trail_m=tuple(track.trail),
                    state_version=track.version,
                    trail_version=track.trail_version,
                )
                for vehicle_id, track in sorted(self._tracks.items())
            }
            return FleetSnapshot(
                now_s=now,
                vehicles=vehicles,
                stats=self._stats,
                plan=self._plan,
                mission=self._mission,
                world=self._world,
                trail_length=self._trail_length,
            )
