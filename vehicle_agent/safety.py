"""The agent's failsafe state machine, as pure decisions with explicit limits
(docs/architecture.md, "Failsafes").

``decide(state, inputs, limits)`` is a pure function: the failsafes in force before,
what the agent observes now (setpoint age, planner liveliness, position and its
validity, battery, the fence, its own health), and the limits in; the failsafes in
force after, the action to take and the failsafes entered and left out. The agent
turns the action into flight modes and publishes every failsafe entered or left
as an Event. Failsafes, by priority (the first one in force decides):

=====================  ===========================================  ==============
trigger                condition                                    action
=====================  ===========================================  ==============
emergency              operator KILL (set by the agent)             latched
link lost              flying, no fresh setpoint for                LAND, latched
                       ``link_lost_s`` (or none at all for
                       ``idle_hover_s`` after take-off: a mission
                       takes off before it plans)
planner lost           flying, planner liveliness gone for          LAND, latched
                       ``planner_lost_s`` (counted from when the
                       vehicle started flying, if later)
battery critical       airborne, charge at most                     LAND, latched
                       ``battery_critical_fraction``
position invalid       airborne, the estimate flagged invalid,      BRAKE; LAND
                       NaN, or older than ``position_stale_s``      after a while
battery low            flying, charge at most                       RTL or LAND,
                       ``battery_low_fraction``                     latched
geofence               airborne outside the radius or ceiling       RETURN; LAND
                       (flying: or below the floor) of the          after a while
                       stricter of the local and mission fences
autopilot link lost    the flight controller's heartbeat is gone    none (its own
                                                                    failsafe acts)
agent fault            the agent's own tick failed                  HOLD
duplicate id           another agent claims this vehicle id         HOLD
setpoint stale         newest setpoint older than its ttl_s         HOLD
=====================  ===========================================  ==============

"After a while" is ``position_invalid_land_s`` and ``geofence_land_s``; RTL or LAND
is ``battery_low_action``.

A latched failsafe stays until :func:`reset`, which only an operator command causes
(RESET, or a new TAKEOFF once landed); so does a hold that escalated to a landing
(position invalid, geofence). Holds clear by themselves: the stale hold as soon as
a setpoint is fresh again (necessarily one received after the hold began), the
geofence once the vehicle is back inside by ``geofence_margin_m``.

Before a take-off, :func:`preflight_refusal` names the first reason not to fly: an
invalid position, a battery below ``battery_takeoff_fraction``, a position outside
the fence, a duplicate id. Setpoint validation against the agent's flight limits
(tighter than the wire protocol's bounds) lives here too: :func:`setpoint_rejection`.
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
    RETURN_TO_LAUNCH = "return_to_launch"
    """Fly back to the launch point and land there."""
    BRAKE = "brake"
    """Stop horizontally and keep the height, without trusting the position."""


LATCHING = frozenset(
    {
        Failsafe.LINK_LOST,
        Failsafe.PLANNER_LOST,
        Failsafe.IDLE_TIMEOUT,
        Failsafe.EMERGENCY,
        Failsafe.BATTERY_CRITICAL,
        Failsafe.BATTERY_LOW,
    }
)
"""Failsafes that stay in force until an explicit reset."""

LANDING = frozenset(
    {
        Failsafe.LINK_LOST,
        Failsafe.PLANNER_LOST,
        Failsafe.IDLE_TIMEOUT,
        Failsafe.EMERGENCY,
        Failsafe.BATTERY_CRITICAL,
    }
)
"""Latched failsafes whose action is to land."""

_PRIORITY = (
    Failsafe.EMERGENCY,
    Failsafe.LINK_LOST,
    Failsafe.PLANNER_LOST,
    Failsafe.IDLE_TIMEOUT,
    Failsafe.BATTERY_CRITICAL,
    Failsafe.POSITION_INVALID,
    Failsafe.BATTERY_LOW,
    Failsafe.GEOFENCE,
    Failsafe.AUTOPILOT_LINK_LOST,
    Failsafe.AGENT_FAULT,
    Failsafe.DUPLICATE_ID,
    Failsafe.SETPOINT_STALE,
)

_ESCALATING = (Failsafe.POSITION_INVALID, Failsafe.GEOFENCE)
"""Holds that become a latched landing when they last too long."""


@dataclass(frozen=True)
class FailsafeLimits:
    """Timeouts and the flight envelope of one vehicle (SI units)."""

    link_lost_s: float = 5.0
    """No fresh setpoint for this long while flying: land [s]."""
    planner_lost_s: float = 5.0
    """Planner liveliness gone this long while flying: land [s]."""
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
    geofence_land_s: float = 20.0
    """Outside the fence this long (returning did not work): land [s]."""
    position_stale_s: float = 1.0
    """A position estimate older than this is invalid [s]."""
    position_invalid_land_s: float = 5.0
    """Braked without a valid position this long: land [s]."""
    battery_takeoff_fraction: float = 0.4
    """No take-off below this charge."""
    battery_low_fraction: float = 0.25
    """Flying at or below this charge: ``battery_low_action``."""
    battery_critical_fraction: float = 0.12
    """Airborne at or below this charge: land where the vehicle is."""
    battery_low_action: FailsafeAction = FailsafeAction.RETURN_TO_LAUNCH
    """What a low battery does: return to launch (default) or land."""
    max_clock_skew_s: float = 2.0
    """A setpoint stamped further than this from the agent's wall clock is not
    current [s]: the ground station and the companion computers must keep their
    clocks synchronised (NTP or chrony) to well within it."""

    def __post_init__(self) -> None:
        if self.battery_low_action not in (
            FailsafeAction.RETURN_TO_LAUNCH,
            FailsafeAction.LAND,
        ):
            raise ValueError("battery_low_action must be return_to_launch or land")
        if not (
            0.0
            <= self.battery_critical_fraction
            <= self.battery_low_fraction
            <= self.battery_takeoff_fraction
            <= 1.0
        ):
            raise ValueError(
                "battery fractions must satisfy 0 <= critical <= low <= takeoff <= 1"
            )
        for name in (
            "link_lost_s",
            "planner_lost_s",
            "idle_hover_s",
            "max_setpoint_ttl_s",
            "max_speed_mps",
            "geofence_radius_m",
            "geofence_land_s",
            "position_stale_s",
            "position_invalid_land_s",
            "max_clock_skew_s",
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
class Fence:
    """The geofence in force: a cylinder around the mission origin (ENU metres)."""

    radius_m: float
    floor_m: float
    ceiling_m: float
    margin_m: float
    """How far back inside the vehicle must be before the geofence hold clears."""

    @classmethod
    def local(cls, limits: FailsafeLimits) -> "Fence":
        """The agent's own fence, from its limits."""
        return cls(
            limits.geofence_radius_m,
            limits.geofence_floor_m,
            limits.geofence_ceiling_m,
            limits.geofence_margin_m,
        )

    def stricter(self, radius_m: float, floor_m: float, ceiling_m: float) -> "Fence":
        """The intersection of this fence and another (the mission's).

        A mission fence that would leave no room (its floor above this ceiling)
        cannot be flown: the intersection keeps this fence's floor and ceiling.
        """
        radius = min(self.radius_m, radius_m)
        floor = max(self.floor_m, floor_m)
        ceiling = min(self.ceiling_m, ceiling_m)
        if not (math.isfinite(radius) and radius > self.margin_m and floor < ceiling):
            return self
        return Fence(radius, floor, ceiling, self.margin_m)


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
    airborne: bool = False
    """Off the ground in any mode: flying, taking off, landing or returning."""
    position_valid: bool = True
    """The estimate is flagged valid, finite and fresh (the agent's verdict)."""
    battery_fraction: float | None = None
    """Remaining charge, 0..1; None if the vehicle reports none."""
    fence: Fence | None = None
    """The fence in force; None for the limits' own."""
    autopilot_link_ok: bool = True
    agent_fault: bool = False
    """The agent's previous tick failed."""
    duplicate_id: bool = False
    """Another agent process claims this vehicle id."""


