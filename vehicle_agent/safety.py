"""The failsafe state machine of DESIGN §6, as pure decisions with explicit limits.

``decide(state, inputs, limits)`` is a pure function: the failsafes in force before,
what the agent observes now (setpoint age, planner liveliness, position), and the
limits in; the failsafes in force after, the action to take and the failsafes
entered and left out. The agent turns the action into flight modes and publishes
every failsafe entered or left as an Event. Failsafes, by priority:

=====================  =============================================  ===========
trigger                condition                                      action
=====================  =============================================  ===========
link lost              flying, no fresh setpoint for ``link_lost_s``  LAND, latched
                       (or none at all for ``idle_hover_s`` after
                       take-off: a mission takes off before it plans)
planner lost           flying, planner liveliness gone for            LAND, latched
                       ``planner_lost_s`` (counted from when the
                       vehicle started flying, if later)
emergency              operator KILL (set by the agent)               latched
geofence               outside radius, floor or ceiling               RETURN
setpoint stale         newest setpoint older than its ttl_s           HOLD
=====================  =============================================  ===========

A latched failsafe stays until :func:`reset`, which only an operator command causes
(RESET, or a new TAKEOFF once landed). Holds clear by themselves: the stale hold as
soon as a setpoint is fresh again (necessarily one received after the hold began),
the geofence once the vehicle is back inside by ``geofence_margin_m``.

Setpoint validation against the agent's flight limits (tighter than the wire
protocol's bounds) lives here too: :func:`setpoint_rejection`.
"""

import enum
import math
from dataclasses import dataclass

from groundstation.protocol import Failsafe, Setpoint


class FailsafeAction(enum.StrEnum):
    """What the failsafes require of the mode logic."""

    NONE = "none"
    """Fly as commanded."""
    HOLD = "hold"
    """Hover in place (the position where the hold began)."""
    RETURN = "return"
    """Hold at the nearest point inside the geofence; ignore setpoints."""
    LAND = "land"
    """Land now, wherever the vehicle is."""


LATCHING = frozenset(
    {
        Failsafe.LINK_LOST,
        Failsafe.PLANNER_LOST,
        Failsafe.IDLE_TIMEOUT,
        Failsafe.EMERGENCY,
    }
)
"""Failsafes that stay in force until an explicit reset."""

_PRIORITY = (
    Failsafe.EMERGENCY,
    Failsafe.LINK_LOST,
    Failsafe.PLANNER_LOST,
    Failsafe.IDLE_TIMEOUT,
    Failsafe.GEOFENCE,
    Failsafe.SETPOINT_STALE,
)


