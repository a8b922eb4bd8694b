"""MissionRecording against the real mcap reader: channels, counts, summary, sidecar."""

import collections
import json
import threading
import time

import pytest
from mcap.reader import make_reader

from groundstation.protocol import MissionPhase
from groundstation.recording.channels import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    schema_bytes,
    schema_name,
    topic_type,
)
from groundstation.recording.reader import read_recording, recording_info
from groundstation.recording.summary import read_sidecar
from tests.unit.recording.samples import (
    MISSION_ID,
    TOPIC_COUNT,
    VEHICLES,
    one_of_each,
    open_recording,
    state,
)


def test_every_channel_has_its_json_schema(tmp_path):
    recording = open_recording(tmp_path)
    sent = one_of_each(1)
    for topic, record in sent:
        assert recording.record(topic, record)
    recording.close({"result": "ok"})
    with recording.path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {topic for topic, _ in sent}
        for topic, channel in channels.items():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == MESSAGE_ENCODING == "json"
            assert schema.encoding == SCHEMA_ENCODING == "jsonschema"
            assert schema.name == schema_name(topic_type(topic))
            assert schema.data == schema_bytes(topic_type(topic))
            assert channel.metadata["key"] == f"swarm/v1/{topic}"
        # one schema per type, shared by the vehicles' channels
        assert len(summary.schemas) == TOPIC_COUNT - 3 * (len(VEHICLES) - 1)
        [meta] = list(reader.iter_metadata())
        assert meta.name == "mission"
        assert meta.metadata["mission_id"] == MISSION_ID
        assert meta.metadata["scenario"] == "holding"
        assert json.loads(meta.metadata["vehicles"]) == list(VEHICLES)


def test_counts_read_back_equal_counts_sent_from_several_threads(tmp_path):
    recording = open_recording(tmp_path)
    sent: collections.Counter[str] = collections.Counter()
    lock = threading.Lock()

    def sender(first_seq: int) -> None:
        mine: collections.Counter[str] = collections.Counter()
        for seq in range(first_seq, first_seq + 60):
            for topic, record in one_of_each(seq):
                assert recording.record(topic, record)
                mine[topic] += 1
        with lock:
            sent.update(mine)

    threads = [threading.Thread(target=sender, args=(i * 1000,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    summary = recording.close()
    assert sum(sent.values()) == 4 * 60 * TOPIC_COUNT  # 3600
    assert recording.counts == dict(sent)
    assert summary.counts == dict(sent)
    assert summary.dropped == 0
    assert summary.rejected == {}
    read_back = collections.Counter(
        topic for topic, _, _ in read_recording(recording.path)
    )
    assert read_back == sent
    info = recording_info(recording.path)
    assert info.finished
    assert info.counts == dict(sent)
    with recording.path.open("rb") as f:
        stats = make_reader(f).get_summary().statistics
    assert stats.message_count == sum(sent.values())


def test_messages_come_back_in_log_time_order_with_their_json(tmp_path):
    recording = open_recording(tmp_path)
    t0 = 1_700_000_000_000_000_000
    # recorded out of order: the reader sorts by log time
    for i in (3, 1, 2, 0):
        recording.record("vehicle/uav-01/state", state("uav-01", i), t0 + i * 1000)
    recording.close()
    got = list(read_recording(recording.path))
    assert [m.log_time_ns for m in got] == [t0 + i * 1000 for i in range(4)]
    assert [m.data["seq"] for m in got] == [0, 1, 2, 3]
    assert got[0].data["type"] == "vehicle_state"
    assert got[0].topic == "vehicle/uav-01/state"


def test_close_writes_summary_and_sidecar(tmp_path):
    recording = open_recording(tmp_path)
    for topic, record in one_of_each(1):
        recording.record(topic, record)
    recording.record_phase(MissionPhase.LANDING, MissionPhase.RUNNING, "stop")
    recording.record_action("op", "stop", {"why": object()}, "accepted")
    summary = recording.close({"result": "ok", "at": object()})
    assert summary.complete
    assert summary.outcome["result"] == "ok"
    assert isinstance(summary.outcome["at"], str)
    sidecar = tmp_path / f"{MISSION_ID}.json"
    assert read_sidecar(sidecar) == summary
    assert summary.counts["mission/phase"] == 2
    assert summary.counts["api/action"] == 2
    assert summary.recording == f"{MISSION_ID}.mcap"
    assert summary.size_bytes == recording.path.stat().st_size
    assert summary.ended_at_s >= summary.started_at_s
    assert not list(tmp_path.glob(".*tmp"))  # no temporary left behind
    assert recording.close() is summary  # idempotent
    assert not recording.record("world", one_of_each(2)[-4][1])
    assert recording.rejected == {"closed": 1}
    phases = [m.data for m in read_recording(recording.path, ["mission/phase"])]
    assert phases[-1]["phase"] == "landing"
    assert phases[-1]["previous"] == "running"


def test_bad_records_are_counted_by_reason_never_raised(tmp_path):
    recording = open_recording(tmp_path)
    good = state("uav-01", 1)
    assert recording.record("vehicle/uav-01/cmd", good)  # queued; refused later
    recording.record("vehicle/uav-01/setpoint", good)
    recording.record("vehicle/uav-01/state", good, log_time_ns=-5)
    recording.record_key("other/v1/vehicle/uav-01/state", good)
    recording.record_key("swarm/v1/vehicle/uav-01/state", good)
    summary = recording.close()
    assert summary.rejected == {"unknown_topic": 2, "wrong_type": 1, "bad_log_time": 1}
    assert summary.counts == {"vehicle/uav-01/state": 1}


def test_full_queue_drops_and_counts_without_blocking(tmp_path, monkeypatch):
    recording = open_recording(tmp_path, queue_size=5)
    release = threading.Event()
    original = recording._write_guarded

    def slow_write(*args):
        release.wait(10)
        return original(*args)

    monkeypatch.setattr(recording, "_write_guarded", slow_write)
    message = state("uav-01", 1)
    started = time.monotonic()
    accepted = sum(recording.record("vehicle/uav-01/state", message) for _ in range(50))
    assert time.monotonic() - started < 0.5
    release.set()
    summary = recording.close()
    assert recording.dropped == summary.dropped == 50 - accepted
    assert 5 <= accepted <= 6  # the queue, and the one the writer holds
    assert summary.counts == {"vehicle/uav-01/state": accepted}


def test_an_existing_recording_is_never_overwritten(tmp_path):
    open_recording(tmp_path).close()
    with pytest.raises(FileExistsError):
        open_recording(tmp_path)


def test_invalid_namespace_is_refused(tmp_path):
    from groundstation.recording.writer import MissionRecording
    from tests.unit.recording.samples import METADATA

    with pytest.raises(ValueError, match="namespace"):
        MissionRecording(tmp_path / "x.mcap", MISSION_ID, "a/*", METADATA)
    assert not (tmp_path / "x.mcap").exists()


def test_chunks_are_ended_while_recording(tmp_path):
    recording = open_recording(tmp_path, flush_interval_s=0.1)
    recording.record("vehicle/uav-01/state", state("uav-01", 1))
    deadline = time.monotonic() + 5
    while recording_info(recording.path).counts != {"vehicle/uav-01/state": 1}:
        assert time.monotonic() < deadline, "the chunk never reached the file"
        time.sleep(0.05)
    assert not recording_info(recording.path).finished
    recording.close()
    assert recording_info(recording.path).finished
