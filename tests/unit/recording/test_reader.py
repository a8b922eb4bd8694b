"""Reading recordings cut anywhere: what is complete comes back, nothing raises."""

import time

import pytest

from groundstation.recording.reader import read_recording, recording_info
from tests.unit.recording.samples import (
    MISSION_ID,
    TOPIC_COUNT,
    one_of_each,
    open_recording,
)

T0_NS = 1_700_000_000_000_000_000


@pytest.fixture
def finished(tmp_path):
    """A finished recording of 40 rounds of every topic, a chunk per 10 rounds."""
    recording = open_recording(tmp_path, flush_interval_s=1000.0)
    for seq in range(40):
        for topic, record in one_of_each(seq):
            recording.record(topic, record, T0_NS + seq * 10**8)
        if seq % 10 == 9:  # end a chunk, as the flush interval does
            while sum(recording.counts.values()) < (seq + 1) * TOPIC_COUNT:
                time.sleep(0.001)
            recording._writer.flush()  # the writer thread is idle now
    recording.close()
    return recording.path


def test_a_torn_file_reads_its_complete_chunks(finished, tmp_path):
    data = finished.read_bytes()
    full = list(read_recording(finished))
    torn = tmp_path / "torn.mcap"
    previous = 0
    step = max(1, len(data) // 80)
    for cut in [*range(0, 200, 7), *range(200, len(data), step), len(data) - 1]:
        torn.write_bytes(data[:cut])
        got = list(read_recording(torn))  # never raises
        info = recording_info(torn)
        assert not info.finished
        assert info.message_count == len(got)
        assert len(got) >= previous  # more file, never fewer messages
        previous = len(got)
        assert got == full[: len(got)]  # a prefix in log-time order
        assert len(got) % (10 * TOPIC_COUNT) == 0  # whole chunks only
        if got:
            assert info.metadata is not None
            assert info.metadata.mission_id == MISSION_ID
    # the file without its summary section holds every message
    assert previous == len(full) == 40 * TOPIC_COUNT


def test_info_of_a_finished_file(finished):
    info = recording_info(finished)
    assert info.finished
    assert info.message_count == 40 * TOPIC_COUNT
    assert info.start_ns == T0_NS
    assert info.end_ns == T0_NS + 39 * 10**8
    assert info.metadata.namespace == "swarm"
    assert info.schemas["vehicle/uav-02/state"] == "pi_swarm.VehicleState"


def test_topics_filter(finished):
    got = list(read_recording(finished, topics=["planner/plan"]))
    assert len(got) == 40
    assert {m.topic for m in got} == {"planner/plan"}


@pytest.mark.parametrize("content", [b"", b"\x89MCAP0\r\n", b"not an mcap file at all"])
def test_empty_and_foreign_files_read_as_nothing(tmp_path, content):
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    assert list(read_recording(path)) == []
    info = recording_info(path)
    assert (info.finished, info.counts, info.metadata) == (False, {}, None)
    assert info.start_ns is None


def test_a_corrupt_chunk_ends_the_readable_part(finished, tmp_path):
    data = bytearray(finished.read_bytes())
    full = list(read_recording(finished))
    middle = len(data) // 2
    data[middle] ^= 0xFF  # inside the second or third chunk
    torn = tmp_path / "corrupt.mcap"
    torn.write_bytes(bytes(data[: len(data) - 100]))  # no summary section
    got = list(read_recording(torn))
    assert got == full[: len(got)]
    assert len(got) < len(full)
