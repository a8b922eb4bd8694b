"""The protocols every vehicle backend implements.

A backend is a view onto one vehicle: the agent reads its state and sends it one
command per tick, from the agent's loop thread only. Which command it takes is the
backend's ``interface``: an attitude command (the agent's own velocity-height PID
flies the vehicle) or a velocity command (the flight controller's velocity loop
does). Stepping a simulated world, or pumping a MAVLink connection, is the
backend's owner's concern, not the agent's.

A backend whose vehicle has a flight controller with modes of its own (ArduCopter
behind MAVLink) also offers an ``Autopilot``: arming and take-off, landing, the
return to launch and the forced disarm are then the autopilot's manoeuvres, which
the agent starts and watches instead of flying them itself. Its calls block until
the autopilot acknowledged them (or gave up), so the agent makes them outside its
lock and never from the loop thread.
"""

from dataclasses import dataclass
from typing import Protocol

from vehicle_agent.vehicle import ControlCommand, ControlInterface, VehicleReading


@dataclass(frozen=True)
class CommandResult:
    """What an autopilot said to a manoeuvre."""

    accepted: bool
    reason: str
    """The result in words: the result code and the autopilot's own STATUSTEXT
    explanation when it gave one (``FAILED: PreArm: Need Position Estimate``)."""


class Autopilot(Protocol):
    """The manoeuvres a flight controller flies by itself. Every call blocks."""

    def arm(self) -> CommandResult:
        """Switch to the guided mode and arm (the pre-arm checks run)."""
        ...

    def disarm(self) -> CommandResult:
        """Disarm on the ground (refused in the air)."""
        ...

    def takeoff(self, height_m: float) -> CommandResult:
        """Switch to the guided mode, arm and climb to ``height_m`` above home."""
        ...

    def land(self) -> CommandResult:
        """Land where the vehicle is (it disarms itself on touchdown)."""
        ...

    def return_to_launch(self) -> CommandResult:
        """Fly home and land there."""
        ...

    def kill(self) -> CommandResult:
        """Disarm now, in the air too: the operator's emergency only."""
        ...

    def set_fence(self, radius_m: float, ceiling_m: float) -> CommandResult:
        """Set the flight controller's own fence (a circle of ``radius_m`` around
        home under ``ceiling_m`` above it, landing on a breach) and verify it."""
        ...

    def take_status_texts(self) -> list[str]:
        """Without blocking: what the flight controller said (notice or worse)
        since the last call, each with its severity."""
        ...

    def report_in_control(self, in_control: bool) -> None:
        """Every tick, from the loop thread, without blocking: whether the agent is
        healthy and in control. A flight controller with a GCS failsafe hears it as
        the agent's heartbeat, sent only while True, so that the autopilot lands a
        vehicle whose agent cannot fly it (a one-way link, a failing loop)."""
        ...

    def guided(self) -> CommandResult:
        """Switch (back) to the mode in which the agent's targets are flown."""
        ...


class VehicleBackend(Protocol):
    """One vehicle, as the agent sees it."""

    @property
    def interface(self) -> ControlInterface:
        """The command ``send`` takes."""
        ...

    @property
    def autopilot(self) -> Autopilot | None:
        """The flight controller's own manoeuvres; None if the agent flies all."""
        ...

    def read(self) -> VehicleReading:
        """The vehicle's latest state, ENU."""
        ...

    def send(self, command: ControlCommand | None) -> None:
        """Apply a command until the next one.

        ``MOTORS_OFF`` disarms a vehicle without an autopilot; ``None`` sends
        nothing (the autopilot flies its own manoeuvre, or the vehicle is on the
        ground and left alone).
        """
        ...