@dataclass(frozen=True)
class SafetyState:
    """The failsafes in force, and the holds that escalated to a landing."""

    active: frozenset[Failsafe] = frozenset()
    escalated: frozenset[Failsafe] = frozenset()
    """Holds (position invalid, geofence) that lasted too long: landing, latched."""
    since_s: tuple[tuple[Failsafe, float], ...] = ()
    """When each escalating hold in force began [s, agent monotonic clock]."""

    @property
    def latched(self) -> Failsafe | None:
        """The highest-priority latched failsafe, if any."""
        for failsafe in _PRIORITY:
            if failsafe in self.escalated or (
                failsafe in LATCHING and failsafe in self.active
            ):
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


def _fence(limits: FailsafeLimits, fence: Fence | None) -> Fence:
    return fence if fence is not None else Fence.local(limits)


def outside_geofence(
    position_enu_m: tuple[float, float, float],
    limits: FailsafeLimits,
    margin_m: float = 0.0,
    *,
    fence: Fence | None = None,
    check_floor: bool = True,
) -> bool:
    """True if the position is outside the fence shrunk by ``margin_m``.

    A non-finite position is never inside. ``check_floor`` False leaves the floor
    out (taking off and landing cross it).
    """
    f = _fence(limits, fence)
    east, north, up = position_enu_m
    if not (math.isfinite(east) and math.isfinite(north) and math.isfinite(up)):
        return True
    return (
        math.hypot(east, north) > f.radius_m - margin_m
        or (check_floor and up < f.floor_m + margin_m)
        or up > f.ceiling_m - margin_m
    )


