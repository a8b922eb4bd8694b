"""Operator commands to an agent: decoded, validated, executed, answered.

``CommandHandler`` is the agent's command intake, run on the bus's command
thread: it decodes a query's payload, refuses a command for another vehicle, one
that arrives while the previous is still with the autopilot (a KILL is never
refused: it preempts), or one before the agent has its vehicle, and answers every
command with a ``CommandReply``. Every ``Command`` kind has a handler here
(``HANDLERS``), a function of a ``CommandContext`` called under the agent's lock:
it checks the flight state and either answers at once (a vehicle the agent flies
itself) or returns a ``Pending``: the autopilot's blocking manoeuvre, which the
handler runs outside the lock, so that the loop keeps ticking, then its outcome,
applied under the lock again. The reply carries the result, with the autopilot's
own reason when it refused (``pre-arm ... FAILED: PreArm: Need Position
Estimate``).

The handlers act only through the public transitions of ``FlightState``; this
module imports nothing of ``vehicle_agent.agent``.

Pre-arm (docs/architecture.md, "Failsafes"): no take-off or arming without a valid
position, with a battery below its take-off threshold, outside the fence, above the
fence's ceiling, or while another agent claims the vehicle id; the refusal names the
reason.
"""

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    DecodeError,
    Failsafe,
    FlightMode,
    decode,
    encode,
)
from vehicle_agent import safety
from vehicle_agent.backends.base import Autopilot, CommandResult
from vehicle_agent.clock import Clock
from vehicle_agent.flight_state import FlightState
from vehicle_agent.modes import AUTOPILOT_MANOEUVRES
from vehicle_agent.safety import FailsafeLimits, Fence
from vehicle_agent.vehicle import VehicleReading

_log = logging.getLogger(__name__)

AUTOPILOT_FENCE_MARGIN_M = 5.0
"""The autopilot's fence lies this far outside the agent's (its radius and ceiling),
so that it acts only where the agent's own fence has failed [m]."""

MAX_REASON_CHARS = 1000
"""A reply's reason is cut to this many characters (the wire's bound)."""


@dataclass(frozen=True)
class Pending:
    """A command that needs the autopilot: the blocking call, then its outcome
    (run under the agent's lock)."""

    call: Callable[[], CommandResult]
    done: Callable[[CommandResult], tuple[bool, str]]


Outcome = tuple[bool, str] | Pending


@dataclass(frozen=True)
class CommandContext:
    """What the handlers act on: the agent as its commands see it."""

    flight: FlightState
    limits: FailsafeLimits
    autopilot: Autopilot | None
    fence: Callable[[], Fence]
    """The fence in force now (the local one and the mission's)."""
    position_valid: Callable[[VehicleReading], bool]
    """The agent's verdict on a reading's position (flagged, finite, fresh)."""
    duplicate_id: Callable[[], bool]
    """Another agent instance claims this vehicle id."""
    reset_control: Callable[[], None]
    """Forget the attitude controller's memory (before a take-off)."""


def preflight_refusal(ctx: CommandContext) -> str | None:
    """Why the vehicle must not take off or arm now, or None."""
    reading = ctx.flight.reading
    if reading is None:
        return "no vehicle state yet"
    return safety.preflight_refusal(
        reading.position_enu_m,
        ctx.position_valid(reading),
        reading.battery_fraction,
        ctx.limits,
        fence=ctx.fence(),
        duplicate_id=ctx.duplicate_id(),
    )


def _autopilot_flies(
    ctx: CommandContext, mode: FlightMode, why: str
) -> Callable[[CommandResult], tuple[bool, str]]:
    """The outcome of a manoeuvre the autopilot flies once it accepted it."""

    def done(result: CommandResult) -> tuple[bool, str]:
        if result.accepted:
            ctx.flight.hand_to_autopilot(mode, why)
        return result.accepted, result.reason

    return done


