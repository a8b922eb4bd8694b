"""The whole system in one process on virtual time: the closed loop without Zenoh.

The real mission control (lifecycle, 15 Hz planning, latency compensation, speed
cut) drives the real vehicle agents (failsafes, velocity-height PID at 50 Hz),
which fly the simulator's Pelicans at 200 Hz, in whatever world is asked for. Only
the network is replaced, by an in-memory bus with the agents' 25 Hz state rate.
Time is virtual, so a 90 s flight of ten vehicles takes as long as its arithmetic,
and the result is a deterministic function of the seeds: this is how planner and
controller settings are compared on the real vehicles, and what ``groundstation
bench flight`` reports.
"""

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from groundstation import metrics
from groundstation.mission.control import MissionControl, PlannerFactory
from groundstation.mission.control import default_planner_factory as _default
from groundstation.mission.geofence import mission_geofence
from groundstation.mission.planning import InlineExecutor
from groundstation.mission.registry import VehicleRegistry
from groundstation.planner import kernels
from groundstation.planner.costs import COST_HOLDING, COST_QUADRATIC, CostParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.protocol import (
    Command,
    CommandReply,
    Event,
    FlightMode,
    Geofence,
    Keys,
    Message,
    MissionPhase,
    Setpoint,
    VehicleState,
    World,
)
from groundstation.protocol.inbox import Received
from groundstation.scenarios import get_scenario
from groundstation.sharding.planner import LocalShards, ShardedFactory, ShardedPlanner
from vehicle_agent.agent import VehicleAgent
from vehicle_agent.backends.sim import SimWorld
from vehicle_agent.control import PidGains
from vehicle_agent.safety import FailsafeLimits

AGENT_RATE_HZ = 50.0
PLANNER_RATE_HZ = 15.0


class _VirtualClock:
    """One virtual time read by both the agents' and mission control's clocks."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self._epoch_s = time.time()

    def monotonic_s(self) -> float:
        return self.now_s

    def wall_s(self) -> float:
        # Virtual too: mission control stamps its messages with it and the agents
        # refuse setpoints stamped far from their own wall clock; on the real one
        # a slow replan (a thousand vehicles) aged every setpoint by seconds.
        return self._epoch_s + self.now_s


class _Link:
    """An agent's in-memory link: setpoints in, states and events to the bus."""

    def __init__(self, vehicle_id: str, bus: "_Bus") -> None:
        self.vehicle_id = vehicle_id
        self.bus = bus
        self.latest: Received[Setpoint] | None = None

    def latest_setpoint(self) -> Received[Setpoint] | None:
        return self.latest

    def setpoint_decode_rejections(self) -> int:
        return 0

    def planner_lost_since_s(self) -> float | None:
        return None

    def mission_geofence(self) -> Geofence | None:
        return self.bus.geofence

    def other_instances(self) -> frozenset[str]:
        return frozenset()

    def publish_state(self, state: VehicleState) -> None:
        self.bus.states[self.vehicle_id] = Received(state, self.bus.clock.now_s)

    def publish_event(self, event: Event) -> None:
        self.bus.event_log.append(event)
        for listener in self.bus.listeners:
            listener(event)


class _Bus:
    """The MissionBus of mission control, wired straight to the agents."""

    def __init__(self, clock: _VirtualClock) -> None:
        self.keys = Keys()
        self.clock = clock
        self.registry = VehicleRegistry(clock=lambda: clock.now_s)
        self.agents: dict[str, VehicleAgent] = {}
        self.links: dict[str, _Link] = {}
        self.states: dict[str, Received[VehicleState]] = {}
        self.event_log: list[Event] = []
        self.listeners: list[Callable[[Event], None]] = []
        self.geofence: Geofence | None = None
        """The fence of the latest World mission control put."""

    def alive_vehicles(self) -> list[str]:
        return sorted(self.agents)

    def latest_states(self) -> dict[str, Received[VehicleState]]:
        return dict(self.states)

    def put(self, key: str, message: Message) -> None:
        if isinstance(message, World):
            self.geofence = message.geofence
        if isinstance(message, Setpoint):
            link = self.links.get(message.vehicle_id)
            if link is not None:
                link.latest = Received(message, self.clock.now_s)

    def send_command(self, command: Command, timeout_s: float = 2.0) -> CommandReply:
        return self.agents[command.vehicle_id].handle_command(command)

    def events(self) -> list[Event]:
        return list(self.event_log)

    def add_event_listener(self, listener: Callable[[Event], None]) -> None:
        self.listeners.append(listener)


