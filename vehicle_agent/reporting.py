"""What an agent tells the ground station: its vehicle's state and failsafe details.

Functions of the agent (called under its lock by ``VehicleAgent.tick``): the
``VehicleState`` it publishes, always with finite numbers (a vehicle whose estimate
is gone is published at its last known position, flagged invalid, so the ground
station sees it), and the words that go with a failsafe as it is entered.
"""

import math
from typing import TYPE_CHECKING

from groundstation.protocol import Failsafe, VehicleState
from vehicle_agent.control import wrap_angle_rad
from vehicle_agent.modes import ON_GROUND
from vehicle_agent.vehicle import VehicleReading

if TYPE_CHECKING:
    from vehicle_agent.agent import VehicleAgent


def failsafe_detail(agent: "VehicleAgent", failsafe: Failsafe) -> str:
    """What the operator needs to know of a failsafe as it is entered."""
    reading = agent._reading
    if reading is None:
        return ""
    e, n, u = reading.position_enu_m
    where = f"at ({e:.1f}, {n:.1f}, {u:.1f}) m"
    if failsafe is Failsafe.GEOFENCE:
        f = agent._fence()
        return (
            f"{where}; fence radius {f.radius_m:.1f} m, floor {f.floor_m:.1f} m, "
            f"ceiling {f.ceiling_m:.1f} m"
        )
    if failsafe in (Failsafe.BATTERY_LOW, Failsafe.BATTERY_CRITICAL):
        battery = reading.battery_fraction
        return f"{where}; battery {battery:.0%}" if battery is not None else where
    if failsafe is Failsafe.POSITION_INVALID:
        return f"estimate flagged {reading.position_valid}, age {reading.age_s:.1f} s"
    return where


def vehicle_state(agent: "VehicleAgent", reading: VehicleReading) -> VehicleState:
    agent._state_seq += 1
    position = finite_vec(reading.position_enu_m)
    if position is None:
        # Published all the same, flagged invalid, at the last known position:
        # the ground station must see a vehicle whose estimate is gone.
        position = agent._last_position_m
    else:
        agent._last_position_m = position
    velocity = finite_vec(reading.velocity_enu_mps) or (0.0, 0.0, 0.0)
    yaw = reading.yaw_enu_rad if math.isfinite(reading.yaw_enu_rad) else 0.0
    battery = reading.battery_fraction
    failsafe = agent._safety.primary
    if failsafe is None and not reading.link_ok:
        failsafe = Failsafe.AUTOPILOT_LINK_LOST
    return VehicleState(
        seq=agent._state_seq,
        stamp_s=agent._clock.wall_s(),
        vehicle_id=agent.vehicle_id,
        position_m=position,
        velocity_mps=velocity,
        yaw_rad=wrap_angle_rad(yaw),
        armed=agent._armed,
        mode=agent._mode,
        failsafe=failsafe,
        battery_fraction=1.0
        if battery is None or not math.isfinite(battery)
        else min(max(battery, 0.0), 1.0),
        setpoints_received=agent._setpoints_received,
        setpoints_rejected=agent._setpoints_rejected
        + agent._link.setpoint_decode_rejections(),
        target_height_m=None if agent._mode in ON_GROUND else agent._target_height_m(),
        setpoints_not_current=agent._setpoints_not_current,
        position_valid=agent._position_valid(reading) and agent._attached,
        instance_id=agent.instance_id,
        prearm_ok=reading.prearm_ok,
        sensors_unhealthy=tuple(name[:128] for name in reading.sensors_unhealthy[:32]),
    )


def finite_vec(
    vector: tuple[float, float, float],
) -> tuple[float, float, float] | None:
    if not all(math.isfinite(x) for x in vector):
        return None
    return (float(vector[0]), float(vector[1]), float(vector[2]))