def cmd_arm(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if not flight.on_ground:
        return False, f"in flight (mode {flight.mode.value})"
    refusal = preflight_refusal(ctx)
    if refusal is not None:
        return False, f"pre-arm: {refusal}"
    autopilot = ctx.autopilot
    if autopilot is not None:

        def armed(result: CommandResult) -> tuple[bool, str]:
            if result.accepted:
                flight.operator_reset()
                flight.arm("armed by operator")
            return result.accepted, result.reason

        return Pending(autopilot.arm, armed)
    flight.operator_reset()
    flight.arm("armed by operator")
    return True, "armed"


def cmd_disarm(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if not flight.on_ground:
        return False, "in flight: LAND first, or KILL to cut the motors"
    autopilot = ctx.autopilot
    if autopilot is not None:

        def disarmed(result: CommandResult) -> tuple[bool, str]:
            if result.accepted:
                flight.disarm(FlightMode.DISARMED, "disarmed by operator")
            return result.accepted, result.reason

        return Pending(autopilot.disarm, disarmed)
    flight.disarm(FlightMode.DISARMED, "disarmed by operator")
    return True, "disarmed"


def cmd_takeoff(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if not flight.on_ground:
        return False, f"not on the ground (mode {flight.mode.value})"
    height_m = command.height_m
    if height_m is None:
        return False, "takeoff needs height_m"
    low, high = ctx.limits.min_height_m, ctx.limits.max_height_m
    if not low <= height_m <= high:
        return False, f"height {height_m} m outside [{low}, {high}] m"
    reading = flight.reading
    if reading is None:
        return False, "no vehicle state yet"
    refusal = preflight_refusal(ctx)
    if refusal is not None:
        return False, f"pre-arm: {refusal}"
    fence = ctx.fence()
    if height_m > fence.ceiling_m - fence.margin_m:
        return False, (
            f"height {height_m} m above the fence's ceiling {fence.ceiling_m} m "
            f"less its margin {fence.margin_m} m"
        )
    flight.operator_reset()
    ctx.reset_control()
    why = f"take-off to {height_m:.2f} m"
    autopilot = ctx.autopilot
    previous = flight.mode
    # With an autopilot it climbs by itself: no targets meanwhile.
    flight.start_takeoff(reading, height_m, why, autopilot=autopilot is not None)
    if autopilot is None:
        return True, f"taking off to {height_m:.2f} m"

    def climbing(result: CommandResult) -> tuple[bool, str]:
        if result.accepted and flight.mode is not FlightMode.TAKEOFF:
            # overtaken meanwhile (a kill): the agent follows the autopilot's state
            return False, f"overtaken while taking off ({flight.mode.value})"
        if result.accepted:
            flight.confirm_armed()
            return True, f"taking off to {height_m:.2f} m: {result.reason}"
        flight.takeoff_refused(previous, f"take-off refused: {result.reason}")
        return False, result.reason

    # The autopilot's own fence first, around the agent's (the circle around this
    # vehicle's home contains the fence's cylinder round the mission origin), so
    # that it holds if the agent dies or its telemetry lies.
    home_m = math.hypot(reading.position_enu_m[0], reading.position_enu_m[1])
    fence_radius_m = fence.radius_m + home_m + AUTOPILOT_FENCE_MARGIN_M
    fence_ceiling_m = fence.ceiling_m + AUTOPILOT_FENCE_MARGIN_M

    def fence_then_takeoff() -> CommandResult:
        fenced = autopilot.set_fence(fence_radius_m, fence_ceiling_m)
        if not fenced.accepted:
            return fenced
        return autopilot.takeoff(height_m)

    return Pending(fence_then_takeoff, climbing)


def cmd_land(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if flight.on_ground:
        return True, "already on the ground"
    if flight.mode is FlightMode.LANDING:
        return True, "already landing"
    reading = flight.reading
    assert reading is not None
    autopilot = ctx.autopilot
    if autopilot is None:
        flight.start_landing(reading, "land by operator")
        return True, "landing"

    return Pending(
        autopilot.land, _autopilot_flies(ctx, FlightMode.LANDING, "land by operator")
    )


def cmd_rtl(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if flight.on_ground:
        return False, "on the ground"
    if flight.mode in (FlightMode.LANDING, FlightMode.RETURNING):
        return True, f"already {flight.mode.value}"
    assert flight.reading is not None
    autopilot = ctx.autopilot
    if autopilot is None:
        if flight.home_enu_m is None:
            return False, "no launch point known"
        flight.fly_home("return by operator")
        return True, "returning to launch"

    return Pending(
        autopilot.return_to_launch,
        _autopilot_flies(ctx, FlightMode.RETURNING, "return by operator"),
    )


def cmd_hold(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if flight.on_ground:
        return False, "on the ground"
    latched = flight.safety.latched
    if latched is not None:
        return False, f"failsafe {latched.value} is landing the vehicle"
    reading = flight.reading
    assert reading is not None
    autopilot = ctx.autopilot
    if (
        autopilot is not None
        and flight.mode in AUTOPILOT_MANOEUVRES
        and flight.autopilot_flies
    ):

        def guided(result: CommandResult) -> tuple[bool, str]:
            if not result.accepted:
                return False, result.reason
            flight.release_autopilot()
            flight.operator_hold_here(reading)
            return True, "holding; RESET resumes tracking"

        return Pending(autopilot.guided, guided)
    flight.operator_hold_here(reading)
    return True, "holding; RESET resumes tracking"


def cmd_kill(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    flight.release_operator_hold()
    flight.latch(Failsafe.EMERGENCY)
    autopilot = ctx.autopilot
    if autopilot is None:
        flight.disarm(FlightMode.DISARMED, "killed by operator")
        return True, "motors off"

    def killed(result: CommandResult) -> tuple[bool, str]:
        if result.accepted:
            flight.release_autopilot()
            flight.disarm(FlightMode.DISARMED, "killed by operator")
        return result.accepted, result.reason

    return Pending(autopilot.kill, killed)


def cmd_reset(ctx: CommandContext, command: Command) -> Outcome:
    flight = ctx.flight
    if flight.on_ground:
        flight.operator_reset()
        return True, "failsafes cleared"
    latched = flight.safety.latched
    if latched is not None:
        return False, f"failsafe {latched.value} latched: land first"
    if flight.operator_hold:
        flight.release_operator_hold()
        return True, "operator hold released: tracking on fresh setpoints"
    return True, "nothing to reset"


Handler = Callable[[CommandContext, Command], Outcome]

HANDLERS: dict[CommandKind, Handler] = {
    CommandKind.ARM: cmd_arm,
    CommandKind.DISARM: cmd_disarm,
    CommandKind.TAKEOFF: cmd_takeoff,
    CommandKind.LAND: cmd_land,
    CommandKind.RTL: cmd_rtl,
    CommandKind.HOLD: cmd_hold,
    CommandKind.KILL: cmd_kill,
    CommandKind.RESET: cmd_reset,
}
"""The handler of each command kind: checks and acts under the agent's lock."""


class CommandHandler:
    """One agent's command intake: dispatch, the busy flag and the replies."""

    def __init__(
        self,
        vehicle_id: str,
        clock: Clock,
        lock: threading.Lock,
        context: CommandContext,
    ) -> None:
        """
        Args:
            vehicle_id: the vehicle this agent flies; commands for others are
                refused.
            clock: stamps the replies (wall clock).
            lock: the agent's lock, taken around every handler and outcome.
            context: what the handlers act on.
        """
        self._vehicle_id = vehicle_id
        self._clock = clock
        self._lock = lock
        self._ctx = context
        self._busy = False
        self._reply_seq = 0

    @property
    def busy(self) -> bool:
        """A command is with the autopilot (read under the agent's lock): the loop
        does not follow the autopilot meanwhile."""
        return self._busy

    def handle_payload(self, payload: bytes | None) -> bytes:
        """Decode a command query's payload, execute it, encode the reply.

        Never raises: an empty or malformed payload gets a rejected reply.
        """
        if payload is None or len(payload) == 0:
            return encode(self._reply(None, False, "empty command payload"))
        try:
            command = decode(payload, Command)
        except DecodeError as exc:
            _log.warning("%s: malformed command: %s", self._vehicle_id, exc)
            reason = f"malformed command: {exc}"[:MAX_REASON_CHARS]
            return encode(self._reply(None, False, reason))
        return encode(self.handle(command))

    def handle(self, command: Command) -> CommandReply:
        """Execute an operator command; thread-safe.

        Returns at once for a vehicle the agent flies itself; with an autopilot,
        once the autopilot answered (the reply carries its result and reason).
        """
        if command.vehicle_id != self._vehicle_id:
            return self._reply(
                command.kind, False, f"command for {command.vehicle_id!r}"
            )
        kill = command.kind is CommandKind.KILL
        with self._lock:
            if self._busy and not kill:
                # a kill is never refused: it preempts what is in flight
                outcome: Outcome = (False, "busy with the previous command")
            elif not self._ctx.flight.attached:
                outcome = (False, "no link to the vehicle yet")
            else:
                outcome = HANDLERS[command.kind](self._ctx, command)
                if isinstance(outcome, Pending) and not kill:
                    self._busy = True
        if isinstance(outcome, Pending):
            try:
                result = outcome.call()
            except Exception as exc:  # a backend bug answers, never escapes
                _log.exception("%s: %s failed", self._vehicle_id, command.kind.value)
                result = CommandResult(False, f"{type(exc).__name__}: {exc}")
            with self._lock:
                if not kill:
                    self._busy = False
                accepted, reason = outcome.done(result)
        else:
            accepted, reason = outcome
        level = logging.INFO if accepted else logging.WARNING
        _log.log(
            level,
            "%s: %s %s: %s",
            self._vehicle_id,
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
                vehicle_id=self._vehicle_id,
                kind=kind,
                accepted=accepted,
                reason=reason[:MAX_REASON_CHARS],
                mode=self._ctx.flight.mode,
            )
