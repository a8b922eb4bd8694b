"""Where missions are kept: each mission's recording while it flies, and the list
of past missions with their summaries (``GET /api/v1/missions``).

``MissionArchive`` is what mission control and the API need; ``McapArchive``
(``groundstation.mission.mcap_archive``) keeps them as MCAP files in a directory.
"""

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from groundstation.protocol import Keys, Message

if TYPE_CHECKING:
    from groundstation.mission.lifecycle import Mission, PhaseChange


class MissionTrack(Protocol):
    """One mission's recording, open while it flies. Calls never block for long
    and never raise (a failing disk must not stop a flight)."""

    def message(self, key: str, message: Message) -> None:
        """A wire message sent or received on ``key``."""

    def phase(self, change: "PhaseChange") -> None: ...

    def action(self, who: str, what: str, detail: dict[str, Any], outcome: str) -> None:
        """An API action."""

    def close(self, summary: dict[str, Any]) -> None:
        """Finish the file and keep ``summary`` with it."""


class MissionArchive(Protocol):
    def open(self, mission: "Mission", keys: Keys) -> MissionTrack: ...

    def summaries(self) -> list[dict[str, Any]]:
        """Past missions, newest first, each with at least ``mission_id``."""
        ...

    def recording_path(self, mission_id: str) -> Path:
        """The recording's file.

        Raises:
            KeyError: no such mission (or not a mission id).
        """
        ...
