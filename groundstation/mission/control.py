"""Mission lifecycle (DESIGN §7): idle → preflight → takeoff → running → landing → idle.

``MissionControl`` is driven by the planner loop's ``tick``: every phase change is
decided there, on the loop's clock, so lifecycle logic is testable with a manual
clock and a fake bus. Commands to agents go out on a small thread pool so a slow or
dead agent never stalls the 15 Hz loop. While running, each tick takes the freshest
state of every mission vehicle, compensates for its age, plans and publishes the
setpoints, the planner stats and the plan.
"""

import concurrent.futures
import dataclasses
import logging
import math
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from groundstation.mission.budget import SampleBudget
from groundstation.mission.commands import CommandDispatcher
from groundstation.mission.geofence import mission_geofence, widened
from groundstation.mission.recorder import MissionRecorder
from groundstation.mission.registry import VehicleRegistry
from groundstation.mission.scenarios import (
    MissionScenario,
    get_scenario,
    scenario_names,
)
from groundstation.planner.mppi import PathIntegralPlanner
from groundstation.planner.scenarios import mouse_flee_velocity_mps
from groundstation.protocol import (
    COMMAND_REPLY_TIMEOUT_S,
    Box,
    Command,
    CommandKind,
    CommandReply,
    Event,
    FlightMode,
    Geofence,
    Keys,
    Message,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    PlannerStats,
    Setpoint,
    VehicleState,
    World,
)
from groundstation.protocol.inbox import Received

_log = logging.getLogger(__name__)

_FLYING = frozenset({FlightMode.HOVER, FlightMode.TRACKING, FlightMode.HOLD})
_ON_GROUND = frozenset({FlightMode.LANDED, FlightMode.DISARMED})


class MissionBus(Protocol):
    """What mission control needs of the network (``GroundstationBus`` or a fake)."""

    keys: Keys
    registry: VehicleRegistry
    """Identity conflicts and command results per vehicle (fed by the bus)."""

    def alive_vehicles(self) -> list[str]: ...

    def latest_states(self) -> dict[str, Received[VehicleState]]: ...

    def put(self, key: str, message: Message) -> None: ...

    def send_command(
        self, command: Command, timeout_s: float = ...
    ) -> CommandReply: ...

    def events(self) -> list[Event]: ...


class MissionError(RuntimeError):
    """A mission request that cannot be carried out now (maps to HTTP 409)."""


@dataclass(frozen=True)
class MissionTimeouts:
    state_fresh_s: float = 1.0
    """A vehicle state older than this is not used for planning [s]."""
    preflight_s: float = 20.0
    """Vehicles must be alive, fresh, on the ground (or flying) and report a valid
    position within this [s] (a GPS fix and an EKF take seconds after boot)."""
    takeoff_s: float = 40.0
    """All vehicles must hover at their heights within this [s]."""
    landing_s: float = 40.0
    """After this, the mission is idle even if some vehicle did not report landed."""
    height_tolerance_m: float = 0.35
    command_s: float = COMMAND_REPLY_TIMEOUT_S
    """Timeout of one command query to an agent [s]."""


@dataclass
class Mission:
    mission_id: str
    scenario: MissionScenario
    params: Any
    vehicles: list[str]
    heights_m: dict[str, float]
    phase: MissionPhase = MissionPhase.PREFLIGHT
    phase_since_s: float = 0.0
    started_wall_s: float = field(default_factory=time.time)
    reason: str = ""
    """Why the mission ended early (empty for a normal stop)."""
    mouse_id: str | None = None
    """Cat and mouse: the vehicle flown by the flee law, not by the planner."""
    geofence: Geofence | None = None
    """The fence published with the World; it only widens during the mission."""
    start_extent_m: float = 0.0
    """The farthest a mission vehicle stood from the origin at the start [m]."""
    left_out: tuple[str, ...] = ()
    """Mission vehicles not flown now: another agent process claims their id."""

    @property
    def planned(self) -> list[str]:
        """The vehicles the planner controls (all but the mouse)."""
        return [v for v in self.vehicles if v != self.mouse_id]


