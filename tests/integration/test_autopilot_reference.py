"""The agent against the real autopilot, and the same checks against our imitation.

Each test flies one vehicle twice over: on ``simulator sitl`` (the imitation) and
on ArduPilot's own Copter SITL binary (``PI_SWARM_ARDUCOPTER``; without it that
half skips as a missing optional piece). Both autopilots get the same parameters
(``autopilots.py``: the GCS failsafe lands, watching the agent's system id 245;
``GUID_OPTIONS 8`` for the attitude interface) and the agent is started as the
other agent tests start it. What is checked is what the vehicle does, read from
the agent's states and from the autopilot itself (a pymavlink watcher on a port
of its own, system id 250). The durations that bounds are asserted on are
printed (``pytest -s``).
"""

import contextlib
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from groundstation.protocol import CommandKind, Failsafe, FlightMode, Keys
from tests.conftest import Processes, free_port, wait_for
from tests.integration.autopilots import (
    KINDS,
    READY_TIMEOUT_S,
    Autopilot,
    AutopilotWatcher,
    start_autopilots,
)
from tests.integration.mavlink_rig import (
    Planner,
    TcpProxy,
    Watcher,
    command,
    open_router,
    wait_mode,
)

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(300)]

kinds = pytest.mark.parametrize("kind", KINDS, ids=KINDS)

VEHICLE = "uav-01"
KEYS = Keys()
HEIGHT_M = 3.0
VELOCITY_MPS = (0.8, 0.0)
VELOCITY_TOL_MPS = 0.4
HEIGHT_TOL_M = 0.7
COPTER_LAND = 9
"""ArduCopter's LAND mode number (HEARTBEAT.custom_mode)."""
FS_GCS_TIMEOUT_S = 5.0
"""ArduCopter's default GCS failsafe timeout, the imitation's too."""
AGENT_LINK_TIMEOUT_S = 3.0
"""The agent's autopilot heartbeat silence that counts as a lost link."""

TAKEOFF_S = 30.0
"""TAKEOFF to 3 m, from the command to the agent's HOVER."""
TRACK_S = 25.0
"""From the first setpoint to tracking within the tolerances."""
LAND_S = 30.0
"""LAND from 3 m (0.5 m/s below 10 m) to disarmed, with the land detector; a
failsafe's LAND waits 4 s before it descends on ArduCopter (measured: 9-10 s for
the operator's LAND, 12-14 s for the failsafe's; the imitation 6-11 s)."""
FAILSAFE_LAND_S = FS_GCS_TIMEOUT_S + 4.0
"""The agent's last heartbeat to the autopilot's LAND: the failsafe's timeout,
the heartbeat period, and the watcher's view of the mode (heartbeats at 1 Hz)."""


def _say(kind: str, what: str, seconds: float) -> None:
    print(f"[{kind}] {what}: {seconds:.1f} s")


@dataclass
class Flight:
    kind: str
    autopilot: Autopilot
    agent: Any
    fcu: AutopilotWatcher
    """The autopilot's own view of the vehicle."""
    proxy: TcpProxy | None


