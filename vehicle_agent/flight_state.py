"""The agent's flight state: mode, armed, failsafes, and the transitions between.

``FlightState`` is the one writer of what the agent believes about its vehicle:
the flight mode (and since when), whether it is armed, attached and flown by its
autopilot, the failsafes in force, an operator's hold, and the points its modes
fly to (the hold point, home, the heading, the height goal through the shared
``HeightReference``). Everything else reads it and changes it only through the
transitions below, each of which queues the events it causes (MODE_CHANGED,
FAILSAFE_ENTERED, FAILSAFE_LEFT) on the agent's ``EventQueue``. Modes::

    DISARMED ─ARM→ LANDED ─TAKEOFF→ TAKEOFF → HOVER → TRACKING ⇄ HOLD
                                                   ↘     ↓     ↙
                                     RETURNING →  LANDING → LANDED (disarmed)
    KILL: → DISARMED from anywhere (motors off).

It decides *how* a transition changes the state; *when* to make one is the loop's
(``agent``), the failsafes' (``safety``) and the operator's (``commands``). With an
autopilot of its own, ``follow_autopilot`` maps what the autopilot reports (its
failsafes, a disarm, a pilot's mode) onto the agent's mode.

Not thread-safe: the agent's lock guards it, for the loop and the command thread.
"""

import logging
from collections.abc import Callable

from groundstation.protocol import Event, EventKind, Failsafe, FlightMode, Setpoint
from vehicle_agent import safety
from vehicle_agent.clock import Clock
from vehicle_agent.events import EventQueue
from vehicle_agent.height_reference import HeightReference
from vehicle_agent.modes import (
    AGENT_AUTOPILOT_MODES,
    AIRBORNE,
    AUTOPILOT_MANOEUVRES,
    FLYING,
    ON_GROUND,
)
from vehicle_agent.safety import SafetyState
from vehicle_agent.vehicle import VehicleReading, finite_vec

_log = logging.getLogger(__name__)

Point2 = tuple[float, float]


