"""The protocol every vehicle backend implements.

A backend is a view onto one vehicle: the agent reads its state and sends it an
attitude command once per tick, from the agent's loop thread only. Stepping a
simulated world, or pumping a MAVLink connection, is the backend's owner's concern,
not the agent's.
"""

from typing import Protocol

from vehicle_agent.vehicle import AttitudeCommand, VehicleReading


class VehicleBackend(Protocol):
    """One vehicle, as the agent sees it."""

    def read(self) -> VehicleReading:
        """The vehicle's latest state, ENU."""
        ...

    def send(self, command: AttitudeCommand) -> None:
        """Apply an attitude command until the next one (``MOTORS_OFF`` to disarm)."""
        ...