def inside_geofence_point(
    position_enu_m: tuple[float, float, float],
    limits: FailsafeLimits,
    fence: Fence | None = None,
) -> tuple[float, float, float]:
    """The nearest point at least the fence's margin inside the fence."""
    f = _fence(limits, fence)
    east, north, up = position_enu_m
    radius = f.radius_m - f.margin_m
    distance = math.hypot(east, north)
    if distance > radius:
        east, north = east * radius / distance, north * radius / distance
    low = f.floor_m + f.margin_m
    high = f.ceiling_m - f.margin_m
    return east, north, min(max(up, low), high)


def fence_velocity(
    velocity_enu_mps: tuple[float, float],
    position_enu_m: tuple[float, float, float],
    limits: FailsafeLimits,
    fence: Fence | None = None,
) -> tuple[float, float]:
    """Drop the outward radial part of a target velocity near or beyond the fence.

    Within the fence's margin of the radius (or outside it) a setpoint may move
    the vehicle along the fence or back inside, never further out.
    """
    f = _fence(limits, fence)
    east, north, _ = position_enu_m
    distance = math.hypot(east, north)
    if not distance >= f.radius_m - f.margin_m or distance == 0:
        return velocity_enu_mps
    re, rn = east / distance, north / distance
    outward = velocity_enu_mps[0] * re + velocity_enu_mps[1] * rn
    if outward <= 0.0:
        return velocity_enu_mps
    return velocity_enu_mps[0] - outward * re, velocity_enu_mps[1] - outward * rn


