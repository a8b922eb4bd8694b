"""What an agent tells the ground station: its vehicle's state and failsafe details.

``StateReporter`` builds the ``VehicleState`` the agent publishes from public reads
of its flight state and setpoint intake, always with finite numbers (a vehicle
whose estimate is gone is published at its last known position, flagged invalid,
so the ground station sees it). ``failsafe_detail`` gives the words that go with a
failsafe as it is entered. Called under the agent's lock by ``VehicleAgent.tick``;
imports nothing of ``vehicle_agent.agent``.
"""

import math

from groundstation.protocol import Failsafe, VehicleState
from vehicle_agent.clock import Clock
from vehicle_agent.control import wrap_angle_rad
from vehicle_agent.flight_state import FlightState
from vehicle_agent.height_reference import HeightReference
from vehicle_agent.safety import Fence
from vehicle_agent.setpoint_intake import SetpointIntake
from vehicle_agent.vehicle import Vec3, VehicleReading, finite_vec

MAX_SENSOR_NAMES = 32
"""Unhealthy sensors published per state, at most."""
MAX_SENSOR_NAME_CHARS = 128
"""An unhealthy sensor's name is cut to this many characters."""


def failsafe_detail(
    failsafe: Failsafe, reading: VehicleReading | None, fence: Fence
) -> str:
    """What the operator needs to know of a failsafe as it is entered.

    Args:
        failsafe: the failsafe entered.
        reading: the vehicle's newest reading; None gives no detail.
        fence: the fence in force (named for a geofence failsafe).
    """
    if reading is None:
        return ""
    e, n, u = reading.position_enu_m
    where = f"at ({e:.1f}, {n:.1f}, {u:.1f}) m"
    if failsafe is Failsafe.GEOFENCE:
        return (
            f"{where}; fence radius {fence.radius_m:.1f} m, floor "
            f"{fence.floor_m:.1f} m, ceiling {fence.ceiling_m:.1f} m"
        )
    if failsafe in (Failsafe.BATTERY_LOW, Failsafe.BATTERY_CRITICAL):
        battery = reading.battery_fraction
        return f"{where}; battery {battery:.0%}" if battery is not None else where
    if failsafe is Failsafe.POSITION_INVALID:
        return f"estimate flagged {reading.position_valid}, age {reading.age_s:.1f} s"
    return where


class StateReporter:
    """Numbers the agent's states and remembers the last finite position."""

    def __init__(self, vehicle_id: str, instance_id: str, clock: Clock) -> None:
        self._vehicle_id = vehicle_id
        self._instance_id = instance_id
        self._clock = clock
        self._seq = 0
        self._last_position_m: Vec3 = (0.0, 0.0, 0.0)

    def state(
        self,
        reading: VehicleReading,
        flight: FlightState,
        height: HeightReference,
        intake: SetpointIntake,
        *,
        position_valid: bool,
    ) -> VehicleState:
        """The next ``VehicleState`` of the vehicle as ``reading`` finds it.

        Args:
            reading: the vehicle's newest reading.
            flight: the agent's flight state (mode, armed, failsafes).
            height: the height reference (the published target height).
            intake: the setpoint counters.
            position_valid: the agent's verdict on the reading's position.
        """
        self._seq += 1
        position = finite_vec(reading.position_enu_m)
        if position is None:
            # Published all the same, flagged invalid, at the last known position:
            # the ground station must see a vehicle whose estimate is gone.
            position = self._last_position_m
        else:
            self._last_position_m = position
        velocity = finite_vec(reading.velocity_enu_mps) or (0.0, 0.0, 0.0)
        yaw = reading.yaw_enu_rad if math.isfinite(reading.yaw_enu_rad) else 0.0
        battery = reading.battery_fraction
        failsafe = flight.safety.primary
        if failsafe is None and not reading.link_ok:
            failsafe = Failsafe.AUTOPILOT_LINK_LOST
        return VehicleState(
            seq=self._seq,
            stamp_s=self._clock.wall_s(),
            vehicle_id=self._vehicle_id,
            position_m=position,
            velocity_mps=velocity,
            yaw_rad=wrap_angle_rad(yaw),
            armed=flight.armed,
            mode=flight.mode,
            failsafe=failsafe,
            battery_fraction=1.0
            if battery is None or not math.isfinite(battery)
            else min(max(battery, 0.0), 1.0),
            setpoints_received=intake.received,
            setpoints_rejected=intake.rejected,
            target_height_m=None if flight.on_ground else height.target_height_m,
            setpoints_not_current=intake.not_current,
            position_valid=position_valid and flight.attached,
            instance_id=self._instance_id,
            prearm_ok=reading.prearm_ok,
            sensors_unhealthy=tuple(
                name[:MAX_SENSOR_NAME_CHARS]
                for name in reading.sensors_unhealthy[:MAX_SENSOR_NAMES]
            ),
        )
