"""One running tick: snapshot → plan → setpoints, as numbers (nothing is sent here).

The tick takes the freshest state of every planned vehicle, propagates it over its
own age (the only latency compensation here; the planner's ``latency_s`` predicts
the rest, to the time the setpoint applies), plans, and cuts any command past the
agents' speed limit keeping its direction. A scenario's scripted vehicles (the
mouse) are flown by the scenario's law from the same compensated positions.
"""

import logging
import time
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from groundstation.mission.budget import SampleBudget
from groundstation.mission.lifecycle import FLYING, Mission
from groundstation.mission.planning import Planner, PlannerSlot
from groundstation.protocol import VehicleState
from groundstation.protocol.inbox import Received

_log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

MAX_STATE_AGE_S = 0.3
"""A state is propagated over at most this age [s] (older ones are not fresh)."""


@dataclass(frozen=True)
class Observed:
    """A vehicle's state and its age on this process's clock (arrival time)."""

    state: VehicleState
    age_s: float


def update_left_out(mission: Mission, conflicts: Collection[str]) -> None:
    """Leave out of the mission (or fly again) its vehicles whose ids are (no
    longer) in ``conflicts``, claimed by several agent processes."""
    left_out = tuple(v for v in mission.vehicles if v in conflicts)
    if left_out != mission.left_out:
        if left_out:
            _log.error(
                "mission %s: not flying %s: their ids are claimed by several "
                "agent processes",
                mission.mission_id,
                list(left_out),
            )
        else:
            _log.warning(
                "mission %s: identity conflicts resolved: flying %s again",
                mission.mission_id,
                list(mission.left_out),
            )
        mission.left_out = left_out


def fresh_states(
    mission: Mission,
    states: Mapping[str, Received[VehicleState]],
    now_s: float,
    fresh_s: float,
) -> dict[str, Observed]:
    """Mission vehicles with a state at most ``fresh_s`` old, not left out."""
    out = {}
    for v in mission.vehicles:
        entry = states.get(v)
        if entry is None or v in mission.left_out:
            continue
        age_s = now_s - entry.received_monotonic_s
        if age_s <= fresh_s:
            out[v] = Observed(entry.message, age_s)
    return out


@dataclass(frozen=True)
class TickReport:
    """What one running tick did (for stats and the loop's accounting)."""

    replan_ms: float
    ess: float
    state_cost: float
    num_samples: int
    horizon_steps: int
    vehicles: int


@dataclass(frozen=True)
class TickOutput:
    report: TickReport
    members: tuple[str, ...]
    """The planned vehicles that get a setpoint, in ``commands_mps`` order."""
    commands_mps: FloatArray
    """(n, 2) east, north velocity targets [m/s], finite."""
    positions_m: FloatArray
    """(n, 2) the compensated positions the planner saw [m]."""
    mean_paths_m: FloatArray
    """(n, T + 1, 2) the planned mean paths [m]."""
    scripted: tuple[str, ...] = ()
    scripted_commands_mps: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    scripted_positions_m: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    clamped: int = 0
    """Commands cut to the speed limit."""
    dropped: tuple[str, ...] = ()
    """Vehicles whose command was not finite (logged by the caller as a planner
    fault); those the planner withheld on purpose get no setpoint, unlogged."""


def _compensated(observed: Observed) -> tuple[FloatArray, FloatArray]:
    s = observed.state
    age_s = min(max(observed.age_s, 0.0), MAX_STATE_AGE_S)
    velocity = np.array(s.velocity_mps[:2], dtype=np.float64)
    return np.array(s.position_m[:2], dtype=np.float64) + velocity * age_s, velocity


