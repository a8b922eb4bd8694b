"""Mission control: one mission at a time over one namespace (docs/architecture.md,
"Mission lifecycle").

The parts, each in its own module: the mission's life (``lifecycle``: phases and
the commands each transition sends), the running tick (``tick``: snapshot → plan →
setpoints, with its planner rebuilt off the tick by ``planning``), command dispatch
(``commands``: acks, timeouts, retries), the outbox (``outbox``: every message
built for the wire), the recording (``track``: what goes into the mission's file)
and the hot standby's side (``standby``: a standby's refusal, what a new leader
takes over). ``MissionControl`` holds them together: requests arrive on any
thread (the REST API's), ``tick`` on the planner loop's. A short lock guards the
mission record; no lock is held while planning, so ``current()``, ``stop()`` and
``/health`` never wait for a replan.
"""

import concurrent.futures
import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from groundstation.mission.archive import MissionArchive
from groundstation.mission.budget import SampleBudget
from groundstation.mission.commands import CommandDispatcher, Outcome
from groundstation.mission.journal import (
    Journal,
    command_data,
    event_data,
    phase_data,
)
from groundstation.mission.lifecycle import (
    Lifecycle,
    Mission,
    MissionError,
    MissionTimeouts,
    PhaseChange,
    Step,
    apply,
    mission_record,
    new_mission_id,
)
from groundstation.mission.outbox import Outbox
from groundstation.mission.planning import (
    Planner,
    PlannerFactory,
    PlannerSlot,
    build_planner,
    default_planner_factory,
    planner_factory_for,
    warm_up_planners,
)
from groundstation.mission.recorder import MissionRecorder
from groundstation.mission.registry import VehicleRegistry, conflict_refusal
from groundstation.mission.report import LoopCounters, mission_summary
from groundstation.mission.standby import (
    Role,
    handover_reason,
    takeover,
    takeover_reason,
)
from groundstation.mission.tick import (
    PlanTick,
    TickOutput,
    TickReport,
    fresh_states,
    update_left_out,
)
from groundstation.mission.track import RECORDED_PER_VEHICLE_KIND_PER_S, TrackFeed
from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    Keys,
    Message,
    MissionPhase,
    MissionState,
    VehicleState,
    World,
)
from groundstation.protocol.inbox import Received
from groundstation.scenarios import Scenario, get_scenario

__all__ = [
    "Mission",
    "MissionControl",
    "MissionError",
    "MissionTimeouts",
    "PlannerFactory",
    "TickReport",
    "default_planner_factory",
    "planner_factory_for",
]

_log = logging.getLogger(__name__)

BROADCAST_PERIOD_S = 1.0
"""MissionState and World are sent on change and at least this often [s]."""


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

    def add_event_listener(self, listener: Callable[[Event], None]) -> None: ...


LAND_RETRIES = 2
"""A LAND or KILL that got no valid reply is sent this many more times."""


def _retries(kind: CommandKind) -> int:
    return LAND_RETRIES if kind in (CommandKind.LAND, CommandKind.KILL) else 0


