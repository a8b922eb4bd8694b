"""Mission control's threads: no lock across a replan, planners rebuilt off the
tick with the warm start kept, agents' events and command results journaled."""

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import MissionControl
from groundstation.mission.planning import InlineExecutor, PlannerSlot
from groundstation.protocol import (
    Event,
    EventKind,
    Failsafe,
    MissionPhase,
    Setpoint,
)
from tests.unit.mission.conftest import make_control, tiny_planner
from tests.unit.mission.fakes import FakeBus

PERIOD_S = 1.0 / 15.0


def fly_to_running(control: MissionControl, clock: ManualClock) -> None:
    for _ in range(50):
        clock.advance(PERIOD_S)
        control.tick(clock.now_s())
        mission = control.current()
        if mission is not None and mission.phase == MissionPhase.RUNNING:
            return
        time.sleep(0.01)
    raise AssertionError("the mission never ran")


class BlockingPlanner:
    """Wraps a planner; its plan waits for ``release`` (a slow replan)."""

    def __init__(self, inner, entered: threading.Event, release: threading.Event):
        self._inner = inner
        self._entered = entered
        self._release = release
        self.config = inner.config

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def plan(self, *args, **kwargs):
        self._entered.set()
        assert self._release.wait(5.0)
        return self._inner.plan(*args, **kwargs)


def test_requests_do_not_wait_for_a_replan_and_a_stop_wins_over_it():
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02"], clock)
    entered, release = threading.Event(), threading.Event()
    control = make_control(
        bus,
        planner_factory=lambda c, m, cost: BlockingPlanner(
            tiny_planner(c, m, cost), entered, release
        ),
    )
    try:
        control.start("holding", {}, None, clock.now_s())
        release.set()  # let take-off's ticks through
        fly_to_running(control, clock)
        release.clear()
        entered.clear()
        before = len(bus.keys_published("swarm/v1/vehicle/"))
        ticker = threading.Thread(target=control.tick, args=(clock.now_s(),))
        ticker.start()
        assert entered.wait(5.0), "the tick is planning"
        started = time.perf_counter()
        assert control.current() is not None
        control.stop(clock.now_s(), "operator")
        waited_s = time.perf_counter() - started
        release.set()
        ticker.join(5.0)
        assert waited_s < 0.5, "current() and stop() waited for the replan"
        after = [
            m
            for m in bus.keys_published("swarm/v1/vehicle/")[before:]
            if isinstance(m, Setpoint)
        ]
        assert after == [], "no setpoint after the stop's LAND"
        assert control.current().phase == MissionPhase.LANDING
    finally:
        release.set()
        control.close()


def test_a_new_vehicle_set_is_planned_by_a_planner_built_off_the_tick():
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02", "uav-03"], clock)
    builds: list[int] = []
    gate = threading.Event()

    def slow_factory(config, m, cost):
        builds.append(m)
        if m == 2:
            assert gate.wait(5.0)
        return tiny_planner(config, m, cost)

    # a real build thread: the tick must go on with the old planner meanwhile
    control = make_control(bus, planner_factory=slow_factory, planner_executor=None)
    try:
        control.start("holding", {}, None, clock.now_s())
        fly_to_running(control, clock)
        for _ in range(50):
            report = control.tick(clock.now_s())
            if report is not None:
                break
            time.sleep(0.02)
        assert report is not None
        assert report.vehicles == 3
        u_before = control._slot.active.planner.importance_control
        bus.alive.remove("uav-03")
        before = len(bus.published)
        started = time.perf_counter()
        report = control.tick(clock.now_s())
        assert time.perf_counter() - started < 1.0, "the tick did not wait"
        # until the 2-vehicle planner is ready: the 3-row one, uav-03 stood in
        assert report is not None
        assert report.vehicles == 3
        setpoints = {
            m.vehicle_id for _, m in bus.published[before:] if isinstance(m, Setpoint)
        }
        assert "uav-03" not in setpoints
        gate.set()
        for _ in range(100):
            time.sleep(0.02)
            report = control.tick(clock.now_s())
            if report is not None and report.vehicles == 2:
                break
        assert report is not None
        assert report.vehicles == 2
        assert control._slot.active.members == ("uav-01", "uav-02")
        assert builds.count(2) == 1, "one rebuild for the new set"
        assert u_before.shape[1] == 3
    finally:
        gate.set()
        control.close()


