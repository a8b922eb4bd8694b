"""VehicleAgent: one vehicle's loop, from the planner's setpoints to its backend.

Each ``tick`` (50 Hz) reads the backend, takes the newest setpoint from the link
and checks it against the flight limits and for currency, runs the failsafe
decisions (``safety.decide``), moves the flight mode, computes the command for the
backend's control interface (an attitude command from the velocity-height PID, or
a velocity target whose climb rate comes from the height loop) and sends it, then
publishes the vehicle's state (at ``state_rate_hz``) and any events. Modes::

    DISARMED ─ARM→ LANDED ─TAKEOFF→ TAKEOFF → HOVER → TRACKING ⇄ HOLD
                                                   ↘     ↓     ↙
                                     RETURNING →  LANDING → LANDED (disarmed)
    KILL: → DISARMED from anywhere (motors off).

A backend with an autopilot of its own (MAVLink) flies the take-off, the landing
and the return itself: the agent starts them with the autopilot's commands, sends
no targets while the autopilot flies them, and follows what the autopilot reports
(a landing it started by its own failsafe, a disarm). The first reading decides
where the agent starts: next to a vehicle already flying it attaches in HOLD and
never cuts its motors.

Operator commands arrive on the bus's command thread through
``handle_command_payload`` (their handlers, one per kind, are in ``commands``; the
state and event texts the agent publishes are built in ``reporting``). The agent's
state is guarded by one lock that ``tick`` and the command handler take for
microseconds. A command that needs the autopilot's acknowledgement waits for it
outside the lock, so the loop keeps ticking meanwhile. Events are queued and
published by the next tick.

The agent talks to the network only through an ``AgentLink`` (``bus.AgentBus`` or a
fake) and to the vehicle only through a ``VehicleBackend``; time comes from an
injected ``Clock``. It does not import zenoh, pymavlink or the simulator.
"""

import logging
import math
import secrets
import threading
from collections import deque
from dataclasses import dataclass
from typing import Protocol

from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    DecodeError,
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Setpoint,
    VehicleState,
    decode,
    encode,
)
from groundstation.protocol.inbox import Received
from groundstation.protocol.messages import Geofence
from vehicle_agent import commands, reporting, safety
from vehicle_agent.backends.base import CommandResult, VehicleBackend
from vehicle_agent.clock import Clock
from vehicle_agent.commands import Outcome, Pending
from vehicle_agent.control import (
    ControlTarget,
    PidGains,
    VelocityHeightPid,
    climb_rate_for_height,
    position_hold_velocity,
)
from vehicle_agent.currency import SetpointGate
from vehicle_agent.maneuvers import ManeuverRunner
from vehicle_agent.modes import (
    AGENT_AUTOPILOT_MODES,
    AIRBORNE,
    AUTOPILOT_MANOEUVRES,
    FLYING,
    ON_GROUND,
)
from vehicle_agent.safety import FailsafeAction, FailsafeLimits, Fence, SafetyState
from vehicle_agent.vehicle import (
    MOTORS_OFF,
    AttitudeCommand,
    ControlCommand,
    ControlInterface,
    VehicleReading,
    VelocityCommand,
)

_log = logging.getLogger(__name__)

GROUND_STATE_DIVIDER = 5
"""Disarmed on the ground, states go out at ``state_rate_hz`` / this."""


class AgentLink(Protocol):
    """The agent's view of the network (``bus.AgentBus``, or a fake in tests)."""

    def latest_setpoint(self) -> Received[Setpoint] | None:
        """The newest decoded setpoint for this vehicle, with its arrival time."""
        ...

    def setpoint_decode_rejections(self) -> int:
        """Setpoint payloads the codec rejected so far."""
        ...

    def planner_lost_since_s(self) -> float | None:
        """When the planner's liveliness went away; None while present or unseen."""
        ...

    def mission_geofence(self) -> Geofence | None:
        """The fence of the mission's World; None before one arrived."""
        ...

    def other_instances(self) -> frozenset[str]:
        """Instance ids of other agents seen recently publishing this vehicle."""
        ...

    def publish_state(self, state: VehicleState) -> None: ...

    def publish_event(self, event: Event) -> None: ...


