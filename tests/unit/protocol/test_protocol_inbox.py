"""LatestByKey: newest good value per key, rejections counted by reason."""

import logging
import threading

import msgspec
import pytest

from groundstation.protocol import Keys, Setpoint, VehicleState, encode
from groundstation.protocol.codec import MAX_PAYLOAD_BYTES
from groundstation.protocol.inbox import LatestByKey, Received
from tests.unit.protocol.protocol_samples import SAMPLES

KEYS = Keys()
STATE = SAMPLES["vehicle_state"]
KEY = KEYS.state(STATE.vehicle_id)


class ManualClock:
    def __init__(self, now: float = 100.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def _state(seq: int, vehicle_id: str = "uav-01") -> VehicleState:
    return msgspec.structs.replace(STATE, seq=seq, vehicle_id=vehicle_id)


def _key_matches_payload(key: str, message: VehicleState) -> str | None:
    return key if KEYS.vehicle_id_of(key) == message.vehicle_id else None


def test_a_good_payload_is_stored_with_its_arrival_time() -> None:
    clock = ManualClock(12.5)
    inbox = LatestByKey(VehicleState, clock=clock)
    assert inbox.offer(KEY, encode(STATE)) == STATE
    assert inbox.get(KEY) == Received(STATE, 12.5)
    assert inbox.accepted == 1
    assert inbox.rejected == {}


def test_the_newest_value_replaces_the_previous_one() -> None:
    clock = ManualClock()
    inbox = LatestByKey(VehicleState, clock=clock)
    inbox.offer(KEY, encode(_state(1)))
    clock.now = 101.0
    inbox.offer(KEY, encode(_state(2)))
    entry = inbox.get(KEY)
    assert entry is not None
    assert entry.message.seq == 2
    assert entry.received_monotonic_s == 101.0
    assert inbox.accepted == 2


def test_a_bad_payload_keeps_the_last_good_value() -> None:
    clock = ManualClock()
    inbox = LatestByKey(VehicleState, clock=clock)
    inbox.offer(KEY, encode(_state(1)))
    clock.now = 200.0
    for bad in (b"{", b"[]", encode(SAMPLES["setpoint"]), b'{"type":"vehicle_state"}'):
        assert inbox.offer(KEY, bad) is None
    assert inbox.get(KEY) == Received(_state(1), 100.0)
    assert inbox.accepted == 1


def test_rejections_are_counted_by_reason() -> None:
    inbox = LatestByKey(VehicleState, clock=ManualClock())
    inbox.offer(KEY, b"not json")
    inbox.offer(KEY, b"[1]")
    inbox.offer(KEY, encode(STATE).replace(b'"armed":true', b'"armed":"yes"'))
    inbox.offer(KEY, encode(STATE).replace(b"7.25", b"1e999"))
    inbox.offer(KEY, b" " * (MAX_PAYLOAD_BYTES + 1))
    assert inbox.rejected == {"malformed": 2, "invalid": 2, "oversized": 1}
    assert inbox.get(KEY) is None
    assert inbox.accepted == 0


def test_rejected_counts_are_a_copy() -> None:
    inbox = LatestByKey(VehicleState, clock=ManualClock())
    inbox.offer(KEY, b"x")
    counts = inbox.rejected
    counts["malformed"] = 99
    assert inbox.rejected == {"malformed": 1}


def test_key_of_maps_payloads_to_their_own_key() -> None:
    inbox = LatestByKey(
        VehicleState, clock=ManualClock(), key_of=lambda key, msg: msg.vehicle_id
    )
    inbox.offer("anything", encode(_state(1, "uav-09")))
    assert set(inbox.snapshot()) == {"uav-09"}


def test_key_of_mismatch_is_rejected_and_counted() -> None:
    inbox = LatestByKey(VehicleState, clock=ManualClock(), key_of=_key_matches_payload)
    inbox.offer(KEYS.state("uav-01"), encode(_state(1, "uav-01")))
    # uav-02's key carrying a state that claims to be uav-01: a spoof or a bug.
    assert inbox.offer(KEYS.state("uav-02"), encode(_state(2, "uav-01"))) is None
    assert inbox.rejected == {"mismatched_key": 1}
    assert set(inbox.snapshot()) == {KEYS.state("uav-01")}
    entry = inbox.get(KEYS.state("uav-01"))
    assert entry is not None
    assert entry.message.seq == 1


def test_offer_never_raises_even_if_key_of_does() -> None:
    def broken(key: str, message: VehicleState) -> str | None:
        raise KeyError(key)

    inbox = LatestByKey(VehicleState, clock=ManualClock(), key_of=broken)
    assert inbox.offer(KEY, encode(STATE)) is None
    assert sum(inbox.rejected.values()) == 1


def test_snapshot_is_a_copy_and_discard_removes() -> None:
    inbox = LatestByKey(VehicleState, clock=ManualClock())
    inbox.offer(KEYS.state("a"), encode(_state(1, "a")))
    inbox.offer(KEYS.state("b"), encode(_state(1, "b")))
    snapshot = inbox.snapshot()
    snapshot.clear()
    assert set(inbox.snapshot()) == {KEYS.state("a"), KEYS.state("b")}
    inbox.discard(KEYS.state("a"))
    inbox.discard("never-seen")
    assert set(inbox.snapshot()) == {KEYS.state("b")}


def test_rejections_are_logged_at_most_once_per_second(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = ManualClock()
    inbox = LatestByKey(Setpoint, clock=clock)
    with caplog.at_level(logging.WARNING, logger="groundstation.protocol.inbox"):
        for _ in range(50):
            inbox.offer("k", b"garbage")
        clock.now += 1.5
        inbox.offer("k", b"garbage")
    assert len(caplog.records) == 2
    assert "rejected Setpoint on k: malformed" in caplog.records[0].getMessage()
    assert inbox.rejected == {"malformed": 51}


def test_offer_is_safe_from_many_threads() -> None:
    inbox = LatestByKey(VehicleState)
    good = [
        (KEYS.state(f"v{i % 4}"), encode(_state(i, f"v{i % 4}"))) for i in range(200)
    ]

    def feed() -> None:
        for key, payload in good:
            inbox.offer(key, payload)
            inbox.offer("bad", b"{")

    threads = [threading.Thread(target=feed) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert inbox.accepted == 800
    assert inbox.rejected == {"malformed": 800}
    assert set(inbox.snapshot()) == {KEYS.state(f"v{i}") for i in range(4)}
