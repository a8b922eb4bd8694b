"""run_replay into a real Zenoh router on loopback, watched by a subscriber."""

import io
import threading
import time

import msgspec
import pytest
import zenoh

from groundstation.protocol import MissionPhase, VehicleState, decode
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.recording.replay import run_replay
from tests.unit.recording.samples import open_recording, state

pytestmark = pytest.mark.integration

T0_NS = 1_700_000_000_000_000_000
STATES = 41  # 2 s at 20 Hz


def session(locator: str) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", f'["{locator}"]')
    return zenoh.open(conf)


@pytest.fixture
def recorded(tmp_path):
    """2 s of uav-01's states at 20 Hz, plus a phase record that is not replayed."""
    recording = open_recording(tmp_path)
    recording.record_phase(
        MissionPhase.RUNNING, MissionPhase.TAKEOFF, stamp_s=T0_NS / 1e9
    )
    for i in range(STATES):
        log_time_ns = T0_NS + i * 50_000_000
        recording.record(
            "vehicle/uav-01/state", state("uav-01", i, log_time_ns / 1e9), log_time_ns
        )
    recording.close()
    return recording.path


def test_replay_reproduces_the_states_in_order_at_the_speed(router_locator, recorded):
    watcher = session(router_locator)
    received: list[tuple[float, str, bytes]] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            received.append(
                (time.monotonic(), str(sample.key_expr), sample.payload.to_bytes())
            )

    subscriber = watcher.declare_subscriber("replay/v1/**", on_sample)
    out = io.StringIO()
    try:
        started = time.time()
        status = run_replay(
            recorded,
            ZenohEndpoints(connect=(router_locator,)),
            namespace="replay",
            speed=4.0,
            out=out,
        )
        assert status == 0, out.getvalue()
        deadline = time.monotonic() + 5
        while len(received) < STATES and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        subscriber.undeclare()
        watcher.close()
    with lock:
        got = list(received)
    assert {key for _, key, _ in got} == {"replay/v1/vehicle/uav-01/state"}
    states = [decode(payload, VehicleState) for _, _, payload in got]
    assert [s.seq for s in states] == list(range(STATES))
    # the recorded states themselves, only their stamps moved
    unstamped = [msgspec.structs.replace(s, stamp_s=0.0) for s in states]
    assert unstamped == [state("uav-01", i, 0.0) for i in range(STATES)]
    span_s = got[-1][0] - got[0][0]
    assert 0.35 < span_s < 1.2  # 2 s recorded, at 4x
    stamps = [s.stamp_s for s in states]
    assert stamps == sorted(stamps)
    assert abs(stamps[0] - started) < 3.0  # moved to now, not 2023
    assert stamps[-1] - stamps[0] == pytest.approx(0.5, abs=0.01)
    assert "done, 41 messages put" in out.getvalue()


def test_replay_refuses_a_namespace_with_live_agents(router_locator, recorded):
    agent = session(router_locator)
    token = agent.liveliness().declare_token("swarm/v1/vehicle/uav-07/alive")
    watcher = session(router_locator)
    received: list[str] = []
    subscriber = watcher.declare_subscriber(
        "swarm/v1/**", lambda s: received.append(str(s.key_expr))
    )
    out = io.StringIO()
    try:
        time.sleep(0.3)  # the token reaches the router
        status = run_replay(
            recorded, ZenohEndpoints(connect=(router_locator,)), speed=100.0, out=out
        )
        time.sleep(0.3)
    finally:
        subscriber.undeclare()
        token.undeclare()
        watcher.close()
        agent.close()
    assert status == 2
    assert "swarm/v1/vehicle/uav-07/alive" in out.getvalue()
    assert received == []


def test_replay_of_a_missing_file_is_an_error(tmp_path):
    out = io.StringIO()
    status = run_replay(tmp_path / "none.mcap", ZenohEndpoints(), out=out)
    assert status == 2
    assert "none.mcap" in out.getvalue()


def test_the_replay_command_puts_the_recording_on_zenoh(
    router_locator, recorded, processes
):
    watcher = session(router_locator)
    seqs: list[int] = []
    subscriber = watcher.declare_subscriber(
        "replay/v1/vehicle/*/state",
        lambda s: seqs.append(decode(s.payload.to_bytes(), VehicleState).seq),
    )
    try:
        replay = processes.start(
            "replay",
            "-m",
            "groundstation",
            "replay",
            str(recorded),
            "--speed",
            "4",
            "--namespace",
            "replay",
            "--mode",
            "peer",
            "--connect",
            router_locator,
        )
        assert replay.wait(timeout=60) == 0, processes.log("replay")
        deadline = time.monotonic() + 5
        while len(seqs) < STATES and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        subscriber.undeclare()
        watcher.close()
    assert seqs == list(range(STATES))
