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
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from groundstation.protocol import CommandKind, Failsafe, FlightMode, Keys
from tests.conftest import Processes, free_port, wait_for
from tests.integration.autopilots import (
    KINDS,
    MAV,
    READY_TIMEOUT_S,
    Autopilot,
    AutopilotWatcher,
    ForeignSystem,
    UnsignedInjector,
    centre_sticks,
    signing_key_file,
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
COPTER_GUIDED = 4
COPTER_LOITER = 5
COPTER_LAND = 9
"""ArduCopter's mode numbers (HEARTBEAT.custom_mode)."""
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
KILL_S = 1.0
"""KILL to the autopilot's heartbeat without the armed bit."""
FAST_HEARTBEAT_HZ = 10.0
"""The watcher's heartbeat rate where a bound is under a second."""
CLIMBING_M = 0.5
"""A take-off is under way above this height."""
PILOT_S = 3.0
"""A pilot's mode switch to the agent's ``pilot`` (the agent hears the autopilot's
mode from its heartbeat, at 1 Hz)."""
PILOT_HOLDS_S = 5.0
"""How long the pilot's mode is watched for a switch by the agent."""
PLANNER_LOST_S = 5.0
"""The agent's ``planner_lost_s`` (and ``link_lost_s``): planner gone to LAND."""
STALE_HOLD_S = 2.0
"""The planner's last setpoint to the agent's HOLD (its ``ttl_s``, 0.5 s, and
the state's rate)."""
FOREIGN_SYSTEM_ID = 77
POSITION_TOL_M = 2.0
"""The agent's position against the autopilot's own (GLOBAL_POSITION_INT)."""


def _say(kind: str, what: str, seconds: float, digits: int = 1) -> None:
    print(f"[{kind}] {what}: {seconds:.{digits}f} s")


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

    def fly_up(self, kind: str, **start: Any) -> Flight:
        """Start (``start``'s arguments), take off to ``HEIGHT_M`` and hover."""
        flight = self.start(kind, **start)
        self.take_off(flight)
        return flight

    def start(
        self,
        kind: str,
        params: dict[str, float] | None = None,
        agent_args: tuple[str, ...] = (),
        proxy: bool = False,
        fcu_heartbeat_hz: float | None = None,
        fcu_streams_hz: dict[int, float] | None = None,
        signing_key: bytes | None = None,
    ) -> Flight:
        """Start the autopilot and the agent, and wait until it can fly.

        With ``signing_key`` (the agent's own signing flags go in ``agent_args``)
        the agent is on SERIAL1, where ArduCopter checks signatures (SERIAL0, its
        "USB", takes anything), and the watcher, signing with the key, on SERIAL0.
        """
        autopilot = start_autopilots(
            kind, self.processes, 1, params, serials=signing_key is not None
        )[0]
        endpoint = autopilot.endpoint
        watch_port = None
        if signing_key is not None:
            endpoint = f"tcp:127.0.0.1:{autopilot.watch_port}"
            watch_port = autopilot.port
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
        fcu = AutopilotWatcher(
            autopilot,
            heartbeat_hz=fcu_heartbeat_hz,
            streams_hz=fcu_streams_hz,
            port=watch_port,
            signing_key=signing_key,
        )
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
        return Flight(kind, autopilot, agent, fcu, relay)

    def take_off(self, flight: Flight) -> None:
        """TAKEOFF to ``HEIGHT_M``, to the agent's HOVER there."""
        kind, fcu = flight.kind, flight.fcu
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
        # the autopilot's own word, from the watcher's slower streams (heartbeat
        # 1 Hz, GLOBAL_POSITION_INT 5 Hz): waited for, as it may lag the agent's

        def autopilot_agrees() -> bool:
            height = fcu.height_m()
            return (
                fcu.armed() is True
                and height is not None
                and abs(height - HEIGHT_M) <= 0.5
            )

        wait_for(autopilot_agrees, 3.0, "the autopilot armed at the take-off height")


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


def _track(rig: Rig, flight: Flight) -> Planner:
    """Planner setpoints at ``VELOCITY_MPS``, until tracked; the planner, still
    sending."""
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
    return planner


def _land(rig: Rig, flight: Flight) -> None:
    """The operator's LAND: the autopilot's LAND, the agent LANDED, disarmed."""
    land_s = time.monotonic()
    reply = command(rig.router, KEYS, VEHICLE, CommandKind.LAND)
    assert reply.accepted, reply.reason
    _landed(rig, flight, land_s)
    _say(
        flight.kind, f"LAND from {HEIGHT_M:g} m to disarmed", time.monotonic() - land_s
    )


def _landed(rig: Rig, flight: Flight, since_s: float) -> None:
    """Landed since ``since_s`` in the autopilot's LAND: the agent LANDED, the
    autopilot disarmed, the agent still running."""
    wait_mode(rig.watcher, FlightMode.LANDED, LAND_S, since_s=since_s)
    wait_for(
        lambda: flight.fcu.armed() is False,
        5.0,
        lambda: f"the autopilot disarmed: {flight.fcu.describe()}",
    )
    state = rig.watcher.latest()
    assert state is not None
    assert not state.armed
    assert flight.fcu.first_mode_after(COPTER_LAND, since_s) is not None
    assert flight.agent.poll() is None


def _track_then_land(rig: Rig, flight: Flight) -> None:
    """Planner setpoints at ``VELOCITY_MPS``: tracked; then LAND: disarmed."""
    planner = _track(rig, flight)
    _land(rig, flight)
    planner.stop()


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


@kinds
def test_kill_during_takeoff_disarms_at_once(kind: str, rig: Rig) -> None:
    # Heartbeats at 10 Hz on the watcher's link, so that a disarm is seen within
    # 0.1 s of the autopilot's own (the agent's link keeps its 1 Hz).
    flight = rig.start(
        kind, fcu_streams_hz={MAV.MAVLINK_MSG_ID_HEARTBEAT: FAST_HEARTBEAT_HZ}
    )
    fcu, watcher = flight.fcu, rig.watcher
    takeoff_s = time.monotonic()
    reply = command(rig.router, KEYS, VEHICLE, CommandKind.TAKEOFF, HEIGHT_M)
    assert reply.accepted, reply.reason
    wait_for(
        lambda: (
            watcher.mode() is FlightMode.TAKEOFF
            and (height := fcu.height_m()) is not None
            and height > CLIMBING_M
        ),
        TAKEOFF_S,
        lambda: f"climbing in TAKEOFF: {watcher.latest()}; {fcu.describe()}",
        interval_s=0.02,
    )
    height = fcu.height_m()
    assert height is not None
    _say(kind, f"take-off to climbing at {height:.1f} m", time.monotonic() - takeoff_s)
    period = fcu.heartbeat_period_s()
    assert period is not None
    _say(kind, "the watcher's heartbeat period", period, digits=2)

    kill_s = time.monotonic()
    reply = command(rig.router, KEYS, VEHICLE, CommandKind.KILL)
    replied_s = time.monotonic()
    assert reply.accepted, reply.reason
    _say(kind, "KILL to the reply", replied_s - kill_s, digits=2)
    wait_for(
        lambda: fcu.first_disarmed_after(kill_s) is not None,
        KILL_S + 5.0,
        lambda: f"the autopilot disarmed: {fcu.describe()}",
    )
    disarmed = fcu.first_disarmed_after(kill_s)
    assert disarmed is not None
    _say(
        kind, "KILL to the autopilot's disarmed heartbeat", disarmed - kill_s, digits=2
    )
    assert disarmed - kill_s <= KILL_S, fcu.texts_since(kill_s)
    wait_mode(watcher, FlightMode.DISARMED, 3.0, since_s=kill_s)
    state = watcher.latest()
    assert state is not None
    assert not state.armed
    assert flight.agent.poll() is None
    print(f"[{kind}] autopilot said: {fcu.texts_since(kill_s)}")


@kinds
def test_a_foreign_system_on_the_link_changes_nothing(kind: str, rig: Rig) -> None:
    """System 77 on the link claims to be a disarmed quadrotor in LAND, 50 m
    away, and acks commands to the agent: the agent, pinned to its autopilot,
    ignores it all.

    What reaches the agent (found 2026-12-25): ArduCopter routes what the
    foreign system sends on its SERIAL2 to the other ports (MAVLink routing,
    ``MAVLink_routing.cpp``): the heartbeat and LOCAL_POSITION_NED, which have no
    target, to every port (the watcher's SERIAL1 gets them too), and the acks,
    addressed to the agent, to the port it learnt the agent on. The agent logs
    the first (``ignoring HEARTBEAT from system 77 component 1: the link is
    pinned to system 1 component 1``), then every 1000th. The imitation routes
    between its clients by the same rules (``simulator.sitl.routing``), so on
    both the agent hears system 77 and ignores it.
    """
    flight = rig.fly_up(kind)
    fcu, watcher = flight.fcu, rig.watcher
    planner = _track(rig, flight)
    log_before = len(rig.processes.log("agent"))
    foreign = ForeignSystem(flight.autopilot, FOREIGN_SYSTEM_ID)
    rig.closers.append(foreign.close)
    foreign_s = time.monotonic()
    foreign.start()
    worst_m = 0.0
    while foreign.running():
        state, own = watcher.latest(), fcu.position_enu_m()
        assert state is not None
        assert own is not None
        worst_m = max(worst_m, math.dist(state.position_m, own))
        time.sleep(0.1)
    foreign.close()
    print(f"[{kind}] the foreign system sent {foreign.sent} messages")
    print(f"[{kind}] the agent's position against the autopilot's: {worst_m:.2f} m")
    print(f"[{kind}] routed to the watcher's port: {fcu.foreign}")
    states = watcher.states_since(foreign_s)
    assert states
    assert all(s.mode is FlightMode.TRACKING and s.armed for s in states), {
        (s.mode, s.armed) for s in states
    }
    beats = fcu.heartbeats_since(foreign_s)
    assert beats
    assert all(armed and mode == COPTER_GUIDED for _, armed, mode in beats), beats
    assert worst_m <= POSITION_TOL_M
    _land(rig, flight)
    planner.stop()
    said = rig.processes.log("agent")[log_before:]
    ignored = [line for line in said.splitlines() if "ignoring" in line]
    print(f"[{kind}] the agent said: {ignored}")
    heard = any(f"from system {FOREIGN_SYSTEM_ID} " in line for line in ignored)
    assert heard, f"the agent never heard system {FOREIGN_SYSTEM_ID}: {said[-2000:]}"


@kinds
def test_a_pilots_mode_switch_is_respected(kind: str, rig: Rig) -> None:
    # The watcher is the pilot's ground station (system 250); on ArduCopter the
    # pilot holds the sticks centred (LOITER on SITL's low throttle descends).
    flight = rig.fly_up(kind)
    fcu, watcher = flight.fcu, rig.watcher
    planner = _track(rig, flight)
    centre_sticks(flight.autopilot)
    switch_s = fcu.set_mode(COPTER_LOITER)
    pilot_at = wait_mode(watcher, FlightMode.PILOT, PILOT_S, since_s=switch_s)
    _say(kind, "LOITER to the agent's pilot", pilot_at - switch_s)
    # the agent may hear the new mode before the watcher's own thread has read
    # its ack and heartbeat: waited for, not assumed
    wait_for(
        lambda: fcu.ack(MAV.MAV_CMD_DO_SET_MODE, switch_s) is not None,
        PILOT_S,
        "the LOITER switch's ack",
    )
    assert fcu.ack(MAV.MAV_CMD_DO_SET_MODE, switch_s) == MAV.MAV_RESULT_ACCEPTED
    wait_for(
        lambda: fcu.first_mode_after(COPTER_LOITER, switch_s) is not None,
        PILOT_S,
        "a LOITER heartbeat",
    )
    loiter_at = fcu.first_mode_after(COPTER_LOITER, switch_s)
    assert loiter_at is not None

    planner.stop(token=False)  # no setpoints: the agent's failsafes would land
    stopped_s = time.monotonic()
    lowest_m = HEIGHT_M
    while time.monotonic() - stopped_s < PILOT_HOLDS_S:
        height = fcu.height_m()
        assert height is not None
        lowest_m = min(lowest_m, height)
        time.sleep(0.1)
    beats = fcu.heartbeats_since(loiter_at)
    assert len(beats) >= PILOT_HOLDS_S - 1
    assert all(armed and mode == COPTER_LOITER for _, armed, mode in beats), beats
    modes = {s.mode for s in watcher.states_since(pilot_at)}
    assert modes == {FlightMode.PILOT}, modes
    print(f"[{kind}] lowest in LOITER: {lowest_m:.1f} m")
    assert lowest_m >= HEIGHT_M - HEIGHT_TOL_M  # the pilot's LOITER held

    guided_s = fcu.set_mode(COPTER_GUIDED)
    hold_at = wait_mode(watcher, FlightMode.HOLD, PILOT_S, since_s=guided_s)
    _say(kind, "GUIDED to the agent's hold", hold_at - guided_s)
    wait_for(
        lambda: fcu.ack(MAV.MAV_CMD_DO_SET_MODE, guided_s) is not None,
        PILOT_S,
        "the GUIDED switch's ack",
    )
    assert fcu.ack(MAV.MAV_CMD_DO_SET_MODE, guided_s) == MAV.MAV_RESULT_ACCEPTED
    _land(rig, flight)


@kinds
def test_ground_station_killed_holds_then_lands(kind: str, rig: Rig) -> None:
    # The planner's setpoints and its liveliness token gone together, as when the
    # ground station dies: the agent holds, then lands 5 s later.
    flight = rig.fly_up(kind)
    watcher = rig.watcher
    planner = _track(rig, flight)
    planner.stop(token=True)
    gone_s = time.monotonic()
    hold_at = wait_mode(watcher, FlightMode.HOLD, STALE_HOLD_S, since_s=gone_s)
    _say(kind, "ground station gone to the agent's hold", hold_at - gone_s)
    landing_at = wait_mode(
        watcher, FlightMode.LANDING, PLANNER_LOST_S + 2.0, since_s=gone_s
    )
    _say(kind, "ground station gone to the agent's landing", landing_at - gone_s)
    landing = watcher.mode_event(FlightMode.LANDING, gone_s)
    entered = watcher.failsafes_entered(gone_s)
    print(f"[{kind}] landing because: {landing and landing.detail}; entered {entered}")
    assert landing_at - gone_s >= PLANNER_LOST_S - 0.5
    assert Failsafe.SETPOINT_STALE in entered
    # The last setpoint arrives before the token goes (Planner.stop): link_lost
    # (no fresh setpoint for 5 s) is due some 50 ms before planner_lost (no
    # planner for 5 s) and lands; landing, the agent no longer weighs
    # planner_lost (a failsafe of its flying modes), which is then never entered.
    assert entered & {Failsafe.PLANNER_LOST, Failsafe.LINK_LOST}
    _landed(rig, flight, gone_s)
    _say(kind, "ground station gone to disarmed", time.monotonic() - gone_s)


INJECT_S = 3.0
"""How long the unsigned injection is watched on the ground."""


@kinds
def test_signed_link_flies_and_an_unsigned_injection_is_ignored(
    kind: str, rig: Rig, processes: Processes, tmp_path: Path
) -> None:
    """The agent installs its key (SETUP_SIGNING) and flies on the signed link
    (SERIAL1); an intruder on SERIAL2 sends, unsigned and as the agent's own
    system 245, a forced ARM, LOITER and heartbeats: the autopilot stays
    disarmed in its mode on the ground, in GUIDED in the air, and, the agent
    killed, its GCS failsafe lands the vehicle despite the 245 heartbeats."""
    key_path = tmp_path / "signing.key"
    key = signing_key_file(key_path)
    flight = rig.start(
        kind,
        agent_args=(
            "--mavlink-signing-key",
            str(key_path),
            "--mavlink-install-signing-key",
        ),
        signing_key=key,
        fcu_heartbeat_hz=1.0,
    )
    fcu = flight.fcu
    wait_for(
        lambda: "signs with the agent's key" in processes.log("agent"),
        5.0,
        lambda: f"the key installed: {rig.agent_log()}",
    )
    before = fcu.heartbeats_since(0.0)
    assert before
    mode_before = before[-1][2]
    injector = UnsignedInjector(flight.autopilot, mode=COPTER_LOITER)
    rig.closers.append(injector.close)
    injected_s = time.monotonic()
    injector.start()
    time.sleep(INJECT_S)
    beats = fcu.heartbeats_since(injected_s)
    print(f"[{kind}] on the ground, injected {injector.sent}: heartbeats {beats}")
    assert len(beats) >= INJECT_S - 1
    assert all(not armed and mode == mode_before for _, armed, mode in beats), beats
    assert injector.acks == [], injector.acks  # not even an answer

    rig.take_off(flight)  # the agent's signed commands are taken
    flying_s = time.monotonic()
    time.sleep(INJECT_S)
    beats = fcu.heartbeats_since(flying_s)
    assert all(armed and mode == COPTER_GUIDED for _, armed, mode in beats), beats

    processes.kill(flight.agent)
    killed_s = time.monotonic()
    _lands_by_itself(flight, killed_s, FAILSAFE_LAND_S)
    entered = fcu.first_mode_after(COPTER_LAND, killed_s)
    assert entered is not None
    assert entered - killed_s >= FS_GCS_TIMEOUT_S - 1.5
    time.sleep(2.0)  # the forced ARMs go on after the disarm
    assert fcu.armed() is False
    assert all(mode != COPTER_LOITER for _, _, mode in fcu.heartbeats_since(0.0))
    print(f"[{kind}] injected {injector.sent} unsigned messages, acks {injector.acks}")
    said = [
        line for line in processes.log("agent").splitlines() if "sign" in line.lower()
    ]
    print(f"[{kind}] the agent said: {said}")


@kinds
def test_without_signing_the_same_injection_arms_and_switches_the_mode(
    kind: str, processes: Processes
) -> None:
    """The control of the test above: with no key, the same unsigned intruder on
    SERIAL2 is obeyed (its forced ARM and its LOITER), so it is the signing that
    makes the autopilot ignore it there."""
    autopilot = start_autopilots(kind, processes, 1, serials=True)[0]
    fcu = AutopilotWatcher(autopilot, port=autopilot.port)  # SERIAL0
    injector = None
    try:
        wait_for(fcu.ready, READY_TIMEOUT_S, lambda: f"ready: {fcu.describe()}")
        injector = UnsignedInjector(autopilot, mode=COPTER_LOITER)
        injected_s = time.monotonic()
        injector.start()
        wait_for(
            lambda: any(
                armed and mode == COPTER_LOITER
                for _, armed, mode in fcu.heartbeats_since(injected_s)
            ),
            INJECT_S + 2.0,
            lambda: f"armed in LOITER by the intruder: {fcu.describe()}",
        )
        _say(
            kind, "unsigned injection to armed in LOITER", time.monotonic() - injected_s
        )
        assert (MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_RESULT_ACCEPTED) in (
            injector.acks
        )
    finally:
        if injector is not None:
            injector.close()
        fcu.close()