def _observe(
    state: SafetyState, inputs: SafetyInputs, limits: FailsafeLimits
) -> set[Failsafe]:
    """The failsafes whose trigger holds at this tick (latched ones kept)."""
    active = set(state.active & LATCHING)
    now = inputs.now_s
    if inputs.flying:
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
    airborne = inputs.airborne or inputs.flying
    battery = inputs.battery_fraction
    if airborne and battery is not None:
        if battery <= limits.battery_critical_fraction:
            active.add(Failsafe.BATTERY_CRITICAL)
        elif inputs.flying and battery <= limits.battery_low_fraction:
            active.add(Failsafe.BATTERY_LOW)
    if airborne and not inputs.position_valid:
        active.add(Failsafe.POSITION_INVALID)
    elif airborne:
        was_outside = Failsafe.GEOFENCE in state.active
        fence = _fence(limits, inputs.fence)
        margin_m = fence.margin_m if was_outside else 0.0
        if outside_geofence(
            inputs.position_enu_m,
            limits,
            margin_m,
            fence=fence,
            check_floor=inputs.flying,
        ):
            active.add(Failsafe.GEOFENCE)
    if not inputs.autopilot_link_ok:
        active.add(Failsafe.AUTOPILOT_LINK_LOST)
    if inputs.agent_fault:
        active.add(Failsafe.AGENT_FAULT)
    if inputs.duplicate_id:
        active.add(Failsafe.DUPLICATE_ID)
    return active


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
    active = _observe(state, inputs, limits)
    escalated = set(state.escalated)
    previous_since = dict(state.since_s)
    since: dict[Failsafe, float] = {}
    land_after_s = {
        Failsafe.POSITION_INVALID: limits.position_invalid_land_s,
        Failsafe.GEOFENCE: limits.geofence_land_s,
    }
    for failsafe in _ESCALATING:
        if failsafe in active:
            began_s = previous_since.get(failsafe, inputs.now_s)
            since[failsafe] = began_s
            if inputs.now_s - began_s > land_after_s[failsafe]:
                escalated.add(failsafe)
    active |= escalated
    new_state = SafetyState(
        frozenset(active), frozenset(escalated), tuple(sorted(since.items()))
    )
    primary = new_state.primary
    action = FailsafeAction.NONE
    for failsafe in _PRIORITY:
        if failsafe not in new_state.active:
            continue
        if failsafe in LANDING or failsafe in new_state.escalated:
            action = FailsafeAction.LAND
        elif failsafe is Failsafe.BATTERY_LOW:
            action = limits.battery_low_action
        elif failsafe is Failsafe.POSITION_INVALID:
            action = FailsafeAction.BRAKE
        elif failsafe is Failsafe.GEOFENCE:
            action = FailsafeAction.RETURN
        elif failsafe is Failsafe.AUTOPILOT_LINK_LOST:
            action = FailsafeAction.NONE
        else:
            action = FailsafeAction.HOLD
        break
    entered = tuple(f for f in _PRIORITY if f in new_state.active - state.active)
    left = tuple(f for f in _PRIORITY if f in state.active - new_state.active)
    return SafetyDecision(new_state, action, primary, entered, left)


def latch(state: SafetyState, failsafe: Failsafe) -> SafetyState:
    """Force a failsafe into the state (the agent's operator emergency)."""
    return SafetyState(state.active | {failsafe}, state.escalated, state.since_s)


def reset(state: SafetyState) -> SafetyState:
    """Clear every failsafe: only on an operator's RESET or new TAKEOFF."""
    del state
    return SafetyState()


def preflight_refusal(
    position_enu_m: tuple[float, float, float],
    position_valid: bool,
    battery_fraction: float | None,
    limits: FailsafeLimits,
    *,
    fence: Fence | None = None,
    duplicate_id: bool = False,
) -> str | None:
    """Why the vehicle must not take off now, or None (pre-arm; docs/architecture.md,
    "Failsafes")."""
    if duplicate_id:
        return "another agent claims this vehicle id"
    if not position_valid:
        return "no valid position estimate (EKF, GPS fix)"
    if battery_fraction is not None and not (
        battery_fraction >= limits.battery_takeoff_fraction
    ):
        return (
            f"battery {battery_fraction:.0%} below the take-off threshold "
            f"{limits.battery_takeoff_fraction:.0%}"
        )
    if outside_geofence(position_enu_m, limits, fence=fence, check_floor=False):
        return "outside the geofence"
    return None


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
