"""What the agent reads from its vehicle and what it commands, backend-neutral.

These value types are the whole vocabulary between the agent's logic and a
``VehicleBackend``: a reading in the project's ENU frame (kinematics, and the
health a flight controller reports: armed, position validity, battery, link), and
one of two commands, for the two control interfaces (``ControlInterface``):

- an attitude command in the Pelican model's input convention (pelican-model.md,
  "State and inputs"): negative pitch accelerates forward, positive roll to the
  right, positive yaw rate turns clockwise seen from above, throttle 0..1 — the
  agent's own velocity-height PID flies the vehicle, as in the paper;
- a velocity command (ENU velocity and an optional heading) for a flight
  controller that runs its own velocity loop (ArduCopter's GUIDED velocity
  targets); the agent's height controller supplies the vertical speed.
"""

import enum
import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


def finite_vec(vector: Vec3) -> Vec3 | None:
    """``vector`` as plain floats, or None if any component is not finite."""
    if not all(math.isfinite(x) for x in vector):
        return None
    return (float(vector[0]), float(vector[1]), float(vector[2]))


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
    battery_fraction: float | None = None
    """Remaining battery, 0..1; None if the vehicle does not report one."""
    position_valid: bool = True
    """The position estimate is usable (the flight controller's own verdict: EKF
    flags and GPS fix for an autopilot; the agent also checks finiteness and age)."""
    armed: bool | None = None
    """The flight controller's armed state; None when the agent's own state is the
    truth (a simulated vehicle without an autopilot)."""
    autopilot_mode: str | None = None
    """The autopilot's flight mode by name (``GUIDED``, ``LAND``, ``RTL``, ...);
    None without an autopilot."""
    link_ok: bool = True
    """The link to the flight controller is up (its heartbeat is current)."""
    age_s: float = 0.0
    """How old the position is [s] (time since the backend last heard of it)."""
    prearm_ok: bool | None = None
    """The flight controller's pre-arm checks pass; None when it does not say."""
    sensors_unhealthy: tuple[str, ...] = ()
    """The flight controller's enabled sensors that report unhealthy, by name."""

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
    heading_enu_rad: float | None = None
    """The heading the yaw rate steers to [rad, ENU], for a flight controller that
    takes a heading rather than a rate (ArduCopter's attitude quaternion)."""


@dataclass(frozen=True)
class VelocityCommand:
    """A velocity target for a flight controller's own velocity loop (ENU)."""

    velocity_enu_mps: Vec3
    """East, north, up velocity [m/s]; up comes from the agent's height loop."""
    yaw_enu_rad: float | None = None
    """Heading to hold [rad], counter-clockwise from east; None keeps the
    autopilot's."""


class ControlInterface(enum.StrEnum):
    """Which command a backend takes."""

    ATTITUDE = "attitude"
    """``AttitudeCommand``: the agent's velocity-height PID flies the vehicle."""
    VELOCITY = "velocity"
    """``VelocityCommand``: the flight controller's velocity loop flies it."""


ControlCommand = AttitudeCommand | VelocityCommand
"""What a backend is sent once per tick."""


MOTORS_OFF = AttitudeCommand(
    pitch_rad=0.0, roll_rad=0.0, throttle=0.0, yaw_rate_rad_s=0.0
)
"""What a disarmed vehicle is sent."""