class Rig:
    """A router, the agent's states, the autopilot's own view; see the module."""

    def __init__(self, processes: Processes) -> None:
        self.processes = processes
        self.locator = f"tcp/127.0.0.1:{free_port()}"
        self.router = open_router(self.locator)
        self.watcher = Watcher(self.router, KEYS, VEHICLE)
        self.closers: list[Any] = []

    def close(self) -> None:
        for close in reversed(self.closers):
            with contextlib.suppress(Exception):
                close()
        self.router.close()

    def agent_log(self) -> str:
        return self.processes.log("agent")[-3000:]

    def fly_up(
        self,
        kind: str,
        params: dict[str, float] | None = None,
        agent_args: tuple[str, ...] = (),
        proxy: bool = False,
        fcu_heartbeat_hz: float | None = None,
    ) -> Flight:
        """Start the autopilot and the agent, wait until it can fly, take off to
        ``HEIGHT_M`` and hover."""
        autopilot = start_autopilots(kind, self.processes, 1, params)[0]
        endpoint = autopilot.endpoint
        relay = None
        if proxy:
            relay = TcpProxy(autopilot.port)
            self.closers.append(relay.close)
            endpoint = f"tcp:127.0.0.1:{relay.port}"
        started_s = time.monotonic()
        agent = self.processes.start(
            "agent",
            "-m",
            "vehicle_agent",
            "--id",
            VEHICLE,
            "--backend",
            "mavlink",
            "--mavlink",
            endpoint,
            f"--origin={autopilot.home_text}",
            "--mode",
            "client",
            "--connect",
            self.locator,
            "--mavlink-wait-s",
            "30",
            *agent_args,
        )
        fcu = AutopilotWatcher(autopilot, heartbeat_hz=fcu_heartbeat_hz)
        self.closers.append(fcu.close)
        wait_for(
            lambda: (
                fcu.ready()
                and (s := self.watcher.latest()) is not None
                and s.position_valid
            ),
            READY_TIMEOUT_S,
            lambda: (
                f"the autopilot ready and the agent's position valid: autopilot "
                f"{fcu.describe()}; agent {self.watcher.latest()}"
            ),
        )
        _say(kind, "start to ready to arm", time.monotonic() - started_s)

        takeoff_s = time.monotonic()
        reply = command(self.router, KEYS, VEHICLE, CommandKind.TAKEOFF, HEIGHT_M)
        assert reply.accepted, reply.reason
        assert "ACCEPTED" in reply.reason  # the autopilot's own result code
        wait_mode(self.watcher, FlightMode.HOVER, TAKEOFF_S, since_s=takeoff_s)
        _say(kind, f"take-off to {HEIGHT_M:g} m", time.monotonic() - takeoff_s)
        state = self.watcher.latest()
        assert state is not None
        assert state.armed
        assert state.position_m[2] == pytest.approx(HEIGHT_M, abs=0.5)
        assert fcu.armed() is True
        height = fcu.height_m()
        assert height is not None
        assert height == pytest.approx(HEIGHT_M, abs=0.5)
        return Flight(kind, autopilot, agent, fcu, relay)


@pytest.fixture
def rig(processes: Processes) -> Iterator[Rig]:
    rig = Rig(processes)
    yield rig
    rig.close()


def _mean_velocity(watcher: Watcher, seconds: float) -> tuple[float, float]:
    states = watcher.states_since(time.monotonic() - seconds)
    assert states, "no states"
    return (
        sum(s.velocity_mps[0] for s in states) / len(states),
        sum(s.velocity_mps[1] for s in states) / len(states),
    )


def _tracking(watcher: Watcher) -> bool:
    """Tracking ``VELOCITY_MPS`` (the mean of the last 2 s, all of them in
    TRACKING) at ``HEIGHT_M``."""
    state = watcher.latest()
    if state is None or state.mode is not FlightMode.TRACKING:
        return False
    window = watcher.states_since(time.monotonic() - 2.0)
    if not window or any(s.mode is not FlightMode.TRACKING for s in window):
        return False
    mean = _mean_velocity(watcher, 2.0)
    return (
        all(
            abs(m - v) <= VELOCITY_TOL_MPS
            for m, v in zip(mean, VELOCITY_MPS, strict=True)
        )
        and abs(state.position_m[2] - HEIGHT_M) <= HEIGHT_TOL_M
        and state.setpoints_received > 15
    )


def _track_then_land(rig: Rig, flight: Flight) -> None:
    """Planner setpoints at ``VELOCITY_MPS``: tracked; then LAND: disarmed."""
    kind, watcher = flight.kind, rig.watcher
    planner = Planner(rig.router, KEYS, VEHICLE, VELOCITY_MPS, HEIGHT_M)
    rig.closers.append(planner.stop)
    track_s = time.monotonic()
    planner.start()
    wait_mode(watcher, FlightMode.TRACKING, 3.0, since_s=track_s)
    wait_for(
        lambda: _tracking(watcher),
        TRACK_S,
        lambda: (
            f"{VELOCITY_MPS} m/s at {HEIGHT_M:g} m tracked: mean velocity "
            f"{_mean_velocity(watcher, 2.0)}, state {watcher.latest()}; autopilot "
            f"{flight.fcu.describe()}; agent log {rig.agent_log()}"
        ),
    )
    _say(kind, "setpoints to tracking", time.monotonic() - track_s)
    state = watcher.latest()
    assert state is not None
    assert _mean_velocity(watcher, 2.0) == pytest.approx(
        VELOCITY_MPS, abs=VELOCITY_TOL_MPS
    )
    assert state.position_m[2] == pytest.approx(HEIGHT_M, abs=HEIGHT_TOL_M)

    land_s = time.monotonic()
    reply = command(rig.router, KEYS, VEHICLE, CommandKind.LAND)
    assert reply.accepted, reply.reason
    wait_mode(watcher, FlightMode.LANDED, LAND_S, since_s=land_s)
    wait_for(
        lambda: flight.fcu.armed() is False,
        5.0,
        lambda: f"the autopilot disarmed: {flight.fcu.describe()}",
    )
    _say(kind, f"LAND from {HEIGHT_M:g} m to disarmed", time.monotonic() - land_s)
    planner.stop()
    state = watcher.latest()
    assert state is not None
    assert not state.armed
    assert flight.fcu.first_mode_after(COPTER_LAND, land_s) is not None
    assert flight.agent.poll() is None


