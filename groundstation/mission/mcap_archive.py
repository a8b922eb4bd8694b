"""``McapArchive``: missions kept as MCAP files in a directory
(``groundstation.recording``), one per mission with its summary beside it."""

import logging
from pathlib import Path
from typing import Any

import msgspec

from groundstation.mission.lifecycle import Mission, PhaseChange
from groundstation.protocol import Keys, Message
from groundstation.recording.catalog import MissionCatalog
from groundstation.recording.channels import MissionMetadata
from groundstation.recording.summary import MissionSummary
from groundstation.recording.writer import MissionRecording

_log = logging.getLogger(__name__)


class _Track:
    def __init__(self, recording: MissionRecording) -> None:
        self._recording = recording

    def message(self, key: str, message: Message) -> None:
        self._recording.record_key(key, message)

    def phase(self, change: PhaseChange) -> None:
        self._recording.record_phase(
            change.phase, change.previous, change.reason, change.stamp_s
        )

    def action(self, who: str, what: str, detail: dict[str, Any], outcome: str) -> None:
        self._recording.record_action(who, what, detail, outcome)

    def close(self, summary: dict[str, Any]) -> None:
        try:
            self._recording.close(summary)
        except (OSError, TimeoutError):
            _log.exception("recording %s not finished", self._recording.mission_id)
        else:
            _log.info("mission recording %s", self._recording.path)


class McapArchive:
    def __init__(self, directory: Path) -> None:
        self.catalog = MissionCatalog(directory)

    @property
    def directory(self) -> Path:
        return self.catalog.directory

    def open(self, mission: Mission, keys: Keys) -> _Track:
        recording = self.catalog.start(
            mission.mission_id,
            keys.namespace,
            MissionMetadata(
                scenario=mission.scenario.name,
                parameters=mission.scenario.parameter_values(mission.params),
                vehicles=list(mission.vehicles),
            ),
        )
        return _Track(recording)

    def summaries(self) -> list[dict[str, Any]]:
        return [summary_dict(s) for s in self.catalog.summaries()]

    def recording_path(self, mission_id: str) -> Path:
        return self.catalog.recording_path(mission_id)


def summary_dict(summary: MissionSummary) -> dict[str, Any]:
    """The catalogue's summary with mission control's report folded in."""
    report = dict(summary.outcome)
    out: dict[str, Any] = msgspec.to_builtins(summary)
    out.pop("outcome", None)
    out.update(report)
    out["mission_id"] = summary.mission_id
    out["started_s"] = report.get("started_s", summary.started_at_s)
    out["ended_s"] = report.get("ended_s", summary.ended_at_s)
    out["complete"] = bool(summary.complete and report.get("complete", False))
    out.setdefault("phase", None)
    return out
