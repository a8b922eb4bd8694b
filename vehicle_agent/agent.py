"""VehicleAgent: one vehicle's loop, from the planner's setpoints to its backend.

Each ``tick`` (50 Hz) reads the backend, takes the newest setpoint from the link
and checks it against the flight limits and for currency, runs the failsafe
decisions (``safety.decide``), moves the flight mode, computes the command for the
backend's control interface (an attitude command from the velocity-height PID, or
a velocity target whose climb rate comes from the height loop) and sends it, then
publishes the vehicle's state (at ``state_rate_hz``) and any events.

``VehicleAgent`` is the composition root; each job is a module of its own, and
the parts change one another only through public methods:

- ``flight_state.FlightState``: the mode, armed, the failsafes in force, and the
  transitions between modes (the mode diagram is there), each queueing its events
  on an ``events.EventQueue``;
- ``setpoint_intake.SetpointIntake``: the newest valid, current setpoint, its
  freshness, and the counts of what was refused;
- ``height_reference.HeightReference``: the goal height and the ramp towards it;
- ``commands.CommandHandler``: operator commands on the bus's command thread,
  acting on the flight state;
- ``steering.Steering``: the command the backend is sent each tick;
- ``reporting.StateReporter``: the ``VehicleState`` the agent publishes;
- ``status_texts.StatusTextRelay``: the autopilot's texts, at a bounded rate.

This module holds the loop and decides when a transition happens: the take-off
complete or timed out, the touchdown, home reached, a failsafe's action, an
autopilot manoeuvre's result.

A backend with an autopilot of its own (MAVLink) flies the take-off, the landing
and the return itself: the agent starts them with the autopilot's commands, sends
no targets while the autopilot flies them, and follows what the autopilot reports
(a landing it started by its own failsafe, a disarm). The first reading decides
where the agent starts: next to a vehicle already flying it attaches in HOLD and
never cuts its motors.

The agent's state is guarded by one lock that ``tick`` and the command handler
take for microseconds. A command that needs the autopilot's acknowledgement waits
for it outside the lock, so the loop keeps ticking meanwhile. Events are queued
and published by the next tick.

The agent talks to the network only through an ``AgentLink`` (``bus.AgentBus`` or a
fake) and to the vehicle only through a ``VehicleBackend``; time comes from an
injected ``Clock``. It does not import zenoh, pymavlink or the simulator.
"""

import logging
import math
import secrets
import threading
from dataclasses import dataclass
from typing import Protocol