def test_the_warm_start_of_staying_vehicles_is_carried_over():
    from groundstation.mission.planning import carry_warm_start
    from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig

    config = PlannerConfig(num_samples=64, horizon_steps=5)
    old = PathIntegralPlanner(config, 3)
    u = np.arange(5 * 3 * 2, dtype=float).reshape(5, 3, 2)
    old.set_importance_control(u)
    new = PathIntegralPlanner(config, 2)
    kept = carry_warm_start(old, ("a", "b", "c"), new, ("c", "a"))
    assert kept == 2
    np.testing.assert_array_equal(new.importance_control[:, 0], u[:, 2])
    np.testing.assert_array_equal(new.importance_control[:, 1], u[:, 0])
    other = PathIntegralPlanner(config, 1)
    assert carry_warm_start(old, ("a", "b", "c"), other, ("z",)) == 0


def test_a_failed_build_keeps_the_planner_it_has():
    slot = PlannerSlot(InlineExecutor())
    planner = tiny_planner_for(2)
    assert slot.acquire(("a", "b"), 1, lambda: planner).planner is planner

    def broken():
        raise RuntimeError("no memory")

    assert slot.acquire(("a",), 1, broken).planner is planner


def tiny_planner_for(m: int):
    from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig

    return PathIntegralPlanner(PlannerConfig(num_samples=64, horizon_steps=5), m)


def test_agents_events_and_command_results_reach_the_journal(mission_setup):
    clock, bus, control = mission_setup
    control.start("holding", {}, None, clock.now_s())
    bus.emit(
        Event(
            seq=1,
            stamp_s=time.time(),
            vehicle_id="uav-02",
            kind=EventKind.FAILSAFE_ENTERED,
            failsafe=Failsafe.LINK_LOST,
        )
    )
    fly_to_running(control, clock)
    kinds = [e.kind for e in control.journal.entries()]
    assert kinds[0] == "phase"
    events = control.journal.entries("vehicle_event")
    assert events[0].data["failsafe"] == "link_lost"
    commands = control.journal.entries("command")
    assert {c.data["vehicle_id"] for c in commands} == {"uav-01", "uav-02", "uav-03"}
    assert all(c.data["kind"] == "takeoff" and c.data["accepted"] for c in commands)
    phases = [e.data["phase"] for e in control.journal.entries("phase")]
    assert phases == ["preflight", "takeoff", "running"]


class FlakyBus(FakeBus):
    """Drops the first ``lost`` queries to uav-01: no reply at all."""

    def __init__(self, *args, lost: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.lost = lost

    def send_command(self, command, timeout_s=2.0):
        if command.vehicle_id == "uav-01" and self.lost > 0:
            self.lost -= 1
            self.commands.append(command)
            raise RuntimeError("no reply")
        return super().send_command(command, timeout_s)


@pytest.mark.parametrize(("lost", "landed"), [(2, True), (3, False)])
def test_a_lost_land_is_sent_again(lost, landed):
    clock = ManualClock(100.0)
    bus = FlakyBus(["uav-01"], clock, lost=0)
    control = make_control(bus, command_executor=InlineExecutor())
    try:
        control.start("holding", {}, None, clock.now_s())
        fly_to_running(control, clock)
        bus.lost = lost
        control.stop(clock.now_s(), "operator")
        for _ in range(5):
            control.tick(clock.now_s())
        lands = [c for c in bus.commands if c.kind == "land"]
        assert len(lands) == min(lost + 1, 3)
        assert (bus.modes["uav-01"] == "landed") is landed
        outcome = control.journal.entries("command")[-1].data
        assert outcome["accepted"] is landed
        assert outcome["attempts"] == min(lost + 1, 3)
    finally:
        control.close()


def test_recorded_states_and_setpoints_are_thinned_to_the_budget(monkeypatch):
    from groundstation.mission import track as track_module

    now = [0.0]
    monkeypatch.setattr(track_module.time, "monotonic", lambda: now[0])
    clock = ManualClock(100.0)
    bus = FakeBus(["uav-01", "uav-02"], clock)
    recorded: list[str] = []
    track = SimpleNamespace(
        message=lambda key, m: recorded.append(key),
        phase=lambda change: None,
        close=lambda summary: None,
    )
    archive = SimpleNamespace(open=lambda mission, keys: track)
    # 2 vehicles: 10 Hz each
    control = make_control(bus, record_budget_per_s=20.0, archive=archive)
    try:
        control.start("holding", {}, ["uav-01", "uav-02"], clock.now_s())
        state = bus.latest_states()["uav-01"].message
        for step in range(50):  # 50 Hz for one second
            now[0] = step * 0.02
            control.record_state("k/uav-01/state", state)
    finally:
        control.close()
    assert recorded.count("k/uav-01/state") == 10