@dataclass(frozen=True)
class AgentConfig:
    """Rates and manoeuvre speeds of the agent loop."""

    rate_hz: float = 50.0
    """Control loop rate [Hz] (docs/architecture.md, "Failsafes")."""
    state_rate_hz: float = 25.0
    """VehicleState publication rate [Hz]; at most ``rate_hz``."""
    takeoff_climb_mps: float = 1.0
    """Climb rate of the take-off height ramp [m/s]."""
    landing_descent_mps: float = 0.7
    """Descent rate of the landing height ramp [m/s]."""
    max_climb_mps: float = 1.5
    """Slew limit of the reference height while flying [m/s]."""
    takeoff_tolerance_m: float = 0.25
    """Take-off is complete within this height of the target [m]."""
    height_ref_decel_mps2: float = 0.5
    """Deceleration of the reference height as it reaches its goal [m/s²]."""
    takeoff_lead_m: float = 0.3
    """The take-off ramp never leads the measured height by more than this [m]."""
    touchdown_height_m: float = 0.05
    """Landing: below this height with the reference at the ground is touchdown."""
    rejection_event_interval_s: float = 1.0
    """At most one SETPOINT_REJECTED event per this interval [s]."""
    home_reached_m: float = 0.5
    """Returning without an autopilot: this close to home, land [m]."""
    takeoff_timeout_s: float = 40.0
    """A take-off that has not reached its height after this long lands [s] (the
    ground station's own limit is the same; this one holds without it)."""
    autopilot_texts_per_s: int = 5
    """The autopilot's STATUSTEXTs relayed as events, at most this many a second."""
    healthy_after_fault_s: float = 1.0
    """The agent counts as in control again this long after its last failed tick
    [s]: a tick that keeps raising keeps the autopilot's GCS heartbeat off."""

    def __post_init__(self) -> None:
        if not self.rate_hz > 0.0:
            raise ValueError("rate_hz must be > 0")
        if not 0.0 < self.state_rate_hz <= self.rate_hz:
            raise ValueError("state_rate_hz must be in (0, rate_hz]")
        for name in ("takeoff_climb_mps", "landing_descent_mps", "max_climb_mps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")


AUTOPILOT_TEXTS_WAITING = 50
"""The autopilot's texts waiting to be relayed, at most."""


