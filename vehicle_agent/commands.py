"""Operator commands to an agent: validated, executed, answered with a reply.

Every ``Command`` kind has a handler here (``HANDLERS``), a function of the agent
called under its lock by ``VehicleAgent.handle_command``: it checks the agent's
state and either answers at once (a vehicle the agent flies itself) or returns a
``Pending``: the autopilot's blocking manoeuvre, which ``handle_command`` runs
outside the lock on the bus's command thread, then its outcome, applied under the
lock again. The reply carries the result, with the autopilot's own reason when it
refused (``pre-arm ... FAILED: PreArm: Need Position Estimate``).

Pre-arm (docs/architecture.md, "Failsafes"): no take-off or arming without a valid
position, with a battery below its take-off threshold, outside the fence, above the
fence's ceiling, or while another agent claims the vehicle id; the refusal names the
reason.
"""

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from groundstation.protocol import (
    Command,
    CommandKind,
    Failsafe,
    FlightMode,
)
from vehicle_agent import safety
from vehicle_agent.backends.base import CommandResult
from vehicle_agent.modes import AUTOPILOT_MANOEUVRES, ON_GROUND
from vehicle_agent.vehicle import VehicleReading

if TYPE_CHECKING:
    from vehicle_agent.agent import VehicleAgent

_log = logging.getLogger(__name__)

AUTOPILOT_FENCE_MARGIN_M = 5.0
"""The autopilot's fence lies this far outside the agent's (its radius and ceiling),
so that it acts only where the agent's own fence has failed [m]."""


@dataclass(frozen=True)
class Pending:
    """A command that needs the autopilot: the blocking call, then its outcome
    (run under the agent's lock)."""

    call: Callable[[], CommandResult]
    done: Callable[[CommandResult], tuple[bool, str]]


Outcome = tuple[bool, str] | Pending


def on_ground(agent: "VehicleAgent") -> bool:
    return agent._mode in ON_GROUND


def operator_reset(agent: "VehicleAgent") -> None:
    """An operator's RESET (or new take-off): no hold, no failsafe."""
    agent._operator_hold = False
    agent._set_safety(safety.reset(agent._safety))


def preflight_refusal(agent: "VehicleAgent") -> str | None:
    reading = agent._reading
    if reading is None:
        return "no vehicle state yet"
    return safety.preflight_refusal(
        reading.position_enu_m,
        agent._position_valid(reading),
        reading.battery_fraction,
        agent.limits,
        fence=agent._fence(),
        duplicate_id=bool(agent._link.other_instances()),
    )


def _autopilot_flies(
    agent: "VehicleAgent", mode: FlightMode, why: str
) -> Callable[[CommandResult], tuple[bool, str]]:
    """The outcome of a manoeuvre the autopilot flies once it accepted it."""

    def done(result: CommandResult) -> tuple[bool, str]:
        if result.accepted:
            agent._operator_hold = False
            agent._autopilot_flies = True
            agent._set_mode(mode, why)
        return result.accepted, result.reason

    return done


def cmd_arm(agent: "VehicleAgent", command: Command) -> Outcome:
    if not on_ground(agent):
        return False, f"in flight (mode {agent._mode.value})"
    refusal = preflight_refusal(agent)
    if refusal is not None:
        return False, f"pre-arm: {refusal}"
    autopilot = agent._autopilot
    if autopilot is not None:

        def armed(result: CommandResult) -> tuple[bool, str]:
            if result.accepted:
                operator_reset(agent)
                agent._armed = True
                agent._set_mode(FlightMode.LANDED, "armed by operator")
            return result.accepted, result.reason

        return Pending(autopilot.arm, armed)
    operator_reset(agent)
    agent._armed = True
    agent._set_mode(FlightMode.LANDED, "armed by operator")
    return True, "armed"


def cmd_disarm(agent: "VehicleAgent", command: Command) -> Outcome:
    if not on_ground(agent):
        return False, "in flight: LAND first, or KILL to cut the motors"
    autopilot = agent._autopilot
    if autopilot is not None:

        def disarmed(result: CommandResult) -> tuple[bool, str]:
            if result.accepted:
                agent._armed = False
                agent._set_mode(FlightMode.DISARMED, "disarmed by operator")
            return result.accepted, result.reason

        return Pending(autopilot.disarm, disarmed)
    agent._armed = False
    agent._set_mode(FlightMode.DISARMED, "disarmed by operator")
    return True, "disarmed"