@dataclass(frozen=True)
class FailsafeLimits:
    """Timeouts and the flight envelope of one vehicle (SI units)."""

    link_lost_s: float = 5.0
    """No fresh setpoint for this long while flying: land (DESIGN §6)."""
    planner_lost_s: float = 5.0
    """Planner liveliness gone this long while flying: land (DESIGN §6)."""
    idle_hover_s: float = 60.0
    """Hovering after take-off with no setpoint at all for this long: land."""
    max_setpoint_ttl_s: float = 2.0
    """A setpoint's own ttl_s is capped at this, so a sender cannot disable holds."""
    max_speed_mps: float = 5.0
    """Setpoints asking for a faster horizontal speed are rejected."""
    min_height_m: float = 0.5
    """Setpoints below this height are rejected."""
    max_height_m: float = 30.0
    """Setpoints above this height are rejected."""
    geofence_radius_m: float = 100.0
    """Horizontal distance from the mission origin beyond which the vehicle returns."""
    geofence_floor_m: float = 0.3
    """Height below which a flying vehicle returns (take-off and landing exempt)."""
    geofence_ceiling_m: float = 35.0
    """Height above which the vehicle returns."""
    geofence_margin_m: float = 1.0
    """How far back inside the fence the vehicle must be before the hold clears."""

    def __post_init__(self) -> None:
        for name in (
            "link_lost_s",
            "planner_lost_s",
            "idle_hover_s",
            "max_setpoint_ttl_s",
            "max_speed_mps",
            "geofence_radius_m",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        if not self.min_height_m < self.max_height_m:
            raise ValueError("min_height_m must be below max_height_m")
        if not self.geofence_floor_m < self.geofence_ceiling_m:
            raise ValueError("geofence_floor_m must be below geofence_ceiling_m")
        if not 0.0 <= self.geofence_margin_m < self.geofence_radius_m:
            raise ValueError("geofence_margin_m must be in [0, geofence_radius_m)")


@dataclass(frozen=True)
class SafetyInputs:
    """What the agent observes at one tick, on its own monotonic clock."""

    now_s: float
    flying: bool
    """True in HOVER, TRACKING and HOLD: the modes the planner's failsafes guard."""
    flying_since_s: float
    """When the vehicle last started flying (take-off complete)."""
    last_setpoint_s: float | None
    """Arrival of the newest valid setpoint since ``flying_since_s``; None if none."""
    setpoint_ttl_s: float
    """The newest valid setpoint's time-to-live."""
    planner_lost_since_s: float | None
    """When the planner's liveliness token went away; None while present or never
    seen (a mission takes off before its planner starts)."""
    position_enu_m: tuple[float, float, float]


@dataclass(frozen=True)
class SafetyState:
    """The failsafes in force."""

    active: frozenset[Failsafe] = frozenset()

    @property
    def latched(self) -> Failsafe | None:
        """The highest-priority latched failsafe, if any."""
        for failsafe in _PRIORITY:
            if failsafe in LATCHING and failsafe in self.active:
                return failsafe
        return None

    @property
    def primary(self) -> Failsafe | None:
        """The failsafe that decides the action (highest priority)."""
        for failsafe in _PRIORITY:
            if failsafe in self.active:
                return failsafe
        return None


@dataclass(frozen=True)
class SafetyDecision:
    state: SafetyState
    action: FailsafeAction
    failsafe: Failsafe | None
    """The failsafe behind the action (the one to report), or None."""
    entered: tuple[Failsafe, ...] = ()
    left: tuple[Failsafe, ...] = ()


def outside_geofence(
    position_enu_m: tuple[float, float, float],
    limits: FailsafeLimits,
    margin_m: float = 0.0,
) -> bool:
    """True if the position is outside the fence shrunk by ``margin_m``."""
    east, north, up = position_enu_m
    return (
        math.hypot(east, north) > limits.geofence_radius_m - margin_m
        or up < limits.geofence_floor_m + margin_m
        or up > limits.geofence_ceiling_m - margin_m
    )


def inside_geofence_point(
    position_enu_m: tuple[float, float, float], limits: FailsafeLimits
) -> tuple[float, float, float]:
    """The nearest point at least ``geofence_margin_m`` inside the fence."""
    east, north, up = position_enu_m
    radius = limits.geofence_radius_m - limits.geofence_margin_m
    distance = math.hypot(east, north)
    if distance > radius:
        east, north = east * radius / distance, north * radius / distance
    low = limits.geofence_floor_m + limits.geofence_margin_m
    high = limits.geofence_ceiling_m - limits.geofence_margin_m
    return east, north, min(max(up, low), high)


def fence_velocity(
    velocity_enu_mps: tuple[float, float],
    position_enu_m: tuple[float, float, float],
    limits: FailsafeLimits,
) -> tuple[float, float]:
    """Drop the outward radial part of a target velocity near or beyond the fence.

    Within ``geofence_margin_m`` of the radius (or outside it) a setpoint may move
    the vehicle along the fence or back inside, never further out.
    """
    east, north, _ = position_enu_m
    distance = math.hypot(east, north)
    if distance < limits.geofence_radius_m - limits.geofence_margin_m or distance == 0:
        return velocity_enu_mps
    re, rn = east / distance, north / distance
    outward = velocity_enu_mps[0] * re + velocity_enu_mps[1] * rn
    if outward <= 0.0:
        return velocity_enu_mps
    return velocity_enu_mps[0] - outward * re, velocity_enu_mps[1] - outward * rn


def decide(
    state: SafetyState, inputs: SafetyInputs, limits: FailsafeLimits
) -> SafetyDecision:
    """Update the failsafes in force and say what the vehicle must do.

    Args:
        state: the failsafes in force after the previous tick.
        inputs: this tick's observations.
        limits: timeouts and envelope.

    Returns:
        The new state, the action, the failsafe to report, and the failsafes
        entered and left at this tick.
    """
    active = set(state.active & LATCHING)
    if inputs.flying:
        now = inputs.now_s
        if inputs.last_setpoint_s is None:
            if now - inputs.flying_since_s > limits.idle_hover_s:
                active.add(Failsafe.IDLE_TIMEOUT)
        else:
            age_s = now - inputs.last_setpoint_s
            if age_s > limits.link_lost_s:
                active.add(Failsafe.LINK_LOST)
            ttl_s = min(inputs.setpoint_ttl_s, limits.max_setpoint_ttl_s)
            if age_s > ttl_s:
                active.add(Failsafe.SETPOINT_STALE)
        if inputs.planner_lost_since_s is not None:
            lost_since_s = max(inputs.planner_lost_since_s, inputs.flying_since_s)
            if now - lost_since_s > limits.planner_lost_s:
                active.add(Failsafe.PLANNER_LOST)
        was_outside = Failsafe.GEOFENCE in state.active
        margin_m = limits.geofence_margin_m if was_outside else 0.0
        if outside_geofence(inputs.position_enu_m, limits, margin_m):
            active.add(Failsafe.GEOFENCE)
    new_state = SafetyState(frozenset(active))
    primary = new_state.primary
    if new_state.latched is not None:
        action = FailsafeAction.LAND
    elif primary is Failsafe.GEOFENCE:
        action = FailsafeAction.RETURN
    elif primary is Failsafe.SETPOINT_STALE:
        action = FailsafeAction.HOLD
    else:
        action = FailsafeAction.NONE
    entered = tuple(f for f in _PRIORITY if f in new_state.active - state.active)
    left = tuple(f for f in _PRIORITY if f in state.active - new_state.active)
    return SafetyDecision(new_state, action, primary, entered, left)


def latch(state: SafetyState, failsafe: Failsafe) -> SafetyState:
    """Force a failsafe into the state (the agent's operator emergency)."""
    return SafetyState(state.active | {failsafe})


def reset(state: SafetyState) -> SafetyState:
    """Clear every failsafe: only on an operator's RESET or new TAKEOFF."""
    del state
    return SafetyState()


def setpoint_rejection(
    setpoint: Setpoint, vehicle_id: str, limits: FailsafeLimits
) -> str | None:
    """Why ``setpoint`` must be rejected by this vehicle, or None if it is valid.

    The codec has already rejected non-finite and wildly out-of-range numbers;
    this applies the agent's own flight limits.
    """
    if setpoint.vehicle_id != vehicle_id:
        return f"for vehicle {setpoint.vehicle_id!r}, not {vehicle_id!r}"
    values = (*setpoint.velocity_mps, setpoint.height_m, setpoint.ttl_s)
    if not all(math.isfinite(x) for x in values):
        return "non-finite value"
    speed = math.hypot(*setpoint.velocity_mps)
    if speed > limits.max_speed_mps:
        return f"speed {speed:.2f} m/s > {limits.max_speed_mps} m/s"
    if not limits.min_height_m <= setpoint.height_m <= limits.max_height_m:
        return (
            f"height {setpoint.height_m:.2f} m outside "
            f"[{limits.min_height_m}, {limits.max_height_m}] m"
        )
    if setpoint.heading_rad is not None and not math.isfinite(setpoint.heading_rad):
        return "non-finite heading"
    if setpoint.ttl_s <= 0.0:
        return "ttl_s must be positive"
    return None
