"""What the agent sends its backend each tick, from its flight state.

``Steering`` turns the mode, the setpoint being tracked, the hold point or home and
the height reference into the command of the backend's control interface: an
attitude command from the velocity-height PID (``control``), or a velocity target
whose climb rate comes from the height loop. On the ground it sends motors off
(nothing at all to an autopilot, which also gets nothing while it flies a
manoeuvre of its own or a pilot flies). A failed tick sends ``safe_command``: a
hover, never the last command.

Not thread-safe: the agent calls it under its lock.
"""

from groundstation.protocol import FlightMode
from vehicle_agent import safety
from vehicle_agent.control import (
    ControlTarget,
    VelocityHeightPid,
    climb_rate_for_height,
    position_hold_velocity,
)
from vehicle_agent.flight_state import FlightState
from vehicle_agent.height_reference import HeightReference
from vehicle_agent.modes import AUTOPILOT_MANOEUVRES, ON_GROUND
from vehicle_agent.safety import FailsafeLimits, Fence
from vehicle_agent.setpoint_intake import SetpointIntake
from vehicle_agent.vehicle import (
    MOTORS_OFF,
    AttitudeCommand,
    ControlCommand,
    ControlInterface,
    VehicleReading,
    VelocityCommand,
)


class Steering:
    """The backend's command for the flight state, once per tick."""

    def __init__(
        self,
        *,
        interface: ControlInterface,
        autopilot: bool,
        pid: VelocityHeightPid,
        limits: FailsafeLimits,
        max_climb_mps: float,
        flight: FlightState,
        height: HeightReference,
        intake: SetpointIntake,
    ) -> None:
        """
        Args:
            interface: the command the backend takes.
            autopilot: the backend has an autopilot of its own.
            pid: the velocity-height controller (its gains hold position too).
            limits: the flight limits (the fence's velocity rule).
            max_climb_mps: the height loop's climb limit [m/s].
            flight: the flight state it steers for.
            height: the height reference it steps.
            intake: where the tracked setpoint comes from.
        """
        self._interface = interface
        self._autopilot = autopilot
        self._pid = pid
        self._limits = limits
        self._max_climb_mps = max_climb_mps
        self._flight = flight
        self._height = height
        self._intake = intake

    def reset(self) -> None:
        """Forget the controller's memory (integrators, derivative history)."""
        self._pid.reset()

    def command(
        self, reading: VehicleReading, dt_s: float, fence: Fence
    ) -> ControlCommand | None:
        """The command for this tick.

        Args:
            reading: the vehicle's reading this tick.
            dt_s: the tick's length [s].
            fence: the fence in force this tick.
        """
        flight = self._flight
        height = self._height
        mode = flight.mode
        if self._autopilot:
            if (
                reading.armed is not True
                or mode in ON_GROUND
                or mode is FlightMode.PILOT
                or (mode in AUTOPILOT_MANOEUVRES and flight.autopilot_flies)
            ):
                self._pid.reset()
                if mode is not FlightMode.TAKEOFF:  # its reference is the goal
                    height.reset_to(reading.height_m)
                return None
        elif mode in ON_GROUND or not flight.armed:
            self._pid.reset()
            height.reset_to(reading.height_m)
            return MOTORS_OFF
        position = (reading.position_enu_m[0], reading.position_enu_m[1])
        setpoint = self._intake.setpoint
        home = flight.home_enu_m
        gains = self._pid.gains
        if mode is FlightMode.TRACKING and setpoint is not None:
            velocity = safety.fence_velocity(
                setpoint.velocity_mps, reading.position_enu_m, self._limits, fence
            )
            # Hovering where tracking stops, should the setpoints go stale.
            flight.track(setpoint, position)
        elif flight.brake:
            velocity = (0.0, 0.0)
        elif mode is FlightMode.RETURNING and home is not None:
            velocity = position_hold_velocity(gains, position, home)
        else:
            velocity = position_hold_velocity(gains, position, flight.hold_enu_m)
        climb_rate = height.step(mode, reading.height_m, dt_s)
        yaw_rad = flight.yaw_ref_rad
        if self._interface is ControlInterface.VELOCITY:
            climb = climb_rate_for_height(
                gains, reading.height_m, height.ref_m, climb_rate, self._max_climb_mps
            )
            return VelocityCommand((velocity[0], velocity[1], climb), yaw_rad)
        target = ControlTarget(
            velocity_enu_mps=velocity,
            height_m=height.ref_m,
            yaw_enu_rad=yaw_rad,
            climb_rate_mps=climb_rate,
        )
        return self._pid.step(reading, target, dt_s)

    def safe_command(self) -> ControlCommand | None:
        """What a failed tick sends: a hover, never the last command."""
        flight = self._flight
        reading = flight.reading
        airborne = flight.airborne or (reading is not None and not reading.on_ground)
        if self._autopilot:
            if not airborne or flight.autopilot_flies:
                return None
            return VelocityCommand((0.0, 0.0, 0.0))
        if not airborne or not flight.armed:
            return MOTORS_OFF
        if self._interface is ControlInterface.VELOCITY:
            return VelocityCommand((0.0, 0.0, 0.0))
        return AttitudeCommand(
            pitch_rad=0.0,
            roll_rad=0.0,
            throttle=self._pid.gains.hover_throttle,
            yaw_rate_rad_s=0.0,
        )