def cmd_takeoff(agent: "VehicleAgent", command: Command) -> Outcome:
    if not on_ground(agent):
        return False, f"not on the ground (mode {agent._mode.value})"
    height_m = command.height_m
    if height_m is None:
        return False, "takeoff needs height_m"
    low, high = agent.limits.min_height_m, agent.limits.max_height_m
    if not low <= height_m <= high:
        return False, f"height {height_m} m outside [{low}, {high}] m"
    reading = agent._reading
    if reading is None:
        return False, "no vehicle state yet"
    refusal = preflight_refusal(agent)
    if refusal is not None:
        return False, f"pre-arm: {refusal}"
    fence = agent._fence()
    if height_m > fence.ceiling_m - fence.margin_m:
        return False, (
            f"height {height_m} m above the fence's ceiling {fence.ceiling_m} m "
            f"less its margin {fence.margin_m} m"
        )
    operator_reset(agent)
    agent._pid.reset()
    agent._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
    agent._home_enu_m = agent._hold_enu_m
    agent._yaw_ref_rad = reading.yaw_enu_rad
    agent._height_goal_m = height_m
    why = f"take-off to {height_m:.2f} m"
    autopilot = agent._autopilot
    if autopilot is None:
        agent._armed = True
        agent._height_ref_m = reading.height_m
        agent._set_mode(FlightMode.TAKEOFF, why)
        return True, f"taking off to {height_m:.2f} m"
    # The autopilot climbs by itself: no targets meanwhile.
    agent._height_ref_m = height_m
    agent._autopilot_flies = True
    previous = agent._mode
    agent._set_mode(FlightMode.TAKEOFF, why)

    def climbing(result: CommandResult) -> tuple[bool, str]:
        if result.accepted and agent._mode is not FlightMode.TAKEOFF:
            # overtaken meanwhile (a kill): the agent follows the autopilot's state
            return False, f"overtaken while taking off ({agent._mode.value})"
        if result.accepted:
            agent._armed = True
            return True, f"taking off to {height_m:.2f} m: {result.reason}"
        agent._autopilot_flies = False
        if agent._mode is FlightMode.TAKEOFF:
            agent._set_mode(previous, f"take-off refused: {result.reason}")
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


def cmd_land(agent: "VehicleAgent", command: Command) -> Outcome:
    if on_ground(agent):
        return True, "already on the ground"
    if agent._mode is FlightMode.LANDING:
        return True, "already landing"
    assert agent._reading is not None
    autopilot = agent._autopilot
    if autopilot is None:
        agent._start_landing(agent._reading, "land by operator")
        return True, "landing"

    return Pending(
        autopilot.land, _autopilot_flies(agent, FlightMode.LANDING, "land by operator")
    )


def cmd_rtl(agent: "VehicleAgent", command: Command) -> Outcome:
    if on_ground(agent):
        return False, "on the ground"
    if agent._mode in (FlightMode.LANDING, FlightMode.RETURNING):
        return True, f"already {agent._mode.value}"
    assert agent._reading is not None
    autopilot = agent._autopilot
    if autopilot is None:
        if agent._home_enu_m is None:
            return False, "no launch point known"
        agent._begin_return(agent._reading, "return by operator")
        return True, "returning to launch"

    return Pending(
        autopilot.return_to_launch,
        _autopilot_flies(agent, FlightMode.RETURNING, "return by operator"),
    )


def cmd_hold(agent: "VehicleAgent", command: Command) -> Outcome:
    if on_ground(agent):
        return False, "on the ground"
    if agent._safety.latched is not None:
        return (
            False,
            f"failsafe {agent._safety.latched.value} is landing the vehicle",
        )
    reading = agent._reading
    assert reading is not None
    autopilot = agent._autopilot
    if (
        autopilot is not None
        and agent._mode in AUTOPILOT_MANOEUVRES
        and agent._autopilot_flies
    ):

        def guided(result: CommandResult) -> tuple[bool, str]:
            if not result.accepted:
                return False, result.reason
            agent._autopilot_flies = False
            hold_here(agent, reading)
            return True, "holding; RESET resumes tracking"

        return Pending(autopilot.guided, guided)
    hold_here(agent, reading)
    return True, "holding; RESET resumes tracking"


def hold_here(agent: "VehicleAgent", reading: VehicleReading) -> None:
    agent._operator_hold = True
    agent._hold_enu_m = (reading.position_enu_m[0], reading.position_enu_m[1])
    if agent._mode in AUTOPILOT_MANOEUVRES:
        agent._height_goal_m = max(reading.height_m, agent.limits.min_height_m)
        agent._height_ref_m = reading.height_m
    if agent._mode is FlightMode.TAKEOFF:
        agent._flying_since_s = agent._clock.monotonic_s()
    agent._set_mode(FlightMode.HOLD, "hold by operator")


def cmd_kill(agent: "VehicleAgent", command: Command) -> Outcome:
    agent._operator_hold = False
    agent._set_safety(safety.latch(agent._safety, Failsafe.EMERGENCY))
    autopilot = agent._autopilot
    if autopilot is None:
        agent._armed = False
        agent._set_mode(FlightMode.DISARMED, "killed by operator")
        return True, "motors off"

    def killed(result: CommandResult) -> tuple[bool, str]:
        if result.accepted:
            agent._armed = False
            agent._autopilot_flies = False
            agent._set_mode(FlightMode.DISARMED, "killed by operator")
        return result.accepted, result.reason

    return Pending(autopilot.kill, killed)


def cmd_reset(agent: "VehicleAgent", command: Command) -> Outcome:
    if on_ground(agent):
        operator_reset(agent)
        return True, "failsafes cleared"
    if agent._safety.latched is not None:
        return False, f"failsafe {agent._safety.latched.value} latched: land first"
    if agent._operator_hold:
        agent._operator_hold = False
        return True, "operator hold released: tracking on fresh setpoints"
    return True, "nothing to reset"


HANDLERS: dict[CommandKind, Callable[["VehicleAgent", Command], Outcome]] = {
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