@dataclass(frozen=True)
class FlightResult:
    num_vehicles: int
    seed: int
    realistic: bool
    running_s: float
    metrics: dict[str, float]
    replan_ms_p50: float
    tick_cpu_ms_p50: float
    """Median CPU time of a planned tick, all threads [ms]."""
    ess_median: float
    failsafe_events: int
    wall_s: float
    positions_m: np.ndarray = field(repr=False)
    """(T, M, 2) positions at each planner tick while running."""
    crashed: int = 0
    """Vehicles the simulator saw crash (a collision, an obstacle, the ground)."""
    shards: dict[str, Any] = field(default_factory=dict)
    """With planner shards: ``_shard_summary``."""

    def summary(self) -> dict[str, Any]:
        return {
            "num_vehicles": self.num_vehicles,
            "seed": self.seed,
            "realistic": self.realistic,
            "running_s": self.running_s,
            **self.metrics,
            "replan_ms_p50": self.replan_ms_p50,
            "tick_cpu_ms_p50": self.tick_cpu_ms_p50,
            "ess_median": self.ess_median,
            "failsafe_events": self.failsafe_events,
            "wall_s": self.wall_s,
            "crashed": self.crashed,
            **self.shards,
        }


def fly(
    num_vehicles: int = 10,
    duration_s: float = 90.0,
    seed: int = 0,
    realistic: bool = True,
    scenario: str = "holding",
    parameters: dict[str, float] | None = None,
    planner_factory: PlannerFactory = _default,
    window_s: float = 20.0,
    gains: PidGains | None = None,
    wind_speed_mps: float | None = None,
    shards: int = 0,
    planner_mode: Literal["exact", "swarm"] = "exact",
    num_samples: int | None = None,
) -> FlightResult:
    """Take off, run ``scenario`` for ``duration_s`` of virtual time, report.

    Args:
        num_vehicles: M, flown by M real agents over one simulated world.
        duration_s: seconds of running mission after every vehicle is at height.
        seed: seeds the simulated world (wind, sensors, process noise).
        realistic: the full simulated world, or the ideal model.
        window_s: the ring metrics' window at the end of the run [s].
        gains: the agents' PID gains (their defaults when None).
        wind_speed_mps: the realistic world's mean wind at 6 m [m/s]; None: the
            simulator's default.
        shards: 0: plan with ``planner_factory``; else this many planner shards
            in this process (``sharding.LocalShards``), each planning its part
            against the others' plans, in ``planner_mode`` with N = num_samples
            (None: the scenario's).
    """
    started = time.perf_counter()
    vclock = _VirtualClock()
    bus = _Bus(vclock)
    # the scenario's own start layout, as the demo flies it (cat and mouse: the
    # cats round the mouse at the origin; the holding pattern: takeoff_layout_m)
    layout = get_scenario(scenario).layout_m(num_vehicles)
    ids = [f"uav-{i + 1:02d}" for i in range(num_vehicles)]
    world = SimWorld(
        [(float(e), float(n)) for e, n in layout],
        seed=seed,
        vehicle_ids=ids,
        realistic=realistic,
        wind_speed_mps=wind_speed_mps,
    )
    # the agents' own fence: 100 m, or the mission's where it is larger (a ring
    # of d = M metres), as the demo sets it (demo.geofence_radius_m)
    flown = get_scenario(scenario)
    fence = mission_geofence(
        flown, flown.default_params(num_vehicles), flown.heights_m(num_vehicles)
    )
    limits = FailsafeLimits(geofence_radius_m=max(100.0, fence.radius_m))
    for i, vehicle_id in enumerate(ids):
        link = _Link(vehicle_id, bus)
        bus.links[vehicle_id] = link
        bus.agents[vehicle_id] = VehicleAgent(
            vehicle_id, world.backend(i), link, vclock, gains=gains, limits=limits
        )
    sharded: ShardedFactory | None = None
    if shards > 0:
        sharded = ShardedFactory(
            LocalShards([str(s) for s in range(shards)]),
            mission_id=lambda: _mission_id(control),
            clock_s=vclock.wall_s,
            mode=planner_mode,
            keep_history=True,
        )
        planner_factory = sharded
    if num_samples is not None:
        planner_factory = _with_samples(planner_factory, num_samples)
    control = MissionControl(
        bus,
        1.0 / PLANNER_RATE_HZ,
        planner_factory=planner_factory,
        command_executor=InlineExecutor(),
        planner_executor=InlineExecutor(),
        wall_clock_s=vclock.wall_s,
    )
    dt_s = 1.0 / AGENT_RATE_HZ
    next_plan_s = 0.0
    ess: list[float] = []
    tick_cpu_ms: list[float] = []
    """CPU time of each planned tick [ms]: mission control's and the planner's,
    every thread of the process (nothing else runs during a tick)."""
    try:
        for agent in bus.agents.values():
            agent.tick()
        world.advance(dt_s)
        control.start(scenario, parameters or {}, None, 0.0)
        step = 0
        running_since: float | None = None
        while True:
            vclock.now_s = step * dt_s
            for agent in bus.agents.values():
                agent.tick()
            # The planner ticks on its own 15 Hz grid, at the first agent tick
            # at or after each slot (as a 15 Hz loop beside a 50 Hz one would).
            if vclock.now_s >= next_plan_s - 1e-9:
                next_plan_s += 1.0 / PLANNER_RATE_HZ
                cpu_s = time.process_time()
                report = control.tick(vclock.now_s)
                if report is not None:
                    ess.append(report.ess)
                    tick_cpu_ms.append((time.process_time() - cpu_s) * 1e3)
            mission = control.current()
            if mission is None:
                raise RuntimeError("the mission ended early")
            if mission.phase == MissionPhase.LANDING:
                raise RuntimeError(f"the mission aborted: {mission.reason}")
            if mission.phase == MissionPhase.RUNNING and running_since is None:
                running_since = vclock.now_s
            if running_since is not None and vclock.now_s - running_since >= duration_s:
                cost = flown.cost(mission.params, len(mission.planned))
                break
            if vclock.now_s > duration_s + 120.0:
                raise RuntimeError("take-off never completed")
            world.advance(dt_s)
            step += 1
    finally:
        control.close()
    run = control.recorder.snapshot()
    window = run.times_s >= run.times_s[-1] - window_s
    ring = dict(metrics.ring_metrics(run.positions_m[window]))
    ring["min_separation_m"] = metrics.min_separation_m(run.positions_m)
    ring["state_cost_mean"] = _state_cost_mean(
        cost, run.times_s[window], run.positions_m[window]
    )
    failsafes = [e for e in bus.event_log if e.failsafe is not None]
    modes = {a.mode for a in bus.agents.values()}
    if modes - {FlightMode.TRACKING}:
        ring["not_tracking_at_end"] = float(
            sum(a.mode != FlightMode.TRACKING for a in bus.agents.values())
        )
    shard_summary = (
        _shard_summary(
            sharded, run.vehicles, run.positions_m, float(np.ptp(run.times_s))
        )
        if sharded is not None
        else {}
    )
    return FlightResult(
        num_vehicles=num_vehicles,
        seed=seed,
        realistic=realistic,
        running_s=float(run.times_s[-1] - run.times_s[0]),
        metrics=ring,
        replan_ms_p50=float(np.median(run.replan_ms)),
        tick_cpu_ms_p50=float(np.median(tick_cpu_ms)) if tick_cpu_ms else math.nan,
        ess_median=float(np.median(ess)) if ess else math.nan,
        failsafe_events=len(failsafes),
        wall_s=time.perf_counter() - started,
        positions_m=run.positions_m,
        crashed=world.crashed_count(),
        shards=shard_summary,
    )


