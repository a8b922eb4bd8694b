"""The agent's MAVLink backend against the real ``simulator sitl`` over TCP.

Each test starts ``python -m simulator.sitl`` (free ports, its GCS failsafe
watching the agent's system id 245) and ``python -m vehicle_agent --backend
mavlink`` as child processes, with a Zenoh router in the test playing the network;
the test plays mission control (command queries) and the planner (a liveliness
token and 15 Hz setpoints). What is checked is what the vehicle does, read back
from the agent's states and events and from the SITL's own log.
"""

import signal
import time

import pytest

from groundstation.protocol import CommandKind, Failsafe, FlightMode, Keys
from tests.conftest import Processes, free_port, wait_for
from tests.integration.mavlink_rig import (
    CMAC,
    Planner,
    TcpProxy,
    Watcher,
    command,
    open_router,
    wait_mode,
)
from tests.integration.test_sitl import start_sitl

pytestmark = [pytest.mark.integration, pytest.mark.slow]

VEHICLE = "uav-01"
KEYS = Keys()
RECONNECT_S = 1.0
"""The agent's pause between MAVLink connection attempts (``LinkConfig``) [s]."""


def _sitl(processes: Processes, *extra: str) -> int:
    return start_sitl(
        processes,
        1,
        "--gcs-sysid",
        "245",
        "--gps-fix",
        "0.5",
        "--ekf-settle",
        "0.5",
        *extra,
    )


def _agent(
    processes: Processes,
    name: str,
    mavlink_port: int,
    locator: str,
    *extra: str,
):
    return processes.start(
        name,
        "-m",
        "vehicle_agent",
        "--id",
        VEHICLE,
        "--backend",
        "mavlink",
        "--mavlink",
        f"tcp:127.0.0.1:{mavlink_port}",
        f"--origin={CMAC}",
        "--mode",
        "client",
        "--connect",
        locator,
        *extra,
    )


def _mean_velocity(watcher: Watcher, seconds: float) -> tuple[float, float]:
    """The mean horizontal velocity over the last ``seconds`` of states."""
    states = watcher.states_since(time.monotonic() - seconds)
    assert states, "no states"
    return (
        sum(s.velocity_mps[0] for s in states) / len(states),
        sum(s.velocity_mps[1] for s in states) / len(states),
    )


def _flying(
    watcher: Watcher,
    velocity_mps: tuple[float, float],
    velocity_tol_mps: float,
    height_m: float,
    height_tol_m: float,
    setpoints: int = 0,
) -> bool:
    """Tracking at ``velocity_mps`` (the mean of the last 2 s) and ``height_m``,
    with more than ``setpoints`` setpoints received: what the test asserts next."""
    state = watcher.latest()
    if state is None or state.mode is not FlightMode.TRACKING:
        return False
    if not watcher.states_since(time.monotonic() - 2.0):
        return False
    mean = _mean_velocity(watcher, 2.0)
    return (
        all(
            abs(m - v) <= velocity_tol_mps
            for m, v in zip(mean, velocity_mps, strict=True)
        )
        and abs(state.position_m[2] - height_m) <= height_tol_m
        and state.setpoints_received > setpoints
    )


def _ready(watcher: Watcher, processes: Processes, name: str = "agent") -> None:
    wait_for(
        lambda: (s := watcher.latest()) is not None and s.position_valid,
        30.0,
        f"a valid position from the agent ({processes.log(name)[-2000:]})",
    )


def _take_off(router, watcher: Watcher, height_m: float = 3.0) -> None:
    reply = command(router, KEYS, VEHICLE, CommandKind.TAKEOFF, height_m)
    assert reply.accepted, reply.reason
    assert "ACCEPTED" in reply.reason  # the autopilot's own result code
    wait_mode(watcher, FlightMode.HOVER, 20.0)
    state = watcher.latest()
    assert state is not None
    assert state.armed
    assert state.position_m[2] == pytest.approx(height_m, abs=0.5)


@pytest.fixture
def router_rig():
    locator = f"tcp/127.0.0.1:{free_port()}"
    router = open_router(locator)
    watcher = Watcher(router, KEYS, VEHICLE)
    yield router, watcher, locator
    router.close()


