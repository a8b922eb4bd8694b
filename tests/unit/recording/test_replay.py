"""replay in virtual time: order, keys, pace, shifted stamps, what is not replayed."""

import threading

import msgspec
import pytest

from groundstation.mission.clock import ManualClock
from groundstation.protocol import VehicleState, decode
from groundstation.recording.replay import ReplayError, replay
from tests.unit.recording.samples import one_of_each, open_recording, state

T0_NS = 1_700_000_000_000_000_000
T0_S = T0_NS / 1e9


@pytest.fixture
def recorded(tmp_path):
    """20 states of uav-01 at 10 Hz (stamped at their log time) plus one round of
    every topic at the end."""
    recording = open_recording(tmp_path)
    for i in range(20):
        recording.record(
            "vehicle/uav-01/state",
            state("uav-01", i, T0_S + 0.1 * i),
            T0_NS + i * 10**8,
        )
    for topic, message in one_of_each(99, T0_S + 2.0):
        recording.record(topic, message, T0_NS + 2 * 10**9)
    recording.close()
    return recording.path


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_replay_keeps_order_and_pace_and_moves_stamps(recorded, speed):
    clock = ManualClock(start_s=50.0)
    puts: list[tuple[float, str, bytes]] = []
    counts = replay(
        recorded,
        lambda key, payload: puts.append((clock.now_s(), key, payload)),
        speed=speed,
        clock=clock,
        wall=lambda: 1_800_000_000.0,
    )
    states = [
        (t, decode(p, VehicleState))
        for t, k, p in puts
        if k == "swarm/v1/vehicle/uav-01/state"
    ]
    assert [s.seq for _, s in states] == [*range(20), 99]
    for i, (t, s) in enumerate(states[:20]):
        assert t == pytest.approx(50.0 + 0.1 * i / speed)
        assert s.stamp_s == pytest.approx(1_800_000_000.0 + 0.1 * i / speed)
    assert counts["vehicle/uav-01/state"] == 21
    assert "mission/phase" not in counts
    assert "api/action" not in counts
    assert not any(k.endswith(("mission/phase", "api/action")) for _, k, _ in puts)
    wire_topics = {t for t, _ in one_of_each(0)} - {"mission/phase", "api/action"}
    assert set(counts) == wire_topics
    assert all(k.startswith("swarm/v1/") for _, k, _ in puts)


def test_root_override_and_stop(recorded):
    puts: list[str] = []
    stop = threading.Event()

    def put(key: str, payload: bytes) -> None:
        puts.append(key)
        if len(puts) == 3:
            stop.set()

    replay(recorded, put, root="replay/v1", clock=ManualClock(), stop=stop)
    assert puts == ["replay/v1/vehicle/uav-01/state"] * 3


def test_a_recorded_message_that_would_not_decode_is_skipped(tmp_path):
    recording = open_recording(tmp_path)
    # recorded as sent, but a receiver would refuse it: an out-of-range height
    bad = msgspec.structs.replace(state("uav-01", 1), position_m=(0.0, 0.0, 1e6))
    recording.record("vehicle/uav-01/state", bad)
    recording.record("vehicle/uav-01/state", state("uav-01", 2))
    recording.close()
    puts: list[bytes] = []
    counts = replay(recording.path, lambda k, p: puts.append(p), clock=ManualClock())
    assert counts == {"vehicle/uav-01/state": 1}
    assert decode(puts[0], VehicleState).seq == 2


@pytest.mark.parametrize("speed", [0.0, -1.0, float("nan")])
def test_speed_must_be_positive(recorded, speed):
    with pytest.raises(ReplayError):
        replay(recorded, lambda k, p: None, speed=speed)
