"""MissionCatalog: listing, ids, traversal, recordings without a sidecar."""

import os

import pytest

from groundstation.recording.catalog import (
    MissionCatalog,
    default_recordings_dir,
    validate_mission_id,
)
from tests.unit.recording.samples import METADATA, one_of_each


def record(catalog: MissionCatalog, mission_id: str, close: bool = True):
    recording = catalog.start(mission_id, "swarm", METADATA)
    for topic, message in one_of_each(1):
        recording.record(topic, message)
    if close:
        recording.close({"result": "ok"})
    return recording


def test_summaries_newest_first_with_killed_ones_marked_incomplete(tmp_path):
    catalog = MissionCatalog(tmp_path / "missions")
    assert catalog.summaries() == []  # no directory yet
    record(catalog, "m-000000000a")
    record(catalog, "m-000000000b")
    live = record(catalog, "m-000000000c", close=False)
    live._stop.set()  # the writer thread finishes the file, no sidecar is written
    live._thread.join(5)
    size = live.path.stat().st_size
    os.truncate(live.path, size - 50)  # and the kill takes the summary section
    (catalog.directory / "notes.txt").write_text("x")
    (catalog.directory / "m-XYZ.mcap").write_bytes(b"")
    summaries = catalog.summaries()
    assert [s.mission_id for s in summaries] == [
        "m-000000000c",
        "m-000000000b",
        "m-000000000a",
    ]
    killed, second, _ = summaries
    assert second.complete
    assert second.outcome == {"result": "ok"}
    assert second.message_count == len(one_of_each(1))
    assert not killed.complete
    assert killed.scenario == "holding"
    assert killed.vehicles == METADATA.vehicles
    assert killed.message_count == len(one_of_each(1))
    assert catalog.summary("m-000000000c") == killed


def test_unreadable_sidecar_falls_back_to_the_recording(tmp_path):
    catalog = MissionCatalog(tmp_path)
    record(catalog, "m-00000000aa")
    catalog.sidecar_for("m-00000000aa").write_text("{broken")
    [summary] = catalog.summaries()
    assert summary.mission_id == "m-00000000aa"
    assert summary.complete  # the file itself is finished
    assert summary.outcome == {}


def test_recording_path(tmp_path):
    catalog = MissionCatalog(tmp_path)
    record(catalog, "m-0123456789")
    assert catalog.recording_path("m-0123456789") == tmp_path / "m-0123456789.mcap"
    with pytest.raises(KeyError):
        catalog.recording_path("m-9999999999")


@pytest.mark.parametrize(
    "bad",
    [
        "../m-0123456789",
        "m-0123456789/../../etc/passwd",
        "/etc/passwd",
        "..",
        "",
        "m-ABCDEF0123",
        "m-012345678",
        "m-01234567890",
        "m-0123456789\n",
        "m-012345678\x00",
        "x-0123456789",
    ],
)
def test_ids_that_are_not_mission_ids_are_refused(tmp_path, bad):
    catalog = MissionCatalog(tmp_path)
    with pytest.raises(ValueError, match="invalid mission id"):
        validate_mission_id(bad)
    with pytest.raises(ValueError, match="invalid mission id"):
        catalog.path_for(bad)
    with pytest.raises(KeyError):
        catalog.recording_path(bad)
    with pytest.raises(ValueError, match="invalid mission id"):
        catalog.start(bad, "swarm", METADATA)
    assert list(tmp_path.iterdir()) == []


def test_a_symlinked_recording_is_not_served(tmp_path):
    outside = tmp_path / "outside.mcap"
    outside.write_bytes(b"secret")
    catalog = MissionCatalog(tmp_path / "missions")
    catalog.directory.mkdir()
    os.symlink(outside, catalog.directory / "m-0123456789.mcap")
    with pytest.raises(KeyError):
        catalog.recording_path("m-0123456789")
    assert catalog.summaries() == []


def test_default_recordings_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    assert default_recordings_dir() == tmp_path / "pi-swarm" / "missions"
    monkeypatch.setenv("XDG_STATE_HOME", "relative/path")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_recordings_dir() == tmp_path / ".local/state/pi-swarm/missions"
    monkeypatch.delenv("XDG_STATE_HOME")
    assert default_recordings_dir() == tmp_path / ".local/state/pi-swarm/missions"


def test_a_mission_recorded_again_goes_on_in_a_part_of_its_own(tmp_path):
    """A standby taking a mission over, sharing the directory with the leader."""
    catalog = MissionCatalog(tmp_path)
    first = record(catalog, "m-00000000ab")
    second = record(catalog, "m-00000000ab")
    assert first.path.name == "m-00000000ab.mcap"
    assert second.path.name == "m-00000000ab.2.mcap"
    assert (tmp_path / "m-00000000ab.json").exists()
    assert (tmp_path / "m-00000000ab.2.json").exists()
    [summary] = catalog.summaries()  # the first part is the mission's entry
    assert summary.mission_id == "m-00000000ab"
    assert catalog.recording_path("m-00000000ab") == first.path