def test_take_off_track_link_cut_restart_replay_and_planner_loss(processes, router_rig):
    router, watcher, locator = router_rig
    # A GCS failsafe slower than the cut: the link's return finds it flying (the
    # audit refuses a 15 s GCS timeout: accepted here on purpose).
    port = _sitl(processes, "--gcs-timeout", "15")
    proxy = TcpProxy(port)
    accept = "--accept-autopilot-params"
    try:
        agent = _agent(processes, "agent", proxy.port, locator, accept)
        _ready(watcher, processes)
        _take_off(router, watcher)

        # Track a setpoint stream: GUIDED velocity targets fly it.
        planner = Planner(router, KEYS, VEHICLE, velocity_mps=(0.8, 0.0))
        planner.start()
        wait_mode(watcher, FlightMode.TRACKING, 3.0)
        wait_for(
            lambda: _flying(watcher, (0.8, 0.0), 0.3, 3.0, 0.4, 40),
            20.0,
            "the setpoint stream flown",
        )
        state = watcher.latest()
        assert state is not None
        assert state.mode is FlightMode.TRACKING
        assert _mean_velocity(watcher, 2.0) == pytest.approx((0.8, 0.0), abs=0.3)
        assert state.position_m[2] == pytest.approx(3.0, abs=0.4)
        assert state.setpoints_received > 40

        # The MAVLink link cut for 3 s: reported, then resumed without a disarm
        # or a second take-off.
        cut_s = time.monotonic()
        proxy.cut()
        wait_for(
            lambda: Failsafe.AUTOPILOT_LINK_LOST in watcher.failsafes_entered(cut_s),
            8.0,
            "the autopilot link reported lost",
        )
        # A window, not a condition: the link stays cut for one more of the
        # agent's reconnection attempts, refused like those before the report.
        time.sleep(RECONNECT_S)
        proxy.restore()
        wait_for(
            lambda: Failsafe.AUTOPILOT_LINK_LOST in watcher.failsafes_left(cut_s),
            15.0,
            "the autopilot link back",
        )
        wait_mode(watcher, FlightMode.TRACKING, 5.0, since_s=time.monotonic())
        after = watcher.states_since(cut_s)
        assert all(s.armed for s in after)
        assert all(s.mode is not FlightMode.TAKEOFF for s in after)

        # The agent killed and restarted mid-flight: it attaches, never disarms.
        processes.kill(agent)
        restart_s = time.monotonic()
        _agent(processes, "agent-2", proxy.port, locator, accept)
        wait_for(
            lambda: (
                watcher.mode_event_after(restart_s, "attached to a vehicle in flight")
                is not None
            ),
            20.0,
            "the restarted agent attaching in HOLD",
        )
        attached = watcher.mode_event_after(restart_s, "attached")
        assert attached is not None
        assert attached.mode is FlightMode.HOLD
        restarted = watcher.states_since(restart_s)
        assert restarted
        assert all(s.armed and s.position_m[2] > 2.0 for s in restarted)
        wait_mode(watcher, FlightMode.TRACKING, 5.0, since_s=restart_s)

        # A replayed stream (this mission's earlier setpoints) is refused...
        recorded = list(planner.sent)
        planner.stop()  # ...and the planner's token goes with it
        lost_s = time.monotonic()
        planner.replay(recorded[-90:])
        state = watcher.latest()
        assert state is not None
        assert state.setpoints_not_current >= 30
        # ...so the vehicle holds within the ttl and lands: planner lost.
        hold_s = wait_mode(watcher, FlightMode.HOLD, 3.0, since_s=lost_s)
        assert hold_s - lost_s <= 1.0
        wait_mode(watcher, FlightMode.LANDING, 10.0, since_s=lost_s)
        wait_mode(watcher, FlightMode.LANDED, 30.0, since_s=lost_s)
        assert not watcher.latest().armed
        assert watcher.failsafes_entered(lost_s) & {
            Failsafe.PLANNER_LOST,
            Failsafe.LINK_LOST,
        }
        sitl_log = processes.log("sitl")
        assert sitl_log.count("Arming motors") == 1  # one flight, no re-take-off
        assert sitl_log.count("Disarming motors") == 1  # only on the final touchdown
    finally:
        proxy.close()


def test_low_battery_returns_to_launch(processes, router_rig):
    router, watcher, locator = router_rig
    port = _sitl(processes, "--battery-initial", "0.5")
    agent = _agent(
        processes,
        "agent",
        port,
        locator,
        "--battery-takeoff-fraction",
        "0.499",
        "--battery-low-fraction",
        "0.497",
    )
    _ready(watcher, processes)
    _take_off(router, watcher, 2.5)
    planner = Planner(router, KEYS, VEHICLE, velocity_mps=(0.7, 0.3), height_m=2.5)
    planner.start()
    start_s = time.monotonic()
    returning_s = wait_mode(watcher, FlightMode.RETURNING, 60.0, since_s=start_s)
    assert Failsafe.BATTERY_LOW in watcher.failsafes_entered(start_s)
    wait_mode(watcher, FlightMode.LANDED, 60.0, since_s=returning_s)
    assert "Mode change to RTL" not in processes.log("sitl")  # RTL was accepted
    planner.stop()
    assert agent.poll() is None