@dataclass(frozen=True)
class TickReport:
    """What one running tick did (for stats and the loop's accounting)."""

    replan_ms: float
    ess: float
    state_cost: float
    num_samples: int
    horizon_steps: int
    vehicles: int


PlannerFactory = Callable[[MissionScenario, Any, int], PathIntegralPlanner]


def planner_factory_for(mode: Literal["exact", "swarm"] = "exact") -> PlannerFactory:
    """Planners tuned for each scenario, in ``exact`` or ``swarm`` mode."""
    if mode not in ("exact", "swarm"):
        raise ValueError(f"unknown planner mode {mode!r}: exact or swarm")

    def factory(
        scenario: MissionScenario, params: Any, num_vehicles: int
    ) -> PathIntegralPlanner:
        config = dataclasses.replace(scenario.planner_config(num_vehicles), mode=mode)
        planner = PathIntegralPlanner(config, num_vehicles=num_vehicles, cost=params)
        planner.warm_up()
        return planner

    return factory


default_planner_factory = planner_factory_for("exact")


class MissionControl:
    """One mission at a time over one namespace."""

    def __init__(
        self,
        bus: MissionBus,
        period_s: float,
        timeouts: MissionTimeouts | None = None,
        planner_factory: PlannerFactory = default_planner_factory,
        setpoint_ttl_s: float = 0.5,
        latency_s: float = 0.0,
        max_command_speed_mps: float = 4.5,
        command_executor: concurrent.futures.Executor | None = None,
        sample_budget: SampleBudget | None = None,
    ) -> None:
        self._bus = bus
        self._keys = bus.keys
        self._period_s = period_s
        self._timeouts = timeouts or MissionTimeouts()
        self._planner_factory = planner_factory
        self._ttl_s = setpoint_ttl_s
        self._latency_s = latency_s
        self._max_speed_mps = max_command_speed_mps
        self._budget = sample_budget
        self.commands_clamped = 0
        """Setpoints whose speed was cut to ``max_command_speed_mps``."""
        self._lock = threading.Lock()
        self._mission: Mission | None = None
        self._last: Mission | None = None
        self._planner: PathIntegralPlanner | None = None
        self._planner_members: tuple[str, ...] = ()
        # Commands go out on a pool so a slow agent never stalls the loop; a
        # caller on virtual time passes an executor that runs them at once.
        self._pool: concurrent.futures.Executor = (
            command_executor
            if command_executor is not None
            else concurrent.futures.ThreadPoolExecutor(
                max_workers=8, thread_name_prefix="mission-cmd"
            )
        )
        self._commands = CommandDispatcher(
            bus.send_command, bus.registry, self._pool, self._timeouts.command_s
        )
        self._seq = 0
        self._tick = 0
        self._last_broadcast_s = -1.0e9
        self.recorder = MissionRecorder()
        self.last_report: TickReport | None = None
        """The latest running tick's report (read by status displays)."""

    # -- requests (any thread) --------------------------------------------

    def start(
        self,
        scenario_name: str,
        parameters: Mapping[str, Any],
        vehicles: list[str] | None,
        now_s: float,
    ) -> Mission:
        """Begin a mission: validate, pick vehicles, enter preflight.

        Raises:
            KeyError: unknown scenario.
            ValueError: invalid parameters or unknown vehicles.
            MissionError: a mission is already active, or no vehicle is available.
        """
        scenario = get_scenario(scenario_name)
        alive = self._bus.alive_vehicles()
        if vehicles is None:
            chosen = alive
        else:
            missing = sorted(set(vehicles) - set(alive))
            if missing:
                raise ValueError(f"vehicles not alive: {missing}")
            chosen = sorted(set(vehicles))
        if not chosen:
            raise MissionError("no vehicle is alive in this namespace")
        self._refuse_conflicts(chosen, now_s)
        scenario.check_vehicle_count(len(chosen))
        params = scenario.parse_parameters(parameters, len(chosen))
        with self._lock:
            if self._mission is not None:
                raise MissionError(
                    f"mission {self._mission.mission_id} is {self._mission.phase}; "
                    "stop it first"
                )
            heights = scenario.heights_m(len(chosen))
            states = self._bus.latest_states()
            start_extent_m = max(
                (
                    math.hypot(*states[v].message.position_m[:2])
                    for v in chosen
                    if v in states
                ),
                default=0.0,
            )
            mission = Mission(
                mission_id=f"m-{uuid.uuid4().hex[:10]}",
                scenario=scenario,
                params=params,
                vehicles=chosen,
                heights_m=dict(zip(chosen, heights, strict=True)),
                phase_since_s=now_s,
                mouse_id=chosen[-1] if scenario.has_mouse else None,
                start_extent_m=start_extent_m,
            )
            self._mission = mission
            self._broadcast(mission)
            self._last_broadcast_s = now_s
        self.recorder.begin(mission.mission_id, chosen)
        _log.info(
            "mission %s start scenario=%s vehicles=%d",
            mission.mission_id,
            scenario.name,
            len(chosen),
        )
        return mission

    def _refuse_conflicts(self, vehicles: list[str], now_s: float) -> None:
        """Raise MissionError naming every vehicle claimed by several agents."""
        conflicts = self._bus.registry.conflicts()
        claimed = [conflicts[v] for v in vehicles if v in conflicts]
        if claimed:
            raise MissionError(
                "duplicate vehicle id: "
                + "; ".join(
                    f"{c.vehicle_id} is claimed by {len(c.instance_ids)} agent "
                    f"processes (instances {', '.join(c.instance_ids)})"
                    for c in claimed
                )
                + ". Stop the extra agent process; the vehicle can fly once only "
                "one instance has reported for a few seconds"
            )

    def stop(self, now_s: float, reason: str = "") -> Mission:
        """Land every vehicle of the current mission.

        Raises:
            MissionError: no mission is active.
        """
        with self._lock:
            mission = self._mission
            if mission is None:
                raise MissionError("no mission is active")
            if mission.phase != MissionPhase.LANDING:
                self._enter(mission, MissionPhase.LANDING, now_s, reason)
                self._command_all(mission, CommandKind.LAND)
        return mission

    def update_parameters(self, parameters: Mapping[str, Any]) -> Mission:
        """Change the running scenario's parameters; effective at the next tick.

        Raises:
            MissionError: no mission is active.
            ValueError: invalid parameters.
        """
        with self._lock:
            mission = self._mission
            if mission is None:
                raise MissionError("no mission is active")
            merged = {
                **mission.scenario.parameter_values(mission.params),
                **parameters,
            }
            mission.params = mission.scenario.parse_parameters(
                merged, len(mission.vehicles)
            )
            if self._planner is not None:
                # Takes effect at the next tick; the kernels need no recompilation.
                self._planner.set_cost(mission.params)
            self._last_broadcast_s = -1.0e9
            return mission

    def current(self) -> Mission | None:
        with self._lock:
            return self._mission

    def last(self) -> Mission | None:
        """The current mission, or else the one that ended last."""
        with self._lock:
            return self._mission or self._last

    def warm_up(self) -> None:
        """Compile the planner kernels before the loop starts."""
        for name in scenario_names():
            scenario = get_scenario(name)
            count = 1 if name == "drunken" else 3
            self._planner_factory(
                scenario,
                scenario.default_params(count + 1),
                scenario.planned_count(count + 1) if scenario.has_mouse else count,
            )

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)

    # -- the loop (planner thread) ----------------------------------------

    def tick(self, now_s: float) -> TickReport | None:
        """Advance the lifecycle; plan and publish when running."""
        with self._lock:
            mission = self._mission
            if mission is None:
                return None
            states = self._bus.latest_states()
            self._update_left_out(mission, now_s)
            report: TickReport | None = None
            phase = mission.phase
            if phase == MissionPhase.PREFLIGHT:
                self._preflight(mission, states, now_s)
            elif phase == MissionPhase.TAKEOFF:
                self._takeoff(mission, states, now_s)
            elif phase == MissionPhase.RUNNING:
                report = self._run(mission, states, now_s)
            elif phase == MissionPhase.LANDING:
                self._landing(mission, states, now_s)
            if report is not None:
                self.last_report = report
            self._commands.reap()
            if now_s - self._last_broadcast_s >= 1.0:
                self._broadcast(mission)
                self._last_broadcast_s = now_s
        return report

    def publish_stats(
        self,
        report: TickReport,
        tick_interval_ms: float,
        deadline_misses: int,
        jitter_ms: float,
    ) -> None:
        mission = self.current()
        if mission is None:
            return
        self._bus.put(
            self._keys.planner_stats,
            PlannerStats(
                seq=self._next_seq(),
                stamp_s=time.time(),
                tick=self._tick,
                mission_id=mission.mission_id,
                scenario=mission.scenario.name,
                vehicles=report.vehicles,
                replan_ms=report.replan_ms,
                tick_interval_ms=tick_interval_ms,
                ess=report.ess,
                state_cost=float(np.clip(report.state_cost, -1e9, 1e9)),
                num_samples=report.num_samples,
                horizon_steps=report.horizon_steps,
                deadline_misses=deadline_misses,
                jitter_ms=jitter_ms,
            ),
        )

    # -- phases -----------------------------------------------------------

    def _update_left_out(self, mission: Mission, now_s: float) -> None:
        conflicts = self._bus.registry.conflicts()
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

    def _fresh(
        self,
        mission: Mission,
        states: dict[str, Received[VehicleState]],
        vehicle_id: str,
        now_s: float,
    ) -> VehicleState | None:
        """The vehicle's state if it is fresh and not left out of the mission."""
        if vehicle_id in mission.left_out:
            return None
        entry = states.get(vehicle_id)
        if (
            entry is None
            or now_s - entry.received_monotonic_s > self._timeouts.state_fresh_s
        ):
            return None
        return entry.message

    def _preflight(
        self, mission: Mission, states: dict[str, Received[VehicleState]], now_s: float
    ) -> None:
        waiting = []
        for vehicle_id in mission.vehicles:
            state = self._fresh(mission, states, vehicle_id, now_s)
            if (
                state is None
                or state.mode not in _ON_GROUND | _FLYING
                or not state.position_valid  # the agent refuses take-off without
            ):
                waiting.append(vehicle_id)
        if not waiting:
            self._enter(mission, MissionPhase.TAKEOFF, now_s)
            for vehicle_id in mission.vehicles:
                self._command(
                    vehicle_id,
                    CommandKind.TAKEOFF,
                    mission,
                    mission.heights_m[vehicle_id],
                )
        elif now_s - mission.phase_since_s > self._timeouts.preflight_s:
            self._abort(
                mission,
                now_s,
                f"preflight failed: not ready {waiting}{_conflict_note(mission)}",
            )

    def _takeoff(
        self, mission: Mission, states: dict[str, Received[VehicleState]], now_s: float
    ) -> None:
        climbing = []
        for vehicle_id in mission.vehicles:
            state = self._fresh(mission, states, vehicle_id, now_s)
            target = mission.heights_m[vehicle_id]
            if (
                state is None
                or state.mode not in _FLYING
                or abs(state.position_m[2] - target) > self._timeouts.height_tolerance_m
            ):
                climbing.append(vehicle_id)
        if not climbing:
            self._enter(mission, MissionPhase.RUNNING, now_s)
            self.recorder.running(now_s)
        elif now_s - mission.phase_since_s > self._timeouts.takeoff_s:
            self._abort(
                mission,
                now_s,
                f"take-off timed out: {climbing}{_conflict_note(mission)}",
            )

    def _landing(
        self, mission: Mission, states: dict[str, Received[VehicleState]], now_s: float
    ) -> None:
        airborne = [
            v
            for v in mission.vehicles
            if (s := self._fresh(mission, states, v, now_s)) is not None
            and s.mode not in _ON_GROUND | {FlightMode.CRASHED}
        ]
        timed_out = now_s - mission.phase_since_s > self._timeouts.landing_s
        if not airborne or timed_out:
            if airborne:
                _log.warning(
                    "mission %s: still airborne at idle: %s",
                    mission.mission_id,
                    airborne,
                )
            self._enter(mission, MissionPhase.IDLE, now_s)
            self._broadcast(mission)
            self._last = mission
            self._mission = None
            self._planner = None
            self._planner_members = ()

    def _run(
        self, mission: Mission, states: dict[str, Received[VehicleState]], now_s: float
    ) -> TickReport | None:
        tick_started = time.perf_counter()
        members: list[str] = []
        vehicle_states: list[VehicleState] = []
        ages_s: list[float] = []
        mouse_m: np.ndarray | None = None
        if mission.mouse_id is not None:
            mouse = self._fresh(mission, states, mission.mouse_id, now_s)
            if mouse is None or mouse.mode not in _FLYING:
                return None  # no mouse to chase: the cats hold after their ttl
            age_s = now_s - states[mission.mouse_id].received_monotonic_s
            mouse_m = np.array(mouse.position_m[:2]) + np.array(
                mouse.velocity_mps[:2]
            ) * (min(max(age_s, 0.0), 0.3) + self._latency_s)
        for vehicle_id in mission.planned:
            state = self._fresh(mission, states, vehicle_id, now_s)
            if state is not None and state.mode in _FLYING:
                members.append(vehicle_id)
                vehicle_states.append(state)
                # Age on this process's own clock (arrival time), so that clock
                # offsets between machines never enter the compensation.
                age_s = now_s - states[vehicle_id].received_monotonic_s
                ages_s.append(min(max(age_s, 0.0), 0.3))
        if not members:
            return None
        if tuple(members) != self._planner_members or self._planner is None:
            self._planner = self._planner_factory(
                mission.scenario, mission.params, len(members)
            )
            self._planner_members = tuple(members)
            if self._budget is not None:
                self._budget.reset()
        positions = np.array([s.position_m[:2] for s in vehicle_states], dtype=float)
        velocities = np.array([s.velocity_mps[:2] for s in vehicle_states], dtype=float)
        # Latency compensation, part one: each state is propagated over its own
        # age (plus ``latency_s``); the planner config predicts the rest, up to
        # the time the setpoint applies.
        lead_s = np.asarray(ages_s)[:, None] + self._latency_s
        positions = positions + velocities * lead_s
        started = time.perf_counter()
        if mouse_m is not None:
            self._planner.set_world_state(mouse_m)
        samples = (
            self._budget.next_samples(self._planner.config.num_samples)
            if self._budget is not None
            else None
        )
        out = self._planner.plan(positions, velocities, num_samples=samples)
        replan_ms = (time.perf_counter() - started) * 1e3
        self._tick += 1
        commands = np.array(out.velocity_command_mps, dtype=float)
        # Agents reject setpoints beyond their speed limit (5 m/s by default) and
        # would hold; a planner excursion past it is cut here instead, keeping
        # the direction.
        speeds = np.hypot(commands[:, 0], commands[:, 1])
        too_fast = speeds > self._max_speed_mps
        if np.any(too_fast):
            commands[too_fast] *= (self._max_speed_mps / speeds[too_fast])[:, None]
            self.commands_clamped += int(np.count_nonzero(too_fast))
        stamp = time.time()
        for i, vehicle_id in enumerate(members):
            command = commands[i]
            if not np.all(np.isfinite(command)):
                _log.error("planner produced a non-finite command for %s", vehicle_id)
                continue
            self._bus.put(
                self._keys.setpoint(vehicle_id),
                Setpoint(
                    seq=self._next_seq(),
                    stamp_s=stamp,
                    vehicle_id=vehicle_id,
                    mission_id=mission.mission_id,
                    velocity_mps=(float(command[0]), float(command[1])),
                    height_m=mission.heights_m[vehicle_id],
                    ttl_s=self._ttl_s,
                ),
            )
        if mouse_m is not None and mission.mouse_id is not None:
            self._publish_mouse(mission, positions, mouse_m, stamp)
        paths = np.asarray(out.mean_path_m)
        self._bus.put(
            self._keys.planner_plan,
            Plan(
                seq=self._next_seq(),
                stamp_s=stamp,
                tick=self._tick,
                mission_id=mission.mission_id,
                dt_s=self._period_s,
                paths=[
                    PlannedPath(
                        vehicle_id=vehicle_id,
                        positions_m=[(float(p[0]), float(p[1])) for p in paths[i]],
                        height_m=mission.heights_m[vehicle_id],
                    )
                    for i, vehicle_id in enumerate(members)
                ],
            ),
        )
        if mouse_m is not None and mission.mouse_id is not None:
            self.recorder.sample(
                now_s,
                [*members, mission.mouse_id],
                np.vstack([positions, mouse_m]),
                replan_ms,
                out.num_samples,
            )
        else:
            self.recorder.sample(now_s, members, positions, replan_ms, out.num_samples)
        if self._budget is not None:
            self._budget.observe(
                out.num_samples, replan_ms * 1e-3, time.perf_counter() - tick_started
            )
        return TickReport(
            replan_ms=replan_ms,
            ess=float(out.ess),
            state_cost=float(out.state_cost),
            num_samples=int(out.num_samples),
            horizon_steps=int(out.horizon_steps),
            vehicles=len(members),
        )

    def _publish_mouse(
        self, mission: Mission, cats_m: np.ndarray, mouse_m: np.ndarray, stamp: float
    ) -> None:
        """The mouse flies the paper's flee law from the live cat positions."""
        assert mission.mouse_id is not None
        vmax = float(getattr(mission.params, "vmax_mouse_mps", 3.0))
        velocity = mouse_flee_velocity_mps(cats_m, mouse_m, vmax)
        self._bus.put(
            self._keys.setpoint(mission.mouse_id),
            Setpoint(
                seq=self._next_seq(),
                stamp_s=stamp,
                vehicle_id=mission.mouse_id,
                mission_id=mission.mission_id,
                velocity_mps=(float(velocity[0]), float(velocity[1])),
                height_m=mission.heights_m[mission.mouse_id],
                ttl_s=self._ttl_s,
            ),
        )

    # -- helpers ------------------------------------------------------------

    def _enter(
        self, mission: Mission, phase: MissionPhase, now_s: float, reason: str = ""
    ) -> None:
        _log.info(
            "mission %s phase %s -> %s%s",
            mission.mission_id,
            mission.phase,
            phase,
            f" ({reason})" if reason else "",
        )
        mission.phase = phase
        mission.phase_since_s = now_s
        if reason:
            mission.reason = reason
        self._last_broadcast_s = -1.0e9

    def _abort(self, mission: Mission, now_s: float, reason: str) -> None:
        _log.error("mission %s aborted: %s", mission.mission_id, reason)
        self._enter(mission, MissionPhase.LANDING, now_s, reason)
        self._command_all(mission, CommandKind.LAND)

    def _command_all(self, mission: Mission, kind: CommandKind) -> None:
        for vehicle_id in mission.vehicles:
            self._command(vehicle_id, kind, mission)

    def _command(
        self,
        vehicle_id: str,
        kind: CommandKind,
        mission: Mission,
        height_m: float | None = None,
    ) -> None:
        command = Command(
            seq=self._next_seq(),
            stamp_s=time.time(),
            vehicle_id=vehicle_id,
            kind=kind,
            height_m=height_m,
            mission_id=mission.mission_id,
        )
        self._commands.submit(command)

    def _broadcast(self, mission: Mission) -> None:
        stamp = time.time()
        scenario = mission.scenario
        mission.geofence = widened(
            mission.geofence,
            mission_geofence(
                scenario,
                mission.params,
                list(mission.heights_m.values()),
                mission.start_extent_m,
            ),
        )
        self._bus.put(
            self._keys.mission,
            MissionState(
                seq=self._next_seq(),
                stamp_s=stamp,
                mission_id=mission.mission_id,
                scenario=scenario.name,
                phase=mission.phase,
                parameters=scenario.parameter_values(mission.params),
                vehicles=mission.vehicles,
            ),
        )
        self._bus.put(
            self._keys.world,
            World(
                seq=self._next_seq(),
                stamp_s=stamp,
                mission_id=mission.mission_id,
                obstacles=[
                    Box(name=f"obstacle-{i}", min_m=lo, max_m=hi)
                    for i, (lo, hi) in enumerate(scenario.obstacle_boxes_m())
                ],
                target_m=scenario.target_m,
                geofence=mission.geofence,
                mouse_id=mission.mouse_id,
            ),
        )

    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq


def _conflict_note(mission: Mission) -> str:
    if not mission.left_out:
        return ""
    return f" (ids claimed by several agent processes: {list(mission.left_out)})"