class VehicleAgent:
    """Flies one vehicle for the planner; see the module docstring."""

    def __init__(
        self,
        vehicle_id: str,
        backend: VehicleBackend,
        link: AgentLink,
        clock: Clock,
        *,
        gains: PidGains | None = None,
        limits: FailsafeLimits | None = None,
        config: AgentConfig | None = None,
        instance_id: str | None = None,
    ) -> None:
        self.vehicle_id = vehicle_id
        self.instance_id = instance_id if instance_id else secrets.token_hex(4)
        self._backend = backend
        self._autopilot = backend.autopilot
        self._interface = backend.interface
        self._link = link
        self._clock = clock
        self.limits = limits if limits is not None else FailsafeLimits()
        self.config = config if config is not None else AgentConfig()
        self._pid = VelocityHeightPid(gains)
        self._lock = threading.Lock()
        self._maneuvers = ManeuverRunner(vehicle_id)

        self._mode = FlightMode.DISARMED
        self._armed = False
        self._attached = False
        self._command_busy = False
        self._autopilot_flies = False
        """The autopilot flies the current take-off, landing or return itself."""
        self._safety = SafetyState()
        self._reading: VehicleReading | None = None
        self._last_tick_s: float | None = None
        self._ticks = 0
        self._fault = False
        self._last_fault_s = -math.inf
        self._texts_window_s = -math.inf
        self._texts_in_window = 0
        self._texts_dropped = 0
        self._texts_waiting: deque[str] = deque(maxlen=AUTOPILOT_TEXTS_WAITING)
        self._manoeuvre_seen = False
        """The autopilot was seen in LAND or RTL since the agent's mode began."""
        self._mode_since_s = 0.0
        """When the agent entered its current mode (monotonic) [s]."""
        self._brake = False
        self._tick_fence = Fence.local(self.limits)
        """The fence in force this tick (the local one and the mission's)."""

        self._setpoint: Setpoint | None = None
        self._setpoint_s: float | None = None
        self._last_entry: Received[Setpoint] | None = None
        self._gate = SetpointGate(self.limits.max_clock_skew_s)
        self._setpoints_received = 0
        self._setpoints_rejected = 0
        self._setpoints_not_current = 0
        self._last_rejection_event_s = -math.inf

        self._flying_since_s = 0.0
        self._last_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._hold_enu_m = (0.0, 0.0)
        self._home_enu_m: tuple[float, float] | None = None
        self._height_goal_m = 0.0
        self._height_ref_m = 0.0
        self._yaw_ref_rad = 0.0
        self._operator_hold = False

        self._state_seq = 0
        self._event_seq = 0
        self._reply_seq = 0
        self._pending_events: list[Event] = []
        self._state_every = max(
            1, round(self.config.rate_hz / self.config.state_rate_hz)
        )

    # ------------------------------------------------------------------ queries

    @property
    def mode(self) -> FlightMode:
        with self._lock:
            return self._mode

    @property
    def armed(self) -> bool:
        with self._lock:
            return self._armed

    @property
    def failsafe(self) -> Failsafe | None:
        with self._lock:
            return self._safety.primary

    @property
    def active_failsafes(self) -> frozenset[Failsafe]:
        with self._lock:
            return self._safety.active

    @property
    def setpoints_received(self) -> int:
        with self._lock:
            return self._setpoints_received

    @property
    def setpoints_rejected(self) -> int:
        """Codec rejections plus flight-limit and currency rejections."""
        with self._lock:
            return self._setpoints_rejected + self._link.setpoint_decode_rejections()

    @property
    def setpoints_not_current(self) -> int:
        with self._lock:
            return self._setpoints_not_current

    @property
    def airborne(self) -> bool:
        """The agent believes the vehicle is off the ground."""
        with self._lock:
            return self._mode in AIRBORNE

    # --------------------------------------------------------------------- loop

    def tick(self) -> None:
        """One control step: read, decide, command, publish.

        Never raises: a failing step is logged, holds the vehicle (never keeping the
        last command) and raises the agent-fault failsafe for the next tick.
        """
        with self._lock:
            now_s = self._clock.monotonic_s()
            nominal_dt_s = 1.0 / self.config.rate_hz
            if self._last_tick_s is None:
                dt_s = nominal_dt_s
            else:
                dt_s = min(max(now_s - self._last_tick_s, 0.0), 5.0 * nominal_dt_s)
            self._last_tick_s = now_s
            try:
                command = self._step(now_s, dt_s)
            except Exception:
                _log.exception("%s: tick failed: holding", self.vehicle_id)
                self._fault = True
                self._last_fault_s = now_s
                command = self._safe_command()
            in_control = self._in_control(now_s)
            # On the ground and disarmed a fifth of the rate is enough (the ground
            # station's freshness limit is a second); any event publishes at once.
            every = self._state_every
            if self._mode in ON_GROUND and not self._armed:
                every *= GROUND_STATE_DIVIDER
            publish_state = self._ticks % every == 0 or bool(self._pending_events)
            self._ticks += 1
            state = None
            if publish_state and self._reading is not None:
                state = reporting.vehicle_state(self, self._reading)
            events, self._pending_events = self._pending_events, []
        try:
            self._backend.send(command)
            if self._autopilot is not None:
                self._autopilot.report_in_control(in_control)
        except Exception:
            _log.exception("%s: sending to the vehicle failed", self.vehicle_id)
            with self._lock:
                self._fault = True
                self._last_fault_s = now_s
        for event in events:
            self._link.publish_event(event)
        if state is not None:
            self._link.publish_state(state)

    def _in_control(self, now_s: float) -> bool:
        """Whether the agent is healthy and in control of its vehicle, which the
        MAVLink backend's heartbeat says to the autopilot (whose GCS failsafe lands
        the vehicle when it stops): the agent hears the autopilot, its ticks have
        succeeded for ``healthy_after_fault_s``, and every mode it is in is bounded
        by its own failsafes (a take-off by ``takeoff_timeout_s``)."""
        reading = self._reading
        if reading is None or not reading.link_ok:
            return False
        return now_s - self._last_fault_s >= self.config.healthy_after_fault_s

    def land_for_exit(self) -> None:
        """Land a flying vehicle because the agent process is stopping."""
        with self._lock:
            reading = self._reading
            mode = self._mode
            if (
                reading is not None
                and mode in AIRBORNE
                and mode is not FlightMode.LANDING
            ):
                self._begin_landing(reading, "agent stopping: landing first")

    def close(self) -> None:
        """Stop the manoeuvre worker (after what it was doing)."""
        self._maneuvers.close()

    def _step(self, now_s: float, dt_s: float) -> ControlCommand | None:
        reading = self._backend.read()
        self._reading = reading
        if not self._attached:
            if not reading.link_ok:
                return None
            self._attach(reading, now_s)
        self._tick_fence = self._fence()
        self._relay_autopilot_texts(now_s)
        self._poll_setpoint(now_s)
        self._report_maneuvers()
        self._follow_autopilot(reading, now_s)
        self._automatic_transitions(reading, now_s)
        fault, self._fault = self._fault, False
        decision = safety.decide(
            self._safety, self._safety_inputs(now_s, reading, fault), self.limits
        )
        self._set_safety(decision.state)
        self._apply(decision, reading, now_s)
        return self._control(reading, dt_s)

    def _relay_autopilot_texts(self, now_s: float) -> None:
        """The autopilot's STATUSTEXTs as events, for the operator's log, in order:
        at most ``autopilot_texts_per_s`` a second, the rest waiting (up to
        AUTOPILOT_TEXTS_WAITING; beyond, the oldest go, counted in the next)."""
        if self._autopilot is None:
            return
        for text in self._autopilot.take_status_texts():
            if len(self._texts_waiting) == self._texts_waiting.maxlen:
                self._texts_dropped += 1
            self._texts_waiting.append(text)
        if now_s - self._texts_window_s >= 1.0:
            self._texts_window_s = now_s
            self._texts_in_window = 0
        while self._texts_waiting and (
            self._texts_in_window < self.config.autopilot_texts_per_s
        ):
            text = self._texts_waiting.popleft()
            self._texts_in_window += 1
            if self._texts_dropped:
                text = f"{text} ({self._texts_dropped} earlier texts not relayed)"
                self._texts_dropped = 0
            self._queue_event(EventKind.AUTOPILOT_TEXT, detail=text[:1000])

    def _safe_command(self) -> ControlCommand | None:
        """What a failed tick sends: a hover, never the last command."""
        reading = self._reading
        airborne = self._mode in AIRBORNE or (
            reading is not None and not reading.on_ground
        )
        if self._autopilot is not None:
            if not airborne or self._autopilot_flies:
                return None
            return VelocityCommand((0.0, 0.0, 0.0))
        if not airborne or not self._armed:
            return MOTORS_OFF
        if self._interface is ControlInterface.VELOCITY:
            return VelocityCommand((0.0, 0.0, 0.0))
        return AttitudeCommand(
            pitch_rad=0.0,
            roll_rad=0.0,
            throttle=self._pid.gains.hover_throttle,
            yaw_rate_rad_s=0.0,
        )

    def _attach(self, reading: VehicleReading, now_s: float) -> None:
        """Take the vehicle as the first reading finds it."""
        self._attached = True
        self._height_ref_m = reading.height_m
        self._yaw_ref_rad = reading.yaw_enu_rad
        position = reading.position_enu_m
        self._hold_enu_m = (position[0], position[1])
        in_air = not reading.on_ground and reading.armed is not False
        if not in_air:
            self._armed = bool(reading.armed)
            if reading.armed:
                self._set_mode(FlightMode.LANDED, "attached: armed on the ground")
            return
        self._armed = True
        self._home_enu_m = self._home_enu_m or (position[0], position[1])
        if reading.autopilot_mode == "LAND":
            self._autopilot_flies = True
            self._set_mode(FlightMode.LANDING, "attached: the autopilot is landing")
        elif reading.autopilot_mode == "RTL":
            self._autopilot_flies = True
            self._set_mode(FlightMode.RETURNING, "attached: the autopilot returns")
        else:
            self._flying_since_s = now_s
            self._height_goal_m = max(reading.height_m, self.limits.min_height_m)
            self._set_mode(FlightMode.HOLD, "attached to a vehicle in flight")
        _log.warning(
            "%s: attached to a vehicle in flight at %.1f m",
            self.vehicle_id,
            reading.height_m,
        )

    def _poll_setpoint(self, now_s: float) -> None:
        entry = self._link.latest_setpoint()
        if entry is None or entry is self._last_entry:
            return
        self._last_entry = entry
        reason = safety.setpoint_rejection(entry.message, self.vehicle_id, self.limits)
        if reason is None:
            reason = self._gate.refusal(entry.message, self._clock.wall_s())
            if reason is not None:
                self._setpoints_not_current += 1
                reason = f"not current: {reason}"
        if reason is not None:
            self._setpoints_rejected += 1
            if (
                now_s - self._last_rejection_event_s
                >= self.config.rejection_event_interval_s
            ):
                self._last_rejection_event_s = now_s
                total = (
                    self._setpoints_rejected + self._link.setpoint_decode_rejections()
                )
                _log.warning("%s: setpoint rejected: %s", self.vehicle_id, reason)
                self._queue_event(
                    EventKind.SETPOINT_REJECTED,
                    detail=f"{reason} ({total} rejected so far)",
                )
            return
        self._setpoints_received += 1
        self._setpoint = entry.message
        self._setpoint_s = min(entry.received_monotonic_s, now_s)

    def _fresh_setpoint_s(self) -> float | None:
        """Arrival of the newest valid setpoint received since the vehicle flew."""
        if self._setpoint_s is None or self._setpoint_s < self._flying_since_s:
            return None
        return self._setpoint_s

    def _position_valid(self, reading: VehicleReading) -> bool:
        return (
            reading.position_valid
            and all(math.isfinite(x) for x in reading.position_enu_m)
            and reading.age_s <= self.limits.position_stale_s
        )

    def _fence(self) -> Fence:
        fence = Fence.local(self.limits)
        mission = self._link.mission_geofence()
        if mission is None:
            return fence
        return fence.stricter(mission.radius_m, mission.floor_m, mission.ceiling_m)

    def _safety_inputs(
        self, now_s: float, reading: VehicleReading, fault: bool
    ) -> safety.SafetyInputs:
        return safety.SafetyInputs(
            now_s=now_s,
            flying=self._mode in FLYING,
            flying_since_s=self._flying_since_s,
            last_setpoint_s=self._fresh_setpoint_s(),
            setpoint_ttl_s=self._setpoint.ttl_s if self._setpoint is not None else 0.5,
            planner_lost_since_s=self._link.planner_lost_since_s(),
            position_enu_m=reading.position_enu_m,
            airborne=self._mode in AIRBORNE,
            position_valid=self._position_valid(reading),
            battery_fraction=reading.battery_fraction,
            fence=self._tick_fence,
            autopilot_link_ok=reading.link_ok,
            agent_fault=fault,
            duplicate_id=bool(self._link.other_instances()),
        )

    def _is_fresh(self, now_s: float) -> bool:
        arrival_s = self._fresh_setpoint_s()
        if arrival_s is None or self._setpoint is None:
            return False
        ttl_s = min(self._setpoint.ttl_s, self.limits.max_setpoint_ttl_s)
        return now_s - arrival_s <= ttl_s

    def _report_maneuvers(self) -> None:
        for label, result in self._maneuvers.take_results():
            word = "accepted" if result.accepted else "refused"
            _log.log(
                logging.INFO if result.accepted else logging.WARNING,
                "%s: autopilot %s %s: %s",
                self.vehicle_id,
                label,
                word,
                result.reason,
            )
            self._queue_event(
                EventKind.COMMAND_RESULT, detail=f"{label} {word}: {result.reason}"
            )
            if not result.accepted and self._mode in (
                FlightMode.LANDING,
                FlightMode.RETURNING,
            ):
                # The autopilot would not: fly the descent with our own targets.
                self._autopilot_flies = False
                if self._reading is not None:
                    self._start_landing(self._reading, f"{label} refused: landing")

    def _follow_autopilot(self, reading: VehicleReading, now_s: float) -> None:
        """Follow what the autopilot decided by itself (its failsafes, a disarm)."""
        if self._autopilot is None or not reading.link_ok or self._command_busy:
            return
        mode = self._mode
        if reading.armed is False:
            self._armed = False
            self._autopilot_flies = False
            if mode in (FlightMode.LANDING, FlightMode.RETURNING):
                self._set_mode(FlightMode.LANDED, "touchdown, disarmed")
            elif mode in FLYING or mode in (FlightMode.TAKEOFF, FlightMode.PILOT):
                self._set_mode(
                    FlightMode.LANDED if reading.on_ground else FlightMode.DISARMED,
                    "disarmed by the autopilot",
                )
            return
        if reading.armed is not True:
            return
        self._armed = True
        pilots = reading.autopilot_mode
        if mode in ON_GROUND and not reading.on_ground:
            self._attach(reading, now_s)
            return
        if (
            mode in AIRBORNE
            and pilots is not None
            and pilots not in AGENT_AUTOPILOT_MODES
        ):
            self._autopilot_flies = False
            self._set_mode(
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
            self._start_landing(
                reading, f"the autopilot left {mode.value} for GUIDED: landing"
            )
        elif mode is FlightMode.PILOT and pilots in AGENT_AUTOPILOT_MODES:
            if pilots == "GUIDED":
                self._flying_since_s = now_s
                position = reading.position_enu_m
                self._start_hold(
                    (position[0], position[1]),
                    max(reading.height_m, self.limits.min_height_m),
                    "given GUIDED back: holding",
                )
            else:
                self._autopilot_flies = True
                self._set_mode(
                    FlightMode.LANDING if pilots == "LAND" else FlightMode.RETURNING,
                    f"the autopilot is in {pilots}",
                )
        elif mode in FLYING or mode is FlightMode.TAKEOFF:
            if reading.autopilot_mode == "LAND":
                self._autopilot_flies = True
                self._set_mode(FlightMode.LANDING, "the autopilot is landing")
            elif reading.autopilot_mode == "RTL":
                self._autopilot_flies = True
                self._set_mode(FlightMode.RETURNING, "the autopilot is returning")

    def _automatic_transitions(self, reading: VehicleReading, now_s: float) -> None:
        if self._mode is FlightMode.TAKEOFF:
            reached = abs(reading.height_m - self._height_goal_m)
            ramp_done = self._height_ref_m == self._height_goal_m
            if ramp_done and reached <= self.config.takeoff_tolerance_m:
                self._flying_since_s = now_s
                self._autopilot_flies = False
                self._set_mode(FlightMode.HOVER, "take-off complete")
            elif now_s - self._mode_since_s > self.config.takeoff_timeout_s:
                self._begin_landing(
                    reading,
                    f"take-off not at {self._height_goal_m:.1f} m after "
                    f"{self.config.takeoff_timeout_s:.0f} s (at {reading.height_m:.1f}"
                    " m): landing",
                )
        elif self._mode is FlightMode.LANDING and self._autopilot is None:
            at_ground = self._height_ref_m <= self.config.touchdown_height_m
            if at_ground and (
                reading.on_ground or reading.height_m <= self.config.touchdown_height_m
            ):
                self._armed = False
                self._set_mode(FlightMode.LANDED, "touchdown, disarmed")
        elif (
            self._mode is FlightMode.RETURNING
            and not self._autopilot_flies
            and self._home_enu_m is not None
        ):
            position = reading.position_enu_m
            away_m = math.dist(position[:2], self._home_enu_m)
            if away_m <= self.config.home_reached_m:
                self._start_landing(reading, "home reached")

    def _apply(
        self, decision: safety.SafetyDecision, reading: VehicleReading, now_s: float
    ) -> None:
        mode = self._mode
        action = decision.action
        if self._brake and action is not FailsafeAction.BRAKE:
            self._brake = False
            self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
        if action is FailsafeAction.LAND:
            if mode in AIRBORNE and mode is not FlightMode.LANDING:
                self._begin_landing(reading, f"failsafe {decision.failsafe}")
            return
        if action is FailsafeAction.RETURN_TO_LAUNCH:
            if mode in FLYING:
                self._begin_return(reading, f"failsafe {decision.failsafe}")
            return
        if action is FailsafeAction.RETURN and mode is FlightMode.TAKEOFF:
            # Climbing through the ceiling or out of the fence: stop there (an
            # autopilot's own take-off gives way to our targets).
            self._autopilot_flies = False
            self._flying_since_s = now_s
            inside = safety.inside_geofence_point(
                reading.position_enu_m, self.limits, self._tick_fence
            )
            self._start_hold(inside[:2], inside[2], "geofence during take-off")
            return
        if mode not in FLYING:
            return
        if action is FailsafeAction.BRAKE:
            self._brake = True
            if mode is not FlightMode.HOLD:
                self._height_goal_m = max(reading.height_m, self.limits.min_height_m)
                self._set_mode(FlightMode.HOLD, "position invalid: braking")
        elif action is FailsafeAction.RETURN:
            if mode is not FlightMode.HOLD or Failsafe.GEOFENCE in decision.entered:
                inside = safety.inside_geofence_point(
                    reading.position_enu_m, self.limits, self._tick_fence
                )
                self._start_hold(inside[:2], inside[2], "geofence: returning inside")
        elif action is FailsafeAction.HOLD:
            if mode is FlightMode.TRACKING:
                self._start_hold(
                    reading.position_enu_m[:2],
                    self._height_goal_m,
                    f"{decision.failsafe}: holding",
                )
        elif (
            mode in (FlightMode.HOVER, FlightMode.HOLD)
            and not self._operator_hold
            and self._is_fresh(now_s)
        ):
            self._set_mode(FlightMode.TRACKING, "fresh setpoints")

    def _start_hold(
        self, point_enu_m: tuple[float, ...], height_m: float, why: str
    ) -> None:
        self._hold_enu_m = (point_enu_m[0], point_enu_m[1])
        self._height_goal_m = max(height_m, self.limits.min_height_m)
        self._set_mode(FlightMode.HOLD, why)

    def _begin_landing(self, reading: VehicleReading, why: str) -> None:
        """Land: the autopilot's landing if there is one, else our own descent."""
        autopilot = self._autopilot
        if autopilot is None or not reading.link_ok:
            self._start_landing(reading, why)
            return
        self._operator_hold = False
        self._autopilot_flies = True
        self._set_mode(FlightMode.LANDING, why)
        self._maneuvers.start("land", autopilot.land)

    def _begin_return(self, reading: VehicleReading, why: str) -> None:
        """Return to launch: the autopilot's RTL if there is one, else fly home."""
        autopilot = self._autopilot
        self._operator_hold = False
        if autopilot is not None and reading.link_ok:
            self._autopilot_flies = True
            self._set_mode(FlightMode.RETURNING, why)
            self._maneuvers.start("return to launch", autopilot.return_to_launch)
            return
        if self._home_enu_m is None:
            self._start_landing(reading, f"{why}: no home known, landing here")
            return
        self._height_goal_m = max(self._height_goal_m, self.limits.min_height_m)
        self._set_mode(FlightMode.RETURNING, why)

    def _start_landing(self, reading: VehicleReading, why: str) -> None:
        """Our own descent, over the point where it began."""
        self._operator_hold = False
        self._autopilot_flies = False
        self._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
        self._height_ref_m = min(self._height_ref_m, reading.height_m)
        self._height_goal_m = -1.0
        self._set_mode(FlightMode.LANDING, why)

    def _control(self, reading: VehicleReading, dt_s: float) -> ControlCommand | None:
        mode = self._mode
        if self._autopilot is not None:
            if (
                reading.armed is not True
                or mode in ON_GROUND
                or mode is FlightMode.PILOT
                or (mode in AUTOPILOT_MANOEUVRES and self._autopilot_flies)
            ):
                self._pid.reset()
                if mode is not FlightMode.TAKEOFF:  # its reference is the goal
                    self._height_ref_m = reading.height_m
                return None
        elif mode in ON_GROUND or not self._armed:
            self._pid.reset()
            self._height_ref_m = reading.height_m
            return MOTORS_OFF
        position = (reading.position_enu_m[0], reading.position_enu_m[1])
        if mode is FlightMode.TRACKING and self._setpoint is not None:
            velocity = safety.fence_velocity(
                self._setpoint.velocity_mps,
                reading.position_enu_m,
                self.limits,
                self._tick_fence,
            )
            self._height_goal_m = self._setpoint.height_m
            if self._setpoint.heading_rad is not None:
                self._yaw_ref_rad = self._setpoint.heading_rad
            # Hovering where tracking stops, should the setpoints go stale.
            self._hold_enu_m = position
        elif self._brake:
            velocity = (0.0, 0.0)
        elif mode is FlightMode.RETURNING and self._home_enu_m is not None:
            velocity = position_hold_velocity(
                self._pid.gains, position, self._home_enu_m
            )
        else:
            velocity = position_hold_velocity(
                self._pid.gains, position, self._hold_enu_m
            )
        climb_rate = self._step_height_ref(mode, reading, dt_s)
        if self._interface is ControlInterface.VELOCITY:
            climb = climb_rate_for_height(
                self._pid.gains,
                reading.height_m,
                self._height_ref_m,
                climb_rate,
                self.config.max_climb_mps,
            )
            return VelocityCommand((velocity[0], velocity[1], climb), self._yaw_ref_rad)
        target = ControlTarget(
            velocity_enu_mps=velocity,
            height_m=self._height_ref_m,
            yaw_enu_rad=self._yaw_ref_rad,
            climb_rate_mps=climb_rate,
        )
        return self._pid.step(reading, target, dt_s)

    def _step_height_ref(
        self, mode: FlightMode, reading: VehicleReading, dt_s: float
    ) -> float:
        """Move the reference height towards its goal; returns its rate [m/s]."""
        if mode is FlightMode.TAKEOFF:
            climb_limit_mps = self.config.takeoff_climb_mps
        elif mode is FlightMode.LANDING:
            climb_limit_mps = self.config.landing_descent_mps
        else:
            climb_limit_mps = self.config.max_climb_mps
        # Slow down on the way in (a trapezoidal profile), so that the vehicle,
        # lagging the ramp, does not overshoot where the ramp stops.
        remaining_m = abs(self._height_goal_m - self._height_ref_m)
        braking_mps = math.sqrt(2.0 * self.config.height_ref_decel_mps2 * remaining_m)
        max_step_m = min(climb_limit_mps, braking_mps) * dt_s
        step_m = min(
            max(self._height_goal_m - self._height_ref_m, -max_step_m), max_step_m
        )
        self._height_ref_m += step_m
        if mode is FlightMode.TAKEOFF:
            # Lift-off lags the thrust slew: let the ramp lead the vehicle by no
            # more than takeoff_lead_m, or the lag winds up into an overshoot.
            lead_limit_m = reading.height_m + self.config.takeoff_lead_m
            if self._height_ref_m > lead_limit_m:
                step_m -= self._height_ref_m - lead_limit_m
                self._height_ref_m = lead_limit_m
        if mode is FlightMode.LANDING:
            self._height_ref_m = max(self._height_ref_m, -1.0)
        return step_m / dt_s if dt_s > 0.0 else 0.0

    # ------------------------------------------------------------------ commands

    def handle_command_payload(self, payload: bytes | None) -> bytes:
        """Decode a command query's payload, execute it, encode the reply.

        Never raises: an empty or malformed payload gets a rejected reply.
        """
        if payload is None or len(payload) == 0:
            return encode(self._reply(None, False, "empty command payload"))
        try:
            command = decode(payload, Command)
        except DecodeError as exc:
            _log.warning("%s: malformed command: %s", self.vehicle_id, exc)
            return encode(self._reply(None, False, f"malformed command: {exc}"[:1000]))
        return encode(self.handle_command(command))

    def handle_command(self, command: Command) -> CommandReply:
        """Execute an operator command; thread-safe.

        Returns at once for a vehicle the agent flies itself; with an autopilot,
        once the autopilot answered (the reply carries its result and reason).
        """
        if command.vehicle_id != self.vehicle_id:
            return self._reply(
                command.kind, False, f"command for {command.vehicle_id!r}"
            )
        kill = command.kind is CommandKind.KILL
        with self._lock:
            if self._command_busy and not kill:
                # a kill is never refused: it preempts what is in flight
                outcome: Outcome = (False, "busy with the previous command")
            elif not self._attached:
                outcome = (False, "no link to the vehicle yet")
            else:
                outcome = commands.HANDLERS[command.kind](self, command)
                if isinstance(outcome, Pending) and not kill:
                    self._command_busy = True
        if isinstance(outcome, Pending):
            try:
                result = outcome.call()
            except Exception as exc:  # a backend bug answers, never escapes
                _log.exception("%s: %s failed", self.vehicle_id, command.kind.value)
                result = CommandResult(False, f"{type(exc).__name__}: {exc}")
            with self._lock:
                if not kill:
                    self._command_busy = False
                accepted, reason = outcome.done(result)
        else:
            accepted, reason = outcome
        level = logging.INFO if accepted else logging.WARNING
        _log.log(
            level,
            "%s: %s %s: %s",
            self.vehicle_id,
            command.kind.value,
            "accepted" if accepted else "refused",
            reason,
        )
        return self._reply(command.kind, accepted, reason)

    def _reply(
        self, kind: CommandKind | None, accepted: bool, reason: str
    ) -> CommandReply:
        with self._lock:
            self._reply_seq += 1
            return CommandReply(
                seq=self._reply_seq,
                stamp_s=self._clock.wall_s(),
                vehicle_id=self.vehicle_id,
                kind=kind,
                accepted=accepted,
                reason=reason[:1000],
                mode=self._mode,
            )

    # ------------------------------------------------------------ state & events

    def _set_mode(self, mode: FlightMode, why: str) -> None:
        if mode is self._mode:
            return
        _log.info(
            "%s: mode %s -> %s (%s)", self.vehicle_id, self._mode.value, mode.value, why
        )
        self._mode = mode
        self._mode_since_s = self._clock.monotonic_s()
        self._manoeuvre_seen = False
        self._queue_event(EventKind.MODE_CHANGED, mode=mode, detail=why)

    def _set_safety(self, new_state: SafetyState) -> None:
        old = self._safety
        self._safety = new_state
        for failsafe in sorted(new_state.active - old.active):
            detail = reporting.failsafe_detail(self, failsafe)
            _log.warning(
                "%s: failsafe entered: %s (%s)", self.vehicle_id, failsafe.value, detail
            )
            self._queue_event(
                EventKind.FAILSAFE_ENTERED, failsafe=failsafe, detail=detail
            )
        for failsafe in sorted(old.active - new_state.active):
            _log.info("%s: failsafe left: %s", self.vehicle_id, failsafe.value)
            self._queue_event(EventKind.FAILSAFE_LEFT, failsafe=failsafe)

    def _queue_event(
        self,
        kind: EventKind,
        *,
        failsafe: Failsafe | None = None,
        mode: FlightMode | None = None,
        detail: str = "",
    ) -> None:
        self._event_seq += 1
        reading = self._reading
        position = (
            reporting.finite_vec(reading.position_enu_m)
            if reading is not None
            else None
        )
        self._pending_events.append(
            Event(
                seq=self._event_seq,
                stamp_s=self._clock.wall_s(),
                vehicle_id=self.vehicle_id,
                kind=kind,
                failsafe=failsafe,
                mode=mode if mode is not None else self._mode,
                detail=detail[:1000],
                position_m=position,
            )
        )

    def _target_height_m(self) -> float:
        return max(self._height_goal_m, 0.0)
