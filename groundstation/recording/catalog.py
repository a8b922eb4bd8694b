"""``MissionCatalog``: the past missions of one directory of recordings.

Each mission is ``<mission_id>.mcap`` with, once it was closed, its sidecar
``<mission_id>.json`` (``MissionSummary``). A mission id is ``m-`` and ten lower-case
hex digits (mission control's ``f"m-{uuid.uuid4().hex[:10]}"``); anything else is
refused before it becomes a path, so no id reaches outside the directory. The
listing reads sidecars only, plus the file itself for a recording that has none
(a ground station that was killed, or the mission flying now), marked
``complete: false``.
"""

import logging
import os
import re
from pathlib import Path

from groundstation.paths import state_dir
from groundstation.recording.channels import MissionMetadata
from groundstation.recording.reader import recording_info
from groundstation.recording.summary import MissionSummary, read_sidecar
from groundstation.recording.writer import MissionRecording

_log = logging.getLogger(__name__)

MISSION_ID = re.compile(r"^m-[0-9a-f]{10}\Z")
RECORDING_SUFFIX = ".mcap"
SIDECAR_SUFFIX = ".json"


def validate_mission_id(mission_id: str) -> str:
    """Return ``mission_id`` if it is ``m-`` and ten lower-case hex digits.

    Raises:
        ValueError: any other string (a path, ``..``, a separator, ...).
    """
    if not isinstance(mission_id, str) or not MISSION_ID.fullmatch(mission_id):
        raise ValueError(
            f"invalid mission id {mission_id!r}: expected 'm-' and 10 hex digits"
        )
    return mission_id


def default_recordings_dir() -> Path:
    """``$XDG_STATE_HOME/pi-swarm/missions`` (``paths.state_dir``)."""
    return state_dir() / "missions"


class MissionCatalog:
    """The recordings in ``directory`` (created when the first one starts)."""

    def __init__(self, directory: Path | str) -> None:
        self.directory = Path(directory)

    def path_for(self, mission_id: str) -> Path:
        """Where the recording of ``mission_id`` is (or will be).

        Raises:
            ValueError: ``mission_id`` is not a valid mission id.
        """
        return self.directory / f"{validate_mission_id(mission_id)}{RECORDING_SUFFIX}"

    def sidecar_for(self, mission_id: str) -> Path:
        """The summary file of ``mission_id``. Raises ValueError as ``path_for``."""
        return self.directory / f"{validate_mission_id(mission_id)}{SIDECAR_SUFFIX}"

    def start(
        self, mission_id: str, namespace: str, metadata: MissionMetadata
    ) -> MissionRecording:
        """Create the directory if needed and start recording ``mission_id``.

        A mission recorded here already (a standby that took it over, sharing
        this directory with the leader it replaced) goes on in a part of its own,
        ``<mission id>.2.mcap``, ``.3``, ...; the catalog lists the first part.

        Raises:
            ValueError: an invalid mission id or namespace.
            OSError: the directory or file cannot be created.
        """
        path = self.path_for(mission_id)
        self.directory.mkdir(parents=True, exist_ok=True, mode=0o750)
        part = 1
        while True:
            try:
                return MissionRecording(path, mission_id, namespace, metadata)
            except FileExistsError:
                part += 1
                path = self.directory / f"{mission_id}.{part}{RECORDING_SUFFIX}"

    def recording_path(self, mission_id: str) -> Path:
        """The recording of ``mission_id``.

        Raises:
            KeyError: no such recording (an invalid id included: it has none).
        """
        try:
            path = self.path_for(mission_id)
        except ValueError as exc:
            raise KeyError(str(exc)) from None
        if path.is_symlink() or not path.is_file():
            raise KeyError(f"no recording of mission {mission_id}")
        return path

    def summary(self, mission_id: str) -> MissionSummary:
        """The summary of one past mission.

        Raises:
            KeyError: as ``recording_path``.
        """
        return self._summary_of(self.recording_path(mission_id))

    def summaries(self) -> list[MissionSummary]:
        """Every recorded mission, newest first (by start time)."""
        try:
            entries = list(os.scandir(self.directory))
        except FileNotFoundError:
            return []
        found: list[MissionSummary] = []
        for entry in entries:
            name = entry.name
            if not name.endswith(RECORDING_SUFFIX):
                continue
            if not MISSION_ID.fullmatch(name.removesuffix(RECORDING_SUFFIX)):
                continue
            if entry.is_symlink() or not entry.is_file():
                continue
            try:
                found.append(self._summary_of(Path(entry.path)))
            except OSError as exc:  # removed meanwhile, unreadable
                _log.warning("skipped recording %s: %s", name, exc)
        found.sort(key=lambda s: s.started_at_s, reverse=True)
        return found

    def _summary_of(self, path: Path) -> MissionSummary:
        mission_id = path.name.removesuffix(RECORDING_SUFFIX)
        sidecar = path.with_name(f"{mission_id}{SIDECAR_SUFFIX}")
        if sidecar.is_file() and not sidecar.is_symlink():
            try:
                return read_sidecar(sidecar)
            except (OSError, ValueError) as exc:
                _log.warning(
                    "unreadable sidecar %s (%s): reading the recording",
                    sidecar.name,
                    exc,
                )
        return _summary_from_file(path, mission_id)


def _summary_from_file(path: Path, mission_id: str) -> MissionSummary:
    """What the recording itself says, for one without a sidecar."""
    info = recording_info(path)
    meta = info.metadata
    started_at_s = (
        meta.started_at_s
        if meta is not None
        else (
            info.start_ns / 1e9 if info.start_ns is not None else path.stat().st_mtime
        )
    )
    return MissionSummary(
        mission_id=mission_id,
        namespace=meta.namespace if meta is not None else "",
        scenario=meta.scenario if meta is not None else "",
        parameters=meta.parameters if meta is not None else {},
        vehicles=meta.vehicles if meta is not None else [],
        software_version=meta.software_version if meta is not None else "",
        started_at_s=started_at_s,
        ended_at_s=None if info.end_ns is None else info.end_ns / 1e9,
        complete=info.finished,
        counts=info.counts,
        recording=path.name,
        size_bytes=info.size_bytes,
    )
