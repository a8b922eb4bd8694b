"""What the agent reads from its vehicle and what it commands, backend-neutral.

These two value types are the whole vocabulary between the agent's logic and a
``VehicleBackend``: a kinematic reading in the project's ENU frame, and an attitude
command in the Pelican model's input convention (pelican-model.md, "State and
inputs"): negative pitch accelerates forward, positive roll to the right, positive
yaw rate turns clockwise seen from above, throttle 0..1.
"""

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class VehicleReading:
    """One sample of the vehicle's state, ENU, as the agent sees it."""

    position_enu_m: Vec3
    """East, north, up [m] in the mission frame; the third value is the height."""
    velocity_enu_mps: Vec3
    """East, north, up velocity [m/s]."""
    yaw_enu_rad: float
    """Heading [rad], counter-clockwise from east."""
    roll_rad: float = 0.0
    """Aviation roll [rad], positive lowers the right side."""
    pitch_rad: float = 0.0
    """Aviation pitch [rad], positive raises the nose."""
    on_ground: bool = False
    """True while the vehicle rests on the ground."""

    @property
    def height_m(self) -> float:
        return self.position_enu_m[2]


@dataclass(frozen=True)
class AttitudeCommand:
    """Attitude and throttle for the flight control system (model convention)."""

    pitch_rad: float
    """Commanded pitch [rad]; negative accelerates forward."""
    roll_rad: float
    """Commanded roll [rad]; positive accelerates to the right."""
    throttle: float
    """Collective throttle, 0..1."""
    yaw_rate_rad_s: float
    """Commanded yaw rate [rad/s]; positive is clockwise seen from above."""


MOTORS_OFF = AttitudeCommand(
    pitch_rad=0.0, roll_rad=0.0, throttle=0.0, yaw_rate_rad_s=0.0
)
"""What a disarmed vehicle is sent."""
