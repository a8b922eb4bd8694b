"""A ground station killed with SIGKILL mid-mission leaves a readable recording.

The writer runs in a child process recording a three-vehicle swarm at 15 Hz and is
killed after about 2.5 s; the file it leaves must hold every tick but those of
the last second at most (the writer ends a chunk every 0.5 s).
"""

import time

import pytest

from groundstation.recording.catalog import MissionCatalog
from groundstation.recording.reader import read_recording, recording_info
from tests.conftest import wait_for
from tests.unit.recording.samples import MISSION_ID, TOPIC_COUNT

pytestmark = pytest.mark.integration

WRITER = """
import sys, time
from pathlib import Path
from tests.unit.recording.samples import one_of_each, open_recording

recording = open_recording(Path(sys.argv[1]))
tick = 0
next_s = time.monotonic()
while True:
    log_time_ns = time.time_ns()
    for topic, record in one_of_each(tick):
        recording.record(topic, record, log_time_ns)
    print("tick", tick, log_time_ns, flush=True)
    tick += 1
    next_s += 1 / 15
    time.sleep(max(0.0, next_s - time.monotonic()))
"""


def ticks_printed(log: str) -> dict[int, int]:
    out = {}
    for line in log.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "tick":
            out[int(parts[1])] = int(parts[2])
    return out


# the writer flushes 0.5 s, 1.0 s, ... after it started: 2.9 s kills it just before
# a flush (the worst case), 2.5 s just after one
@pytest.mark.parametrize("kill_after_s", [2.5, 2.9])
def test_sigkill_loses_at_most_the_last_second(tmp_path, processes, kill_after_s):
    proc = processes.start("writer", "-c", WRITER, str(tmp_path))
    wait_for(
        lambda: 0 in ticks_printed(processes.log("writer")),
        20,
        "the first tick",
        interval_s=0.01,
    )
    time.sleep(kill_after_s)
    processes.kill(proc)
    printed = ticks_printed(processes.log("writer"))
    assert len(printed) >= 25, processes.log("writer")

    path = tmp_path / f"{MISSION_ID}.mcap"
    info = recording_info(path)
    assert not info.finished
    assert info.metadata is not None
    assert info.metadata.mission_id == MISSION_ID
    messages = list(read_recording(path))  # no exception
    assert len(messages) == info.message_count
    ticks_in_file = sorted(
        {m.data["seq"] for m in messages if m.topic == "planner/plan"}
    )
    assert ticks_in_file == list(range(len(ticks_in_file)))  # no holes
    # each tick is recorded whole (it may straddle a chunk only at the very end)
    assert len(messages) >= (len(ticks_in_file) - 1) * TOPIC_COUNT
    last_printed = max(printed)
    lost_s = (printed[last_printed] - printed[ticks_in_file[-1]]) / 1e9
    recorded_s = (printed[last_printed] - printed[0]) / 1e9
    print(
        f"\nkilled after {len(printed)} ticks ({recorded_s:.2f} s); the file holds "
        f"{len(ticks_in_file)}: lost {last_printed - ticks_in_file[-1]} ticks, "
        f"{lost_s:.2f} s"
    )
    assert lost_s <= 1.0

    [summary] = MissionCatalog(tmp_path).summaries()
    assert not summary.complete
    assert summary.message_count == len(messages)