class MissionControl:
    """One mission at a time over one namespace."""

    def __init__(
        self,
        bus: MissionBus,
        period_s: float,
        timeouts: MissionTimeouts | None = None,
        planner_factory: PlannerFactory = default_planner_factory,
        setpoint_ttl_s: float = 0.5,
        max_command_speed_mps: float = 4.5,
        command_executor: concurrent.futures.Executor | None = None,
        planner_executor: concurrent.futures.Executor | None = None,
        sample_budget: SampleBudget | None = None,
        archive: MissionArchive | None = None,
        seed: int = 0,
        record_budget_per_s: float = RECORDED_PER_VEHICLE_KIND_PER_S,
        wall_clock_s: Callable[[], float] = time.time,
    ) -> None:
        """
        Args:
            command_executor, planner_executor: where command queries and
                planner rebuilds run (default: threads); a caller on virtual
                time passes executors that run them at once.
            archive: where each mission is recorded (None: memory only).
            seed: the first mission's planner noise seed; each mission after it
                takes the next.
            record_budget_per_s: states (and setpoints) recorded per second over
                all vehicles, thinned evenly beyond.
            wall_clock_s: what stamps the messages sent (the real wall clock; a
                flight on virtual time passes its own, as its agents read).
        """
        self._bus = bus
        self._keys = bus.keys
        self._period_s = period_s
        self._timeouts = timeouts or MissionTimeouts()
        self._lifecycle = Lifecycle(self._timeouts)
        self._planner_factory = planner_factory
        self._seed = seed
        self._missions_started = 0
        self._lock = threading.Lock()
        self._mission: Mission | None = None
        self._last: Mission | None = None
        self._role = Role()
        """Leader or standby (``follow``, ``lead``): a standby refuses requests."""
        self._params_version = 0
        self._recording = TrackFeed(archive, self._keys, record_budget_per_s)
        """The current mission's recording, and what goes into it."""
        self._pool: concurrent.futures.Executor = (
            command_executor
            if command_executor is not None
            else concurrent.futures.ThreadPoolExecutor(
                max_workers=8, thread_name_prefix="mission-cmd"
            )
        )
        self.journal = Journal()
        """Agents' events, phases, command results and API actions, in order."""
        self._commands = CommandDispatcher(
            bus.send_command,
            bus.registry,
            self._pool,
            self._timeouts.command_s,
            on_outcome=self._on_command_outcome,
        )
        self._outbox = Outbox(bus.put, self._keys, setpoint_ttl_s, wall_clock_s)
        self._slot = PlannerSlot(planner_executor)
        self._tick_planner = PlanTick(
            self._slot,
            build=self._build_planner,
            cost_of=lambda m, n, p: m.scenario.cost(m.params, n, p),
            max_command_speed_mps=max_command_speed_mps,
            budget=sample_budget,
        )
        self._tick = 0
        self._last_broadcast_s = -math.inf
        self.commands_clamped = 0
        """Setpoints whose speed was cut to ``max_command_speed_mps`` (all time)."""
        self.recorder = MissionRecorder()
        """The current (or last) mission's positions and replan times, for its
        summary."""
        self.last_report: TickReport | None = None
        """The latest running tick's report (read by status displays)."""
        self.loop_counters: Callable[[], LoopCounters] | None = None
        """The planner loop's tick and deadline-miss counts (set by the service),
        so each mission's summary counts its own."""
        self._loop_at_start: LoopCounters | None = None
        self._clamped_at_start = 0
        self.summaries: dict[str, dict[str, Any]] = {}
        """Summary of every mission this process flew, by mission id."""
        bus.add_event_listener(self._on_event)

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
        self._role.refuse()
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
        self._refuse_conflicts(chosen)
        scenario.check_vehicle_count(len(chosen))
        params = scenario.parse_parameters(parameters, len(chosen))
        with self._lock:
            if self._mission is not None:
                raise MissionError(
                    f"mission {self._mission.mission_id} is {self._mission.phase}; "
                    "stop it first"
                )
            mission = self._record(
                new_mission_id(),
                scenario,
                params,
                chosen,
                MissionPhase.PREFLIGHT,
                now_s,
            )
            self._missions_started += 1
            self._begin(
                mission,
                PhaseChange(
                    mission.mission_id,
                    MissionPhase.PREFLIGHT,
                    MissionPhase.IDLE,
                    "",
                    now_s,
                ),
                now_s,
            )
        _log.info(
            "mission %s start scenario=%s vehicles=%d",
            mission.mission_id,
            scenario.name,
            len(chosen),
        )
        return mission

    def _record(
        self,
        mission_id: str,
        scenario: Scenario[Any],
        params: Any,
        vehicles: list[str],
        phase: MissionPhase,
        now_s: float,
    ) -> Mission:
        """A mission's record for these vehicles (a new one, or one taken over)."""
        return mission_record(
            mission_id,
            scenario,
            params,
            vehicles,
            phase,
            now_s,
            seed=self._seed + self._missions_started,
            states={v: e.message for v, e in self._bus.latest_states().items()},
        )

    def _begin(self, mission: Mission, change: PhaseChange, now_s: float) -> None:
        """Make ``mission`` the current one (under the lock): planner, recording,
        its first phase change, its first broadcast."""
        self._mission = mission
        self._params_version += 1
        self._slot.reset()
        self._tick_planner.reset()
        self._open_track(mission)
        self._loop_at_start = self.loop_counters() if self.loop_counters else None
        self._clamped_at_start = self.commands_clamped
        self.recorder.begin(mission.mission_id, [*mission.planned, *mission.scripted])
        if mission.phase == MissionPhase.RUNNING:
            self.recorder.running(now_s)
        mission.history.append(change)
        self._note_phase(change)
        self._broadcast(mission, now_s)

    # -- leadership (election, ``standby``; docs/architecture.md, "Hot standby") --

    @property
    def standby(self) -> str | None:
        """Why this instance does not lead (its requests are refused), or None."""
        return self._role.standby

    def follow(self, leader: str | None) -> None:
        """Stop leading: plan nothing, send nothing, refuse requests. A mission
        this instance flew is let go without landing: the new leader flies it."""
        with self._lock:
            self._role.follow(leader)
            mission = self._mission
            if mission is not None:
                mission.reason = handover_reason(leader)
                _log.warning("mission %s handed over to %s", mission.mission_id, leader)
                self._end(mission)

    def lead(
        self,
        epoch: int,
        leader_id: str,
        mirrored: MissionState | None,
        world: World | None,
        now_s: float,
    ) -> Mission | None:
        """Lead with fence (``epoch``, ``leader_id``); take over ``mirrored``, the
        last mission state the previous leader sent, if it has not ended.

        The mission keeps its id, scenario, parameters, vehicles and phase; its
        phase's timeout counts from now; the planner starts cold (u = 0). Returns
        the mission taken over, or None.
        """
        with self._lock:
            self._role.lead()
            self._outbox.fence = (epoch, leader_id)
            if self._mission is not None or mirrored is None:
                return self._mission
            taken = takeover(mirrored, world)
            if taken is None:
                return None
            mission = self._record(
                taken.mission_id,
                taken.scenario,
                taken.params,
                taken.vehicles,
                taken.phase,
                now_s,
            )
            mission.reason = taken.reason
            if taken.geofence is not None:
                mission.geofence = taken.geofence
            self._begin(
                mission,
                PhaseChange(
                    mission.mission_id,
                    mission.phase,
                    mission.phase,
                    takeover_reason(epoch, leader_id),
                    now_s,
                ),
                now_s,
            )
            if mission.phase == MissionPhase.RUNNING:
                self._prebuild(mission, from_states=True)
        _log.warning(
            "mission %s taken over in phase %s", mission.mission_id, mission.phase
        )
        return mission

    def _refuse_conflicts(self, vehicles: list[str]) -> None:
        """Raise MissionError naming every vehicle claimed by several agents."""
        refusal = conflict_refusal(self._bus.registry.conflicts(), vehicles)
        if refusal:
            raise MissionError(refusal)

    def stop(self, now_s: float, reason: str = "") -> Mission:
        """Land every vehicle of the current mission.

        Raises:
            MissionError: no mission is active, or this instance is a standby.
        """
        self._role.refuse()
        with self._lock:
            mission = self._mission
            if mission is None:
                raise MissionError("no mission is active")
            self._take(mission, self._lifecycle.stop(mission, now_s, reason), now_s)
        return mission

    def update_parameters(self, parameters: Mapping[str, Any]) -> Mission:
        """Change the running scenario's parameters; effective at the next tick.

        Raises:
            MissionError: no mission is active, or this instance is a standby.
            ValueError: invalid parameters.
        """
        self._role.refuse()
        with self._lock:
            mission = self._mission
            if mission is None:
                raise MissionError("no mission is active")
            mission.params = mission.scenario.parse_parameters(
                parameters, len(mission.vehicles), base=mission.params
            )
            self._params_version += 1
            self._last_broadcast_s = -math.inf
            return mission

    @property
    def fence(self) -> tuple[int, str]:
        """The fencing token of this ground station's setpoints (epoch, id)."""
        return self._outbox.fence

    def current(self) -> Mission | None:
        with self._lock:
            return self._mission

    def last(self) -> Mission | None:
        """The current mission, or else the one that ended last."""
        with self._lock:
            return self._mission or self._last

    # -- operators' vehicle commands (any thread) ---------------------------

    def command_vehicle(
        self, vehicle_id: str, kind: CommandKind, height_m: float | None = None
    ) -> Outcome:
        """An operator's command to one vehicle, on the one command path:
        numbered by the outbox, sent by the dispatcher (a LAND or KILL with no
        valid reply again), its reply logged and recorded. Waits for the reply.

        Raises:
            MissionError: this instance is a standby and the command is not a
                KILL (which any instance may send: safety first).
        """
        if kind != CommandKind.KILL:
            self._role.refuse()
        return self._commands.call(
            self._numbered(vehicle_id, kind, height_m, self._mission_id_now()),
            retries=_retries(kind),
        )

    def land_all(self, now_s: float) -> list[Outcome]:
        """LAND to every live vehicle at once, from any instance (safety first):
        the leader also ends its mission. One dead agent's timeout delays no
        other vehicle's LAND."""
        if self._role.standby is None:
            # no mission, or it ended meanwhile: land everyone anyway
            with contextlib.suppress(MissionError):
                self.stop(now_s, "emergency land-all")
        alive = self._bus.alive_vehicles()
        mission_id = self._mission_id_now()
        commands = [
            self._numbered(v, CommandKind.LAND, None, mission_id) for v in alive
        ]
        with concurrent.futures.ThreadPoolExecutor(
            max_workers=max(1, min(32, len(alive))), thread_name_prefix="land-all"
        ) as pool:
            return list(
                pool.map(
                    lambda c: self._commands.call(c, retries=LAND_RETRIES), commands
                )
            )

    def _mission_id_now(self) -> str:
        with self._lock:
            mission = self._mission or self._last
        return mission.mission_id if mission is not None else ""

    def note_action(
        self, who: str, what: str, detail: Mapping[str, Any], outcome: str
    ) -> None:
        """An API action (who did what, and how it went): journal and recording."""
        data = {"who": who, "what": what, "detail": dict(detail), "outcome": outcome}
        self.journal.append("action", data)
        self._recording.action(who, what, dict(detail), outcome)

    def record_state(self, key: str, state: VehicleState) -> None:
        """A vehicle state as received (Zenoh's thread): into the recording,
        thinned beyond ``record_budget_per_s``."""
        self._recording.state(key, state, self._mission)

    def _record_sent(self, key: str, message: Message) -> None:
        """A message the outbox sent: into the recording, setpoints thinned as
        the states are."""
        self._recording.sent(key, message, self._mission)

    def warm_up(self) -> None:
        """Compile the planner kernels before the loop starts (every scenario)."""
        warm_up_planners(self._planner_factory)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._slot.close()
        with self._lock:
            track = self._recording.detach()
        if track is not None:
            track.close({"complete": False, "reason": "ground station closed"})

    # -- the loop (planner thread) ----------------------------------------

    def tick(self, now_s: float) -> TickReport | None:
        """Advance the lifecycle; plan and publish when running."""
        started = time.perf_counter()
        states = self._bus.latest_states()
        with self._lock:
            mission = self._mission
            if mission is None:
                self._commands.reap()
                return None
            update_left_out(mission, self._bus.registry.conflicts())
            fresh = fresh_states(mission, states, now_s, self._timeouts.state_fresh_s)
            self._take(
                mission,
                self._lifecycle.advance(
                    mission, {v: o.state for v, o in fresh.items()}, now_s
                ),
                now_s,
            )
            running = mission.phase == MissionPhase.RUNNING
            version = self._params_version
        report: TickReport | None = None
        if running:
            out = self._tick_planner.run(mission, version, fresh)
            if out is not None:
                report = self._publish(mission, out, now_s)
                # the sample budget models the whole tick, publishing included
                self._tick_planner.observe(report, time.perf_counter() - started)
        self._commands.reap()
        with self._lock:
            if self._mission is mission and (
                now_s - self._last_broadcast_s >= BROADCAST_PERIOD_S
            ):
                self._broadcast(mission, now_s)
        if report is not None:
            self.last_report = report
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
        self._outbox.stats(
            mission, report, self._tick, tick_interval_ms, deadline_misses, jitter_ms
        )

    # -- internals ----------------------------------------------------------

    def _take(self, mission: Mission, step: Step, now_s: float) -> None:
        """Apply a lifecycle step (under the lock): phase, commands, the end."""
        if step.change is None:
            return
        change = step.change
        _log.log(
            logging.ERROR if step.aborted else logging.INFO,
            "mission %s phase %s -> %s%s",
            mission.mission_id,
            change.previous,
            change.phase,
            f" ({change.reason})" if change.reason else "",
        )
        apply(mission, step)
        self._note_phase(change)
        for vehicle_id, kind, height_m in step.commands:
            self._command(mission, vehicle_id, kind, height_m)
        if change.phase == MissionPhase.RUNNING:
            self.recorder.running(now_s)
        if change.phase == MissionPhase.TAKEOFF:
            self._prebuild(mission)
        self._broadcast(mission, now_s)
        if mission.ended:
            self._end(mission)

    def _prebuild(self, mission: Mission, from_states: bool = False) -> None:
        """Start building the first planner while the vehicles climb (at the
        scenario's layout), or (``from_states``) where they are now."""
        members = mission.planned
        layout = mission.scenario.layout_m(len(mission.vehicles))
        positions = np.asarray(layout[: len(members)], dtype=np.float64)
        if from_states:
            states = self._bus.latest_states()
            for i, v in enumerate(members):
                if v in states:
                    positions[i] = states[v].message.position_m[:2]
        version = self._params_version
        self._slot.acquire(
            members, version, lambda: self._build_planner(mission, members, positions)
        )

    def _build_planner(
        self, mission: Mission, members: tuple[str, ...], positions_m: np.ndarray
    ) -> Planner:
        scenario = mission.scenario
        return build_planner(
            self._planner_factory,
            scenario.planner_config(mission.seed),
            members,
            scenario.cost(mission.params, len(members), positions_m),
        )

    def _publish(self, mission: Mission, out: TickOutput, now_s: float) -> TickReport:
        for vehicle_id in out.dropped:
            _log.error("planner produced a non-finite command for %s", vehicle_id)
        self.commands_clamped += out.clamped
        with self._lock:
            # a stop that came in while planning wins: no setpoint after LAND
            if self._mission is not mission or mission.phase != MissionPhase.RUNNING:
                return out.report
            self._tick += 1
            self._outbox.setpoints(mission, out)
        self._outbox.plan(mission, out, self._tick, self._period_s)
        self.recorder.sample(
            now_s,
            [*out.members, *out.scripted],
            np.vstack([out.positions_m, out.scripted_positions_m]),
            out.report.replan_ms,
            out.report.num_samples,
        )
        return out.report

    def _command(
        self,
        mission: Mission,
        vehicle_id: str,
        kind: CommandKind,
        height_m: float | None = None,
    ) -> None:
        command = self._numbered(vehicle_id, kind, height_m, mission.mission_id)
        self._commands.submit(command, retries=_retries(kind))

    def _numbered(
        self,
        vehicle_id: str,
        kind: CommandKind,
        height_m: float | None,
        mission_id: str,
    ) -> Command:
        return Command(
            seq=self._outbox.next_seq(),
            stamp_s=self._outbox.wall_clock_s(),
            vehicle_id=vehicle_id,
            kind=kind,
            height_m=height_m,
            mission_id=mission_id,
        )

    def _broadcast(self, mission: Mission, now_s: float) -> None:
        self._outbox.broadcast(mission)
        self._last_broadcast_s = now_s

    def _open_track(self, mission: Mission) -> None:
        if self._recording.open(mission):
            self._outbox.sink = self._record_sent

    def _end(self, mission: Mission) -> None:
        """The mission is done or aborted: its summary, its recording closed."""
        self._last = mission
        self._mission = None
        self._slot.reset()
        summary = self._summary(mission)
        self.summaries[mission.mission_id] = summary
        track = self._recording.detach()
        self._outbox.sink = None
        if track is not None:
            # finishing the file waits for its writer: not on the planner's thread
            self._pool.submit(track.close, summary)

    def _summary(self, mission: Mission) -> dict[str, Any]:
        counters = self.loop_counters() if self.loop_counters else None
        return mission_summary(
            mission,
            self.recorder.snapshot(),
            (
                counters.since(self._loop_at_start)
                if counters is not None and self._loop_at_start is not None
                else None
            ),
            {v: e.message for v, e in self._bus.latest_states().items()},
            self._bus.events(),
            commands_clamped=self.commands_clamped - self._clamped_at_start,
        )

    # -- listeners ------------------------------------------------------------

    def _note_phase(self, change: PhaseChange) -> None:
        self.journal.append("phase", phase_data(change))
        self._recording.phase(change)

    def _on_event(self, event: Event) -> None:
        """An agent's event (Zenoh's thread): journal and recording."""
        self.journal.append("vehicle_event", event_data(event))
        self._recording.event(event)

    def _on_command_outcome(self, outcome: Outcome) -> None:
        self.journal.append("command", command_data(outcome))