def _state_cost_mean(
    cost: CostParams, times_s: np.ndarray, positions_m: np.ndarray
) -> float:
    """The mean over the window of the whole swarm's state cost r(x) (every pair,
    whatever planned it), velocities from the positions' differences; NaN for a
    cost the kernel's plain r(x) does not cover (only holding and quadratic)."""
    kind, params = cost.pack()
    if kind not in (COST_HOLDING, COST_QUADRATIC) or len(times_s) < 2:
        return math.nan
    velocities = np.diff(positions_m, axis=0) / np.diff(times_s)[:, None, None]
    values = [
        kernels.state_cost(
            kind, params, np.ascontiguousarray(p), np.ascontiguousarray(v)
        )
        for p, v in zip(positions_m[1:], velocities, strict=True)
    ]
    return float(np.mean(values))


def _mission_id(control: MissionControl) -> str:
    mission = control.current()
    return mission.mission_id if mission is not None else ""


def _with_samples(factory: PlannerFactory, num_samples: int) -> PlannerFactory:
    """The factory, with every planner's N set to num_samples."""

    def replaced(config: PlannerConfig) -> PlannerConfig:
        return dataclasses.replace(config, num_samples=num_samples)

    by_ids = getattr(factory, "by_vehicle_ids", None)
    if isinstance(factory, ShardedFactory) and by_ids is not None:
        return ShardedSamples(factory, replaced)
    return lambda config, m, cost: factory(replaced(config), m, cost)