@kinds
def test_velocity_targets_track_and_land(kind: str, rig: Rig) -> None:
    flight = rig.fly_up(kind)
    _track_then_land(rig, flight)


@kinds
def test_attitude_targets_track_and_land(kind: str, rig: Rig) -> None:
    # GUID_OPTIONS 8: SET_ATTITUDE_TARGET's thrust is thrust (the agent checks it)
    flight = rig.fly_up(
        kind,
        params={"GUID_OPTIONS": 8},
        agent_args=("--mavlink-control", "attitude"),
    )
    _track_then_land(rig, flight)


def _lands_by_itself(flight: Flight, since_s: float, land_by_s: float) -> None:
    """The autopilot enters LAND by ``since_s + land_by_s`` (not before its GCS
    failsafe's timeout) and ends on the ground, disarmed."""
    kind, fcu = flight.kind, flight.fcu
    wait_for(
        lambda: fcu.first_mode_after(COPTER_LAND, since_s) is not None,
        land_by_s,
        lambda: f"the autopilot's GCS failsafe (LAND): {fcu.describe()}",
    )
    entered = fcu.first_mode_after(COPTER_LAND, since_s)
    assert entered is not None
    _say(kind, "to the autopilot's LAND", entered - since_s)
    wait_for(
        lambda: fcu.down_after(entered) is not None,
        LAND_S,
        lambda: f"the autopilot on the ground: {fcu.describe()}",
    )
    down = fcu.down_after(entered)
    assert down is not None
    _say(kind, f"LAND from {HEIGHT_M:g} m to on the ground", down - entered)
    wait_for(
        lambda: fcu.armed() is False,
        5.0,
        lambda: f"the autopilot disarmed: {fcu.describe()}",
    )
    _say(kind, "to disarmed", time.monotonic() - since_s)
    print(f"[{kind}] autopilot said: {fcu.texts_since(since_s)}")


@kinds
def test_agent_killed_in_flight_the_gcs_failsafe_lands(
    kind: str, rig: Rig, processes: Processes
) -> None:
    # The watcher beats as a ground station of its own (system 250), as an
    # operator's Mission Planner would: it must not keep the failsafe quiet.
    flight = rig.fly_up(kind, fcu_heartbeat_hz=1.0)
    processes.kill(flight.agent)
    killed_s = time.monotonic()
    _lands_by_itself(flight, killed_s, FAILSAFE_LAND_S)
    entered = flight.fcu.first_mode_after(COPTER_LAND, killed_s)
    assert entered is not None
    # the agent's last heartbeat left at most 1 s before the kill
    assert entered - killed_s >= FS_GCS_TIMEOUT_S - 1.5


@kinds
def test_one_way_link_loss_lands(kind: str, rig: Rig) -> None:
    # The agent stops hearing the autopilot, which still hears the agent: the
    # agent, unhealthy, must stop its heartbeat so that the GCS failsafe fires.
    flight = rig.fly_up(kind, proxy=True)
    assert flight.proxy is not None
    flight.proxy.drop_replies()
    cut_s = time.monotonic()
    wait_for(
        lambda: Failsafe.AUTOPILOT_LINK_LOST in rig.watcher.failsafes_entered(cut_s),
        AGENT_LINK_TIMEOUT_S + 5.0,
        "the agent reporting the autopilot link lost",
    )
    _say(kind, "to the agent's autopilot_link_lost", time.monotonic() - cut_s)
    _lands_by_itself(flight, cut_s, AGENT_LINK_TIMEOUT_S + FAILSAFE_LAND_S)
    assert flight.agent.poll() is None