class FlightState:
    """What the agent believes about its vehicle, changed only by transitions."""

    def __init__(
        self,
        vehicle_id: str,
        clock: Clock,
        *,
        min_height_m: float,
        height: HeightReference,
        events: EventQueue,
        describe_failsafe: Callable[[Failsafe], str],
    ) -> None:
        """
        Args:
            vehicle_id: for the log.
            clock: stamps when a mode began (monotonic).
            min_height_m: the lowest height a hold or a return flies at [m].
            height: the height reference whose goal the transitions set.
            events: where the transitions queue their events.
            describe_failsafe: the detail of a failsafe as it is entered.
        """
        self._vehicle_id = vehicle_id
        self._clock = clock
        self._min_height_m = min_height_m
        self._height = height
        self._events = events
        self._describe_failsafe = describe_failsafe
        self._reading: VehicleReading | None = None
        self._mode = FlightMode.DISARMED
        self._mode_since_s = 0.0
        self._armed = False
        self._attached = False
        self._autopilot_flies = False
        self._manoeuvre_seen = False
        self._operator_hold = False
        self._brake = False
        self._safety = SafetyState()
        self._flying_since_s = 0.0
        self._hold_enu_m: Point2 = (0.0, 0.0)
        self._home_enu_m: Point2 | None = None
        self._yaw_ref_rad = 0.0

    # ------------------------------------------------------------------ reads

    @property
    def reading(self) -> VehicleReading | None:
        """The vehicle's newest reading; None before the first."""
        return self._reading

    @property
    def mode(self) -> FlightMode:
        return self._mode

    @property
    def mode_since_s(self) -> float:
        """When the current mode began [s, monotonic]."""
        return self._mode_since_s

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def attached(self) -> bool:
        """The agent has taken its vehicle over (its first linked reading)."""
        return self._attached

    @property
    def autopilot_flies(self) -> bool:
        """The autopilot flies the current take-off, landing or return itself."""
        return self._autopilot_flies

    @property
    def operator_hold(self) -> bool:
        """An operator's HOLD is in force: setpoints do not resume tracking."""
        return self._operator_hold

    @property
    def brake(self) -> bool:
        """Braking without a valid position (no position hold)."""
        return self._brake

    @property
    def safety(self) -> SafetyState:
        """The failsafes in force."""
        return self._safety

    @property
    def flying_since_s(self) -> float:
        """When the vehicle last started flying (take-off complete) [s]."""
        return self._flying_since_s

    @property
    def hold_enu_m(self) -> Point2:
        """Where a hold, a brake's end or a landing keeps the vehicle (E, N) [m]."""
        return self._hold_enu_m

    @property
    def home_enu_m(self) -> Point2 | None:
        """The launch point (E, N) [m]; None before a take-off or attach in flight."""
        return self._home_enu_m

    @property
    def yaw_ref_rad(self) -> float:
        """The heading to fly [rad, ENU]."""
        return self._yaw_ref_rad

    @property
    def on_ground(self) -> bool:
        return self._mode in ON_GROUND

    @property
    def airborne(self) -> bool:
        """The agent believes the vehicle is off the ground."""
        return self._mode in AIRBORNE

    @property
    def flying(self) -> bool:
        """HOVER, TRACKING or HOLD: the planner's failsafes apply."""
        return self._mode in FLYING

    # ------------------------------------------------------- events & failsafes

    def queue_event(
        self,
        kind: EventKind,
        *,
        failsafe: Failsafe | None = None,
        mode: FlightMode | None = None,
        detail: str = "",
    ) -> None:
        """Queue an event at the vehicle's last position, in the current mode
        unless ``mode`` says otherwise."""
        reading = self._reading
        self._events.queue(
            kind,
            mode=mode if mode is not None else self._mode,
            position_m=finite_vec(reading.position_enu_m)
            if reading is not None
            else None,
            failsafe=failsafe,
            detail=detail,
        )

    @property
    def events_waiting(self) -> bool:
        """Events are queued for the next publication."""
        return self._events.waiting

    def take_events(self) -> list[Event]:
        """The queued events, oldest first (the tick publishes them)."""
        return self._events.take()

    def set_safety(self, new_state: SafetyState) -> None:
        """Put ``new_state`` in force; an event for each failsafe entered or left."""
        old = self._safety
        self._safety = new_state
        for failsafe in sorted(new_state.active - old.active):
            detail = self._describe_failsafe(failsafe)
            _log.warning(
                "%s: failsafe entered: %s (%s)",
                self._vehicle_id,
                failsafe.value,
                detail,
            )
            self.queue_event(
                EventKind.FAILSAFE_ENTERED, failsafe=failsafe, detail=detail
            )
        for failsafe in sorted(old.active - new_state.active):
            _log.info("%s: failsafe left: %s", self._vehicle_id, failsafe.value)
            self.queue_event(EventKind.FAILSAFE_LEFT, failsafe=failsafe)

    def latch(self, failsafe: Failsafe) -> None:
        """Force ``failsafe`` into force (the operator's emergency)."""
        self.set_safety(safety.latch(self._safety, failsafe))

    def operator_reset(self) -> None:
        """An operator's RESET (or new take-off): no hold, no failsafe."""
        self._operator_hold = False
        self.set_safety(safety.reset(self._safety))

    def release_operator_hold(self) -> None:
        """An operator's RESET in the air: setpoints may resume tracking."""
        self._operator_hold = False

    # ------------------------------------------------------------------- modes

    def observe(self, reading: VehicleReading) -> None:
        """Take the vehicle's newest reading."""
        self._reading = reading

    def set_mode(self, mode: FlightMode, why: str) -> None:
        """Enter ``mode`` (a MODE_CHANGED event with ``why``); nothing if in it."""
        if mode is self._mode:
            return
        _log.info(
            "%s: mode %s -> %s (%s)",
            self._vehicle_id,
            self._mode.value,
            mode.value,
            why,
        )
        self._mode = mode
        self._mode_since_s = self._clock.monotonic_s()
        self._manoeuvre_seen = False
        self.queue_event(EventKind.MODE_CHANGED, mode=mode, detail=why)

    def attach(self, reading: VehicleReading, now_s: float) -> None:
        """Take the vehicle as ``reading`` finds it: on the ground (armed or not),
        or in the air, landing or returning under its autopilot, or else held."""
        self._attached = True
        self._height.reset_to(reading.height_m)
        self._yaw_ref_rad = reading.yaw_enu_rad
        position = reading.position_enu_m
        self._hold_enu_m = (position[0], position[1])
        in_air = not reading.on_ground and reading.armed is not False
        if not in_air:
            self._armed = bool(reading.armed)
            if reading.armed:
                self.set_mode(FlightMode.LANDED, "attached: armed on the ground")
            return
        self._armed = True
        self._home_enu_m = self._home_enu_m or (position[0], position[1])
        if reading.autopilot_mode == "LAND":
            self._autopilot_flies = True
            self.set_mode(FlightMode.LANDING, "attached: the autopilot is landing")
        elif reading.autopilot_mode == "RTL":
            self._autopilot_flies = True
            self.set_mode(FlightMode.RETURNING, "attached: the autopilot returns")
        else:
            self._flying_since_s = now_s
            self._height.set_goal(max(reading.height_m, self._min_height_m))
            self.set_mode(FlightMode.HOLD, "attached to a vehicle in flight")
        _log.warning(
            "%s: attached to a vehicle in flight at %.1f m",
            self._vehicle_id,
            reading.height_m,
        )

    def arm(self, why: str) -> None:
        """Armed on the ground: LANDED."""
        self._armed = True
        self.set_mode(FlightMode.LANDED, why)

    def disarm(self, mode: FlightMode, why: str) -> None:
        """Motors off: ``mode`` (DISARMED, or LANDED at touchdown)."""
        self._armed = False
        self.set_mode(mode, why)

    def confirm_armed(self) -> None:
        """The autopilot armed the vehicle (its take-off was accepted)."""
        self._armed = True

    def start_takeoff(
        self, reading: VehicleReading, height_m: float, why: str, *, autopilot: bool
    ) -> None:
        """Take off from where ``reading`` is, to ``height_m``: home and the hold
        point here; the agent's own ramp from the vehicle's height, or (with
        ``autopilot``) the autopilot's climb with the goal as reference."""
        self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
        self._home_enu_m = self._hold_enu_m
        self._yaw_ref_rad = reading.yaw_enu_rad
        self._height.set_goal(height_m)
        if not autopilot:
            self._armed = True
            self._height.reset_to(reading.height_m)
        else:
            self._height.reset_to(height_m)
            self._autopilot_flies = True
        self.set_mode(FlightMode.TAKEOFF, why)

    def takeoff_refused(self, previous: FlightMode, why: str) -> None:
        """The autopilot refused the take-off: back to ``previous`` if still
        taking off."""
        self._autopilot_flies = False
        if self._mode is FlightMode.TAKEOFF:
            self.set_mode(previous, why)

    def takeoff_complete(self, now_s: float) -> None:
        """At the take-off height: HOVER, flying from ``now_s``."""
        self._flying_since_s = now_s
        self._autopilot_flies = False
        self.set_mode(FlightMode.HOVER, "take-off complete")

    def hand_to_autopilot(self, mode: FlightMode, why: str) -> None:
        """The autopilot flies ``mode`` (a landing, a return) by itself."""
        self._operator_hold = False
        self._autopilot_flies = True
        self.set_mode(mode, why)

    def release_autopilot(self) -> None:
        """The autopilot no longer flies a manoeuvre: the agent's targets do."""
        self._autopilot_flies = False

    def start_hold(
        self, point_enu_m: tuple[float, ...], height_m: float, why: str
    ) -> None:
        """HOLD at ``point_enu_m`` (E, N) and ``height_m`` (at least the minimum)."""
        self._hold_enu_m = (point_enu_m[0], point_enu_m[1])
        self._height.set_goal(max(height_m, self._min_height_m))
        self.set_mode(FlightMode.HOLD, why)

    def stop_takeoff_at(
        self, point_enu_m: tuple[float, ...], height_m: float, now_s: float, why: str
    ) -> None:
        """End a take-off early (a fence): hold at the point, flying from ``now_s``."""
        self._autopilot_flies = False
        self._flying_since_s = now_s
        self.start_hold(point_enu_m, height_m, why)

    def operator_hold_here(self, reading: VehicleReading) -> None:
        """The operator's HOLD where ``reading`` is; only a RESET releases it."""
        self._operator_hold = True
        self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
        if self._mode in AUTOPILOT_MANOEUVRES:
            self._height.set_goal(max(reading.height_m, self._min_height_m))
            self._height.reset_to(reading.height_m)
        if self._mode is FlightMode.TAKEOFF:
            self._flying_since_s = self._clock.monotonic_s()
        self.set_mode(FlightMode.HOLD, "hold by operator")

    def start_brake(self, height_m: float) -> None:
        """Stop horizontally without a valid position: HOLD at ``height_m``."""
        self._brake = True
        if self._mode is not FlightMode.HOLD:
            self._height.set_goal(max(height_m, self._min_height_m))
            self.set_mode(FlightMode.HOLD, "position invalid: braking")

    def end_brake(self, reading: VehicleReading) -> None:
        """The brake is over: hold where the vehicle is now."""
        self._brake = False
        self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])

    def track(self, setpoint: Setpoint, position_enu_m: Point2) -> None:
        """Fly ``setpoint``'s height and heading; hold at ``position_enu_m``
        should the setpoints stop."""
        self._height.set_goal(setpoint.height_m)
        if setpoint.heading_rad is not None:
            self._yaw_ref_rad = setpoint.heading_rad
        self._hold_enu_m = position_enu_m

    def start_landing(self, reading: VehicleReading, why: str) -> None:
        """The agent's own descent, over the point where it began."""
        self._operator_hold = False
        self._autopilot_flies = False
        self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
        self._height.begin_descent(reading.height_m)
        self.set_mode(FlightMode.LANDING, why)

    def fly_home(self, why: str) -> None:
        """RETURNING to home with the agent's own targets (home must be known)."""
        self._operator_hold = False
        self._height.set_goal(max(self._height.goal_m, self._min_height_m))
        self.set_mode(FlightMode.RETURNING, why)

    # --------------------------------------------------------------- autopilot

    def follow_autopilot(self, reading: VehicleReading, now_s: float) -> None:
        """Follow what the autopilot decided by itself (its failsafes, a disarm,
        a pilot taking over); call only with an autopilot whose link is up."""
        mode = self._mode
        if reading.armed is False:
            self._armed = False
            self._autopilot_flies = False
            if mode in (FlightMode.LANDING, FlightMode.RETURNING):
                self.set_mode(FlightMode.LANDED, "touchdown, disarmed")
            elif mode in FLYING or mode in (FlightMode.TAKEOFF, FlightMode.PILOT):
                self.set_mode(
                    FlightMode.LANDED if reading.on_ground else FlightMode.DISARMED,
                    "disarmed by the autopilot",
                )
            return
        if reading.armed is not True:
            return
        self._armed = True
        pilots = reading.autopilot_mode
        if mode in ON_GROUND and not reading.on_ground:
            self.attach(reading, now_s)
            return
        if (
            mode in AIRBORNE
            and pilots is not None
            and pilots not in AGENT_AUTOPILOT_MODES
        ):
            self._autopilot_flies = False
            self.set_mode(
                FlightMode.PILOT,
                f"the autopilot is in {pilots}, not asked for by the agent: the "
                "pilot flies, the agent sends nothing",
            )
            return
        if mode in AUTOPILOT_MANOEUVRES and pilots in ("LAND", "RTL"):
            self._manoeuvre_seen = True
        if (
            mode in (FlightMode.LANDING, FlightMode.RETURNING)
            and self._autopilot_flies
            and self._manoeuvre_seen
            and pilots == "GUIDED"
        ):
            # switched out of its LAND or RTL into GUIDED, which then holds for
            # ever without targets: the agent lands the vehicle itself
            self.start_landing(
                reading, f"the autopilot left {mode.value} for GUIDED: landing"
            )
        elif mode is FlightMode.PILOT and pilots in AGENT_AUTOPILOT_MODES:
            if pilots == "GUIDED":
                self._flying_since_s = now_s
                position = reading.position_enu_m
                self.start_hold(
                    (position[0], position[1]),
                    max(reading.height_m, self._min_height_m),
                    "given GUIDED back: holding",
                )
            else:
                self._autopilot_flies = True
                self.set_mode(
                    FlightMode.LANDING if pilots == "LAND" else FlightMode.RETURNING,
                    f"the autopilot is in {pilots}",
                )
        elif mode in FLYING or mode is FlightMode.TAKEOFF:
            if reading.autopilot_mode == "LAND":
                self._autopilot_flies = True
                self.set_mode(FlightMode.LANDING, "the autopilot is landing")
            elif reading.autopilot_mode == "RTL":
                self._autopilot_flies = True
                self.set_mode(FlightMode.RETURNING, "the autopilot is returning")