class ShardedSamples:
    """A ShardedFactory with the planner settings changed (by vehicle ids too)."""

    def __init__(
        self, factory: ShardedFactory, change: Callable[[PlannerConfig], PlannerConfig]
    ) -> None:
        self._factory = factory
        self._change = change

    def by_vehicle_ids(
        self, config: PlannerConfig, vehicle_ids: Sequence[str], cost: CostParams
    ) -> ShardedPlanner | PathIntegralPlanner:
        return self._factory.by_vehicle_ids(self._change(config), vehicle_ids, cost)

    def __call__(
        self, config: PlannerConfig, num_vehicles: int, cost: CostParams
    ) -> ShardedPlanner | PathIntegralPlanner:
        return self._factory(self._change(config), num_vehicles, cost)


def _shard_summary(
    factory: ShardedFactory,
    vehicles: Sequence[str],
    positions_m: np.ndarray,
    running_s: float,
) -> dict[str, Any]:
    """Per-shard replan time and ESS, border separation and bytes per second."""
    history = factory.history
    of = factory.assignment.of
    shard_of = [of.get(v, "") for v in vehicles]
    border_min = metrics.min_separation_m(positions_m, shard_of)
    names = sorted({s for stats in history for s in stats.replan_ms})
    replan = {s: [h.replan_ms[s] for h in history if s in h.replan_ms] for s in names}
    ess = {s: [h.ess[s] for h in history if s in h.ess] for s in names}
    backend = factory.backend
    sent = getattr(backend, "bytes_sent", 0)
    cpu = getattr(backend, "cpu_ms", {})
    return {
        "shards": len(names),
        "shard_replan_ms_p50": {s: float(np.median(v)) for s, v in replan.items()},
        "shard_replan_ms_p50_max": max(
            (float(np.median(v)) for v in replan.values()), default=math.nan
        ),
        "shard_ess_median": {s: float(np.median(v)) for s, v in ess.items()},
        "border_min_separation_m": border_min,
        "ticks_with_missing_shard": sum(1 for h in history if h.missing),
        "wire_bytes_per_s": sent / running_s if running_s > 0 else math.nan,
        "shard_cpu_ms_p50": {s: float(np.median(v)) for s, v in cpu.items() if v},
    }