from groundstation.protocol import (
    Command,
    CommandReply,
    Event,
    EventKind,
    Failsafe,
    FlightMode,
    Setpoint,
    VehicleState,
)
from groundstation.protocol.inbox import Received
from groundstation.protocol.messages import Geofence
from vehicle_agent import reporting, safety
from vehicle_agent.backends.base import VehicleBackend
from vehicle_agent.clock import Clock
from vehicle_agent.commands import CommandContext, CommandHandler
from vehicle_agent.control import PidGains, VelocityHeightPid
from vehicle_agent.events import EventQueue
from vehicle_agent.flight_state import FlightState
from vehicle_agent.height_reference import HeightReference
from vehicle_agent.maneuvers import ManeuverRunner
from vehicle_agent.modes import AIRBORNE, FLYING
from vehicle_agent.safety import FailsafeAction, FailsafeLimits, Fence
from vehicle_agent.setpoint_intake import SetpointIntake
from vehicle_agent.status_texts import StatusTextRelay
from vehicle_agent.steering import Steering
from vehicle_agent.vehicle import ControlCommand, VehicleReading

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
        self._link = link
        self._clock = clock
        self.limits = limits if limits is not None else FailsafeLimits()
        self.config = config if config is not None else AgentConfig()
        self._lock = threading.Lock()
        self._maneuvers = ManeuverRunner(vehicle_id)

        self._height = HeightReference(
            takeoff_climb_mps=self.config.takeoff_climb_mps,
            landing_descent_mps=self.config.landing_descent_mps,
            max_climb_mps=self.config.max_climb_mps,
            decel_mps2=self.config.height_ref_decel_mps2,
            takeoff_lead_m=self.config.takeoff_lead_m,
        )
        self._flight = FlightState(
            vehicle_id,
            clock,
            min_height_m=self.limits.min_height_m,
            height=self._height,
            events=EventQueue(vehicle_id, clock),
            describe_failsafe=self._failsafe_detail,
        )
        self._intake = SetpointIntake(
            vehicle_id,
            link,
            clock,
            self.limits,
            rejection_event_interval_s=self.config.rejection_event_interval_s,
        )
        self._steering = Steering(
            interface=backend.interface,
            autopilot=self._autopilot is not None,
            pid=VelocityHeightPid(gains),
            limits=self.limits,
            max_climb_mps=self.config.max_climb_mps,
            flight=self._flight,
            height=self._height,
            intake=self._intake,
        )
        self._commands = CommandHandler(
            vehicle_id,
            clock,
            self._lock,
            CommandContext(
                flight=self._flight,
                limits=self.limits,
                autopilot=self._autopilot,
                fence=self.fence,
                position_valid=self._position_valid,
                duplicate_id=lambda: bool(self._link.other_instances()),
                reset_control=self._steering.reset,
            ),
        )
        self._reporter = reporting.StateReporter(vehicle_id, self.instance_id, clock)

        self._last_tick_s: float | None = None
        self._ticks = 0
        self._fault = False
        self._last_fault_s = -math.inf
        self._texts = StatusTextRelay(self.config.autopilot_texts_per_s)
        self._tick_fence = Fence.local(self.limits)
        """The fence in force this tick (the local one and the mission's)."""
        self._state_every = max(
            1, round(self.config.rate_hz / self.config.state_rate_hz)
        )

    # ------------------------------------------------------------------ queries

    @property
    def mode(self) -> FlightMode:
        with self._lock:
            return self._flight.mode

    @property
    def armed(self) -> bool:
        with self._lock:
            return self._flight.armed

    @property
    def failsafe(self) -> Failsafe | None:
        with self._lock:
            return self._flight.safety.primary

    @property
    def active_failsafes(self) -> frozenset[Failsafe]:
        with self._lock:
            return self._flight.safety.active

    @property
    def setpoints_received(self) -> int:
        with self._lock:
            return self._intake.received

    @property
    def setpoints_rejected(self) -> int:
        """Codec rejections plus flight-limit and currency rejections."""
        with self._lock:
            return self._intake.rejected

    @property
    def setpoints_not_current(self) -> int:
        with self._lock:
            return self._intake.not_current

    @property
    def airborne(self) -> bool:
        """The agent believes the vehicle is off the ground."""
        with self._lock:
            return self._flight.airborne

    @property
    def hold_enu_m(self) -> tuple[float, float]:
        """Where a hold keeps the vehicle (east, north) [m]; while tracking, where
        the vehicle was at the last tick."""
        with self._lock:
            return self._flight.hold_enu_m

    def fence(self) -> Fence:
        """The fence in force now: the local one and the mission's, the stricter."""
        fence = Fence.local(self.limits)
        mission = self._link.mission_geofence()
        if mission is None:
            return fence
        return fence.stricter(mission.radius_m, mission.floor_m, mission.ceiling_m)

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
                command = self._steering.safe_command()
            in_control = self._in_control(now_s)
            # On the ground and disarmed a fifth of the rate is enough (the ground
            # station's freshness limit is a second); any event publishes at once.
            flight = self._flight
            every = self._state_every
            if flight.on_ground and not flight.armed:
                every *= GROUND_STATE_DIVIDER
            publish_state = self._ticks % every == 0 or flight.events_waiting
            self._ticks += 1
            state = None
            reading = flight.reading
            if publish_state and reading is not None:
                state = self._reporter.state(
                    reading,
                    flight,
                    self._height,
                    self._intake,
                    position_valid=self._position_valid(reading),
                )
            events = flight.take_events()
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
        reading = self._flight.reading
        if reading is None or not reading.link_ok:
            return False
        return now_s - self._last_fault_s >= self.config.healthy_after_fault_s

    def land_for_exit(self) -> None:
        """Land a flying vehicle because the agent process is stopping."""
        with self._lock:
            reading = self._flight.reading
            mode = self._flight.mode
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
        flight = self._flight
        flight.observe(reading)
        if not flight.attached:
            if not reading.link_ok:
                return None
            flight.attach(reading, now_s)
        self._tick_fence = self.fence()
        if self._autopilot is not None:
            new_texts = self._autopilot.take_status_texts()
            for text in self._texts.relay(new_texts, now_s):
                flight.queue_event(EventKind.AUTOPILOT_TEXT, detail=text)
        rejection = self._intake.poll(now_s)
        if rejection is not None:
            flight.queue_event(EventKind.SETPOINT_REJECTED, detail=rejection)
        self._report_maneuvers()
        if self._autopilot is not None and reading.link_ok and not self._commands.busy:
            flight.follow_autopilot(reading, now_s)
        self._automatic_transitions(reading, now_s)
        fault, self._fault = self._fault, False
        decision = safety.decide(
            flight.safety, self._safety_inputs(now_s, reading, fault), self.limits
        )
        flight.set_safety(decision.state)
        self._apply(decision, reading, now_s)
        return self._steering.command(reading, dt_s, self._tick_fence)

    def _failsafe_detail(self, failsafe: Failsafe) -> str:
        return reporting.failsafe_detail(failsafe, self._flight.reading, self.fence())

    def _position_valid(self, reading: VehicleReading) -> bool:
        return (
            reading.position_valid
            and all(math.isfinite(x) for x in reading.position_enu_m)
            and reading.age_s <= self.limits.position_stale_s
        )

    def _safety_inputs(
        self, now_s: float, reading: VehicleReading, fault: bool
    ) -> safety.SafetyInputs:
        flight = self._flight
        return safety.SafetyInputs(
            now_s=now_s,
            flying=flight.flying,
            flying_since_s=flight.flying_since_s,
            last_setpoint_s=self._intake.arrival_since_s(flight.flying_since_s),
            setpoint_ttl_s=self._intake.ttl_s,
            planner_lost_since_s=self._link.planner_lost_since_s(),
            position_enu_m=reading.position_enu_m,
            airborne=flight.airborne,
            position_valid=self._position_valid(reading),
            battery_fraction=reading.battery_fraction,
            fence=self._tick_fence,
            autopilot_link_ok=reading.link_ok,
            agent_fault=fault,
            duplicate_id=bool(self._link.other_instances()),
        )

    def _report_maneuvers(self) -> None:
        flight = self._flight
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
            flight.queue_event(
                EventKind.COMMAND_RESULT, detail=f"{label} {word}: {result.reason}"
            )
            if not result.accepted and flight.mode in (
                FlightMode.LANDING,
                FlightMode.RETURNING,
            ):
                # The autopilot would not: fly the descent with our own targets.
                flight.release_autopilot()
                if flight.reading is not None:
                    flight.start_landing(flight.reading, f"{label} refused: landing")

    def _automatic_transitions(self, reading: VehicleReading, now_s: float) -> None:
        flight = self._flight
        mode = flight.mode
        if mode is FlightMode.TAKEOFF:
            goal_m = self._height.goal_m
            reached = abs(reading.height_m - goal_m)
            if self._height.ramp_done and reached <= self.config.takeoff_tolerance_m:
                flight.takeoff_complete(now_s)
            elif now_s - flight.mode_since_s > self.config.takeoff_timeout_s:
                self._begin_landing(
                    reading,
                    f"take-off not at {goal_m:.1f} m after "
                    f"{self.config.takeoff_timeout_s:.0f} s (at {reading.height_m:.1f}"
                    " m): landing",
                )
        elif mode is FlightMode.LANDING and self._autopilot is None:
            touchdown_m = self.config.touchdown_height_m
            if self._height.reached_ground(touchdown_m) and (
                reading.on_ground or reading.height_m <= touchdown_m
            ):
                flight.disarm(FlightMode.LANDED, "touchdown, disarmed")
        elif (
            mode is FlightMode.RETURNING
            and not flight.autopilot_flies
            and flight.home_enu_m is not None
        ):
            position = reading.position_enu_m
            away_m = math.dist(position[:2], flight.home_enu_m)
            if away_m <= self.config.home_reached_m:
                flight.start_landing(reading, "home reached")

    def _apply(
        self, decision: safety.SafetyDecision, reading: VehicleReading, now_s: float
    ) -> None:
        """Turn the failsafes' action into flight modes."""
        flight = self._flight
        mode = flight.mode
        action = decision.action
        if flight.brake and action is not FailsafeAction.BRAKE:
            flight.end_brake(reading)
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
            inside = safety.inside_geofence_point(
                reading.position_enu_m, self.limits, self._tick_fence
            )
            flight.stop_takeoff_at(
                inside[:2], inside[2], now_s, "geofence during take-off"
            )
            return
        if mode not in FLYING:
            return
        if action is FailsafeAction.BRAKE:
            flight.start_brake(reading.height_m)
        elif action is FailsafeAction.RETURN:
            if mode is not FlightMode.HOLD or Failsafe.GEOFENCE in decision.entered:
                inside = safety.inside_geofence_point(
                    reading.position_enu_m, self.limits, self._tick_fence
                )
                flight.start_hold(inside[:2], inside[2], "geofence: returning inside")
        elif action is FailsafeAction.HOLD:
            if mode is FlightMode.TRACKING:
                flight.start_hold(
                    reading.position_enu_m[:2],
                    self._height.goal_m,
                    f"{decision.failsafe}: holding",
                )
        elif (
            mode in (FlightMode.HOVER, FlightMode.HOLD)
            and not flight.operator_hold
            and self._intake.is_fresh(now_s, flight.flying_since_s)
        ):
            flight.set_mode(FlightMode.TRACKING, "fresh setpoints")

    def _begin_landing(self, reading: VehicleReading, why: str) -> None:
        """Land: the autopilot's landing if there is one, else our own descent."""
        autopilot = self._autopilot
        if autopilot is None or not reading.link_ok:
            self._flight.start_landing(reading, why)
            return
        self._flight.hand_to_autopilot(FlightMode.LANDING, why)
        self._maneuvers.start("land", autopilot.land)

    def _begin_return(self, reading: VehicleReading, why: str) -> None:
        """Return to launch: the autopilot's RTL if there is one, else fly home."""
        autopilot = self._autopilot
        flight = self._flight
        if autopilot is not None and reading.link_ok:
            flight.hand_to_autopilot(FlightMode.RETURNING, why)
            self._maneuvers.start("return to launch", autopilot.return_to_launch)
            return
        if flight.home_enu_m is None:
            flight.start_landing(reading, f"{why}: no home known, landing here")
            return
        flight.fly_home(why)

    # ------------------------------------------------------------------ commands

    def handle_command_payload(self, payload: bytes | None) -> bytes:
        """Decode a command query's payload, execute it, encode the reply.

        Never raises: an empty or malformed payload gets a rejected reply.
        """
        return self._commands.handle_payload(payload)

    def handle_command(self, command: Command) -> CommandReply:
        """Execute an operator command; thread-safe (``commands.CommandHandler``).

        Returns at once for a vehicle the agent flies itself; with an autopilot,
        once the autopilot answered (the reply carries its result and reason).
        """
        return self._commands.handle(command)
