"""A mission's life as a state machine of its own (docs/architecture.md,
"Mission lifecycle").

preflight → take-off → running → landing → done, or → aborted when preflight or
take-off fail. ``Lifecycle`` decides the transitions from the vehicles' fresh states
and the mission's clock, and says which commands each transition sends; it plans
nothing, sends nothing and holds no lock, so every rule is a pure function tested
on its own. ``MissionControl`` applies its ``Step``s.
"""

import math
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from groundstation.protocol import (
    COMMAND_REPLY_TIMEOUT_S,
    CommandKind,
    FlightMode,
    Geofence,
    MissionPhase,
    VehicleState,
)
from groundstation.scenarios import Roles, Scenario

FLYING = frozenset({FlightMode.HOVER, FlightMode.TRACKING, FlightMode.HOLD})
ON_GROUND = frozenset({FlightMode.LANDED, FlightMode.DISARMED})
ENDED = frozenset({MissionPhase.DONE, MissionPhase.ABORTED})


INITIALISING = "initialising"
"""How ``not_ready_reason`` begins for a vehicle whose autopilot is still aligning."""


def not_ready_reason(state: VehicleState | None) -> str | None:
    """Why a vehicle cannot take off for a mission now, or None when it can."""
    if state is None:
        return "no fresh state"
    if state.mode not in ON_GROUND | FLYING:
        return f"mode {state.mode.value}"
    if state.position_valid:
        return None
    if state.mode in ON_GROUND and not state.armed:
        unhealthy = ", ".join(state.sensors_unhealthy)
        return f"{INITIALISING}: no valid position yet" + (
            f" (unhealthy: {unhealthy})" if unhealthy else ""
        )
    return "no valid position"


class MissionError(RuntimeError):
    """A mission request that cannot be carried out now (maps to HTTP 409)."""


@dataclass(frozen=True)
class MissionTimeouts:
    state_fresh_s: float = 1.0
    """A vehicle state older than this is not used for planning [s]."""
    preflight_s: float = 20.0
    """Vehicles must be alive, fresh, on the ground (or flying) and report a valid
    position within this [s] (a GPS fix and an EKF take seconds after boot)."""
    initialising_s: float = 90.0
    """Preflight waits up to this [s] while the only vehicles not ready are on the
    ground, reporting fresh states, and still without a valid position: their
    autopilots aligning (ArduCopter needs 18-45 s after boot on 2 cores)."""
    takeoff_s: float = 40.0
    """All vehicles must hover at their heights within this [s]."""
    landing_s: float = 40.0
    """After this, the mission ends even if some vehicle did not report landed."""
    height_tolerance_m: float = 0.35
    command_s: float = COMMAND_REPLY_TIMEOUT_S
    """Timeout of one command query to an agent [s]."""


@dataclass(frozen=True)
class PhaseChange:
    """One transition, as recorded and streamed."""

    mission_id: str
    phase: MissionPhase
    previous: MissionPhase
    reason: str
    at_s: float
    """Mission-control clock (monotonic) [s]."""
    stamp_s: float = field(default_factory=time.time)
    """Wall clock [s since the epoch]."""


@dataclass
class Mission:
    """One mission's record. Mutated only by ``MissionControl`` under its lock."""

    mission_id: str
    scenario: Scenario[Any]
    params: Any
    vehicles: list[str]
    heights_m: dict[str, float]
    roles: Roles
    seed: int = 0
    phase: MissionPhase = MissionPhase.PREFLIGHT
    phase_since_s: float = 0.0
    started_wall_s: float = field(default_factory=time.time)
    reason: str = ""
    """Why the mission is landing or ended (empty for a normal run)."""
    aborted: bool = False
    """A failure (not a stop) sent it landing: it ends ``aborted``."""
    history: list[PhaseChange] = field(default_factory=list)
    geofence: Geofence | None = None
    """The fence published with the World; it only widens during the mission."""
    start_extent_m: float = 0.0
    """The farthest a mission vehicle stood from the origin at the start [m]."""
    left_out: tuple[str, ...] = ()
    """Mission vehicles not flown now: another agent process claims their id."""

    @property
    def planned(self) -> tuple[str, ...]:
        """The vehicles the planner flies."""
        return self.roles.planned

    @property
    def scripted(self) -> tuple[str, ...]:
        """The vehicles a scenario law flies (the mouse)."""
        return self.roles.scripted

    @property
    def ended(self) -> bool:
        return self.phase in ENDED


def new_mission_id() -> str:
    return f"m-{uuid.uuid4().hex[:10]}"


def mission_record(
    mission_id: str,
    scenario: Scenario[Any],
    params: Any,
    vehicles: list[str],
    phase: MissionPhase,
    now_s: float,
    seed: int,
    states: Mapping[str, VehicleState],
) -> Mission:
    """A mission's record for these vehicles (a new one, or one taken over):
    their heights and roles by the scenario, its start extent from ``states``
    (the vehicles' latest)."""
    return Mission(
        mission_id=mission_id,
        scenario=scenario,
        params=params,
        vehicles=vehicles,
        heights_m=dict(zip(vehicles, scenario.heights_m(len(vehicles)), strict=True)),
        roles=scenario.roles(vehicles),
        seed=seed,
        phase=phase,
        phase_since_s=now_s,
        start_extent_m=max(
            (math.hypot(*states[v].position_m[:2]) for v in vehicles if v in states),
            default=0.0,
        ),
    )