class PlanTick:
    """Plans one tick of a running mission with the slot's planner."""

    def __init__(
        self,
        slot: PlannerSlot,
        build: Callable[[Mission, tuple[str, ...], FloatArray], Planner],
        cost_of: Callable[[Mission, int, FloatArray], Any],
        max_command_speed_mps: float,
        budget: SampleBudget | None = None,
    ) -> None:
        self._slot = slot
        self._build = build
        self._cost_of = cost_of
        self._max_speed_mps = max_command_speed_mps
        self._budget = budget
        self._last: dict[str, Observed] = {}
        """The last state of each vehicle the active planner flies (stand-ins)."""

    def observe(self, report: TickReport, tick_s: float) -> None:
        """The whole tick's duration (snapshot to published), for the budget."""
        if self._budget is not None:
            self._budget.observe(report.num_samples, report.replan_ms * 1e-3, tick_s)

    def reset(self) -> None:
        self._last.clear()
        if self._budget is not None:
            self._budget.reset()

    def run(
        self,
        mission: Mission,
        params_version: int,
        observed: Mapping[str, Observed],
    ) -> TickOutput | None:
        """Plan, or None when nothing can be planned this tick."""
        flying = {
            v: o
            for v, o in observed.items()
            if o.state.mode in FLYING and v not in mission.left_out
        }
        scripted = mission.scripted
        if any(v not in flying for v in scripted):
            return None  # no mouse to chase: the cats hold after their ttl
        members = tuple(v for v in mission.planned if v in flying)
        if not members:
            return None
        current = {v: _compensated(flying[v]) for v in members}
        positions_now = np.array([current[v][0] for v in members])
        swaps = self._slot.swaps
        active = self._slot.acquire(
            members,
            params_version,
            lambda: self._build(mission, members, positions_now),
        )
        if active is None:
            return None
        if self._slot.swaps != swaps and self._budget is not None:
            self._budget.reset()
        for v in members:
            self._last[v] = flying[v]
        # The planner's rows: its members, a departed one at its last state until
        # the planner without it swaps in; a newcomer waits for its own planner.
        wanted = set(active.members) | set(members)
        self._last = {v: o for v, o in self._last.items() if v in wanted}
        if any(v not in self._last for v in active.members):
            return None  # a row nobody has seen yet: wait for the next planner
        rows = [current.get(v) or _compensated(self._last[v]) for v in active.members]
        positions = np.array([r[0] for r in rows])
        velocities = np.array([r[1] for r in rows])
        planner = active.planner
        if active.cost_version != params_version:
            self._slot.set_cost(
                self._cost_of(mission, len(active.members), positions), params_version
            )
        scripted_m = np.array([_compensated(flying[v])[0] for v in scripted]).reshape(
            -1, 2
        )
        if scripted:
            world = mission.scenario.world_state(mission.params, scripted_m)
            if world is not None:
                planner.set_world_state(world)
        samples = (
            self._budget.next_samples(planner.config.num_samples)
            if self._budget is not None
            else None
        )
        started = time.perf_counter()
        out = planner.plan(positions, velocities, num_samples=samples)
        replan_ms = (time.perf_counter() - started) * 1e3
        commands = np.array(out.velocity_command_mps, dtype=np.float64)
        # Agents reject setpoints beyond their speed limit (5 m/s by default) and
        # would hold; a planner excursion past it is cut here, keeping direction.
        speeds = np.hypot(commands[:, 0], commands[:, 1])
        too_fast = speeds > self._max_speed_mps
        if np.any(too_fast):
            commands[too_fast] *= (self._max_speed_mps / speeds[too_fast])[:, None]
        rows_of = {v: i for i, v in enumerate(active.members)}
        flown = [v for v in members if v in rows_of]
        index = np.array([rows_of[v] for v in flown], dtype=np.int64)
        finite = np.all(np.isfinite(commands[index]), axis=1)
        withheld = {active.members[i] for i in out.withheld_rows}
        dropped = tuple(
            v
            for v, ok in zip(flown, finite, strict=True)
            if not ok and v not in withheld
        )
        keep = index[finite]
        scripted_cmd = (
            mission.scenario.scripted_velocities_mps(
                mission.params, positions, scripted_m
            )
            if scripted
            else np.zeros((0, 2))
        )
        return TickOutput(
            report=TickReport(
                replan_ms=replan_ms,
                ess=float(out.ess),
                state_cost=float(out.state_cost),
                num_samples=int(out.num_samples),
                horizon_steps=int(out.horizon_steps),
                vehicles=len(active.members),
            ),
            members=tuple(v for v, ok in zip(flown, finite, strict=True) if ok),
            commands_mps=commands[keep],
            positions_m=positions[keep],
            mean_paths_m=np.asarray(out.mean_path_m)[keep],
            scripted=scripted,
            scripted_commands_mps=np.asarray(scripted_cmd, dtype=np.float64),
            scripted_positions_m=scripted_m,
            clamped=int(np.count_nonzero(too_fast[index])),
            dropped=dropped,
        )