def test_agent_death_in_flight_triggers_the_autopilot_gcs_failsafe(
    processes, router_rig
):
    router, watcher, locator = router_rig
    port = _sitl(processes, "--gcs-timeout", "2")
    agent = _agent(processes, "agent", port, locator)
    _ready(watcher, processes)
    _take_off(router, watcher, 2.5)
    processes.kill(agent)
    wait_for(
        lambda: "GCS Failsafe" in processes.log("sitl"),
        10.0,
        "the SITL's GCS failsafe",
    )
    # A new agent finds the vehicle landing (or landed) and follows it.
    restart_s = time.monotonic()
    _agent(processes, "agent-2", port, locator)
    wait_for(
        lambda: (
            watcher.first_mode_after(FlightMode.LANDING, restart_s) is not None
            or watcher.first_mode_after(FlightMode.LANDED, restart_s) is not None
        ),
        20.0,
        "the restarted agent following the autopilot's landing",
    )
    wait_mode(watcher, FlightMode.LANDED, 40.0, since_s=restart_s)


def test_attitude_interface_flies_the_agents_pid(processes, router_rig):
    router, watcher, locator = router_rig
    port = _sitl(processes, "--guid-options", "8")
    _agent(processes, "agent", port, locator, "--mavlink-control", "attitude")
    _ready(watcher, processes)
    _take_off(router, watcher, 3.0)
    planner = Planner(router, KEYS, VEHICLE, velocity_mps=(0.0, 0.8), height_m=3.5)
    planner.start()
    wait_mode(watcher, FlightMode.TRACKING, 3.0)
    wait_for(
        lambda: _flying(watcher, (0.0, 0.8), 0.35, 3.5, 0.5),
        20.0,
        "the setpoint stream flown by attitude",
    )
    state = watcher.latest()
    assert state is not None
    assert state.mode is FlightMode.TRACKING
    assert _mean_velocity(watcher, 2.0) == pytest.approx((0.0, 0.8), abs=0.35)
    assert state.position_m[2] == pytest.approx(3.5, abs=0.5)
    reply = command(router, KEYS, VEHICLE, CommandKind.KILL)
    assert reply.accepted, reply.reason
    assert "forced disarm: ACCEPTED" in reply.reason
    planner.stop()
    wait_for(lambda: not watcher.latest().armed, 3.0, "disarmed by the kill")


def test_attitude_interface_refuses_without_guid_options(processes, tmp_path):
    port = _sitl(processes)  # GUID_OPTIONS 0: thrust would be a climb rate
    locator = f"tcp/127.0.0.1:{free_port()}"
    agent = _agent(processes, "agent", port, locator, "--mavlink-control", "attitude")
    assert agent.wait(40) == 2
    log = processes.log("agent")
    assert "refusing to fly" in log
    assert "GUID_OPTIONS is 0" in log


def test_sigterm_lands_before_exit(processes, router_rig):
    router, watcher, locator = router_rig
    port = _sitl(processes)
    agent = _agent(processes, "agent", port, locator)
    _ready(watcher, processes)
    _take_off(router, watcher, 2.0)
    stop_s = time.monotonic()
    agent.send_signal(signal.SIGTERM)
    assert agent.wait(60) == 0, processes.log("agent")[-2000:]
    landed = watcher.first_mode_after(FlightMode.LANDED, stop_s)
    assert landed is not None, processes.log("agent")[-2000:]
    assert "Disarming motors" in processes.log("sitl")


def test_duplicate_vehicle_id_is_not_flown(processes, router_rig):
    router, watcher, locator = router_rig
    args = ["-m", "vehicle_agent", "--id", VEHICLE, "--backend", "sim"]
    args += ["--mode", "client", "--connect", locator]
    processes.start("first", *args)
    wait_for(lambda: watcher.latest() is not None, 40.0, "the first agent")
    processes.start("second", *args, "--start-enu", "5,0")
    wait_for(
        lambda: len({s.instance_id for _, s in list(watcher.states)[-50:]}) == 2,
        40.0,
        "both agents publishing",
    )
    wait_for(
        lambda: Failsafe.DUPLICATE_ID in watcher.failsafes_entered(),
        5.0,
        "the duplicate reported",
    )
    reply = command(router, KEYS, VEHICLE, CommandKind.TAKEOFF, 2.0)
    assert not reply.accepted
    assert "another agent claims this vehicle id" in reply.reason


def test_mavlink_cli_reports_an_unreachable_autopilot(processes):
    locator = f"tcp/127.0.0.1:{free_port()}"
    agent = processes.start(
        "agent",
        "-m",
        "vehicle_agent",
        "--backend",
        "mavlink",
        "--mavlink",
        f"tcp:127.0.0.1:{free_port()}",
        "--mavlink-wait-s",
        "1",
        "--connect",
        locator,
    )
    wait_for(
        lambda: "cannot reach the autopilot" in processes.log("agent"),
        20.0,
        "the unreachable autopilot reported",
    )
    assert agent.poll() is None  # it runs on, reconnecting
    agent.send_signal(signal.SIGTERM)
    assert agent.wait(20) == 0