@dataclass(frozen=True)
class Step:
    """What a lifecycle decision does: a phase change and the commands it sends."""

    change: PhaseChange | None = None
    commands: tuple[tuple[str, CommandKind, float | None], ...] = ()
    """(vehicle id, kind, height) per command."""
    aborted: bool = False


NO_STEP = Step()


class Lifecycle:
    """The transition rules, given each mission vehicle's fresh state (or None)."""

    def __init__(self, timeouts: MissionTimeouts) -> None:
        self.timeouts = timeouts

    def advance(
        self,
        mission: Mission,
        fresh: Mapping[str, VehicleState | None],
        now_s: float,
    ) -> Step:
        """The step this tick takes; ``NO_STEP`` while the phase holds."""
        if mission.phase == MissionPhase.PREFLIGHT:
            return self._preflight(mission, fresh, now_s)
        if mission.phase == MissionPhase.TAKEOFF:
            return self._takeoff(mission, fresh, now_s)
        if mission.phase == MissionPhase.LANDING:
            return self._landing(mission, fresh, now_s)
        return NO_STEP

    def stop(self, mission: Mission, now_s: float, reason: str) -> Step:
        """Land every vehicle (an operator's stop; nothing if already landing)."""
        if mission.phase in (MissionPhase.LANDING, *ENDED):
            return NO_STEP
        return self._land_all(mission, now_s, reason, aborted=False)

    def _preflight(
        self,
        mission: Mission,
        fresh: Mapping[str, VehicleState | None],
        now_s: float,
    ) -> Step:
        why = {
            v: reason
            for v in mission.vehicles
            if (reason := not_ready_reason(fresh.get(v))) is not None
        }
        waiting = list(why)
        if not waiting:
            return Step(
                change=_change(mission, MissionPhase.TAKEOFF, now_s),
                commands=tuple(
                    (v, CommandKind.TAKEOFF, mission.heights_m[v])
                    for v in mission.vehicles
                ),
            )
        waited_s = now_s - mission.phase_since_s
        initialising = all(r.startswith(INITIALISING) for r in why.values())
        limit_s = (
            max(self.timeouts.preflight_s, self.timeouts.initialising_s)
            if initialising
            else self.timeouts.preflight_s
        )
        if waited_s > limit_s:
            each = "; ".join(f"{v}: {r}" for v, r in why.items())
            reason = (
                f"preflight failed after {waited_s:.0f} s: not ready {waiting} "
                f"({each}){_conflict_note(mission)}"
            )
            return self._land_all(mission, now_s, reason, aborted=True)
        return NO_STEP

    def _takeoff(
        self,
        mission: Mission,
        fresh: Mapping[str, VehicleState | None],
        now_s: float,
    ) -> Step:
        tolerance = self.timeouts.height_tolerance_m
        climbing = [
            v
            for v in mission.vehicles
            if (s := fresh.get(v)) is None
            or s.mode not in FLYING
            or abs(s.position_m[2] - mission.heights_m[v]) > tolerance
        ]
        if not climbing:
            return Step(change=_change(mission, MissionPhase.RUNNING, now_s))
        if now_s - mission.phase_since_s > self.timeouts.takeoff_s:
            reason = f"take-off timed out: {climbing}{_conflict_note(mission)}"
            return self._land_all(mission, now_s, reason, aborted=True)
        return NO_STEP

    def _landing(
        self,
        mission: Mission,
        fresh: Mapping[str, VehicleState | None],
        now_s: float,
    ) -> Step:
        airborne = [
            v
            for v in mission.vehicles
            if (s := fresh.get(v)) is not None
            and s.mode not in ON_GROUND | {FlightMode.CRASHED}
        ]
        timed_out = now_s - mission.phase_since_s > self.timeouts.landing_s
        if airborne and not timed_out:
            return NO_STEP
        end = MissionPhase.ABORTED if mission.aborted else MissionPhase.DONE
        note = f"still airborne at the end: {airborne}" if airborne else ""
        reason = "; ".join(r for r in (mission.reason, note) if r)
        return Step(change=_change(mission, end, now_s, reason))

    def _land_all(
        self, mission: Mission, now_s: float, reason: str, aborted: bool
    ) -> Step:
        return Step(
            change=_change(mission, MissionPhase.LANDING, now_s, reason),
            commands=tuple((v, CommandKind.LAND, None) for v in mission.vehicles),
            aborted=aborted,
        )


def apply(mission: Mission, step: Step) -> None:
    """Enter the step's phase (the caller holds the mission's lock)."""
    change = step.change
    if change is None:
        return
    mission.phase = change.phase
    mission.phase_since_s = change.at_s
    if change.reason:
        mission.reason = change.reason
    if step.aborted:
        mission.aborted = True
    mission.history.append(change)


def _change(
    mission: Mission, phase: MissionPhase, now_s: float, reason: str = ""
) -> PhaseChange:
    return PhaseChange(
        mission_id=mission.mission_id,
        phase=phase,
        previous=mission.phase,
        reason=reason,
        at_s=now_s,
    )


def _conflict_note(mission: Mission) -> str:
    if not mission.left_out:
        return ""
    return f" (ids claimed by several agent processes: {list(mission.left_out)})"
