"""What happened, in order: agents' events, mission phases, command results and
API actions, numbered for the live stream (``GET /api/v1/events``).

Bounded (``MAX_ENTRIES``); a reader that fell further behind is told how many it
missed. Thread-safe: entries arrive on Zenoh's, the planner's and the API's
threads.
"""

import itertools
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

from groundstation.mission.commands import Outcome
from groundstation.mission.lifecycle import PhaseChange
from groundstation.protocol import Event

MAX_ENTRIES = 10_000

EntryKind = Literal["vehicle_event", "phase", "command", "action"]


@dataclass(frozen=True)
class Entry:
    seq: int
    kind: EntryKind
    data: dict[str, Any]
    """JSON values only."""
    stamp_s: float = field(default_factory=time.time)


class Journal:
    def __init__(self, max_entries: int = MAX_ENTRIES) -> None:
        self._lock = threading.Lock()
        self._entries: deque[Entry] = deque(maxlen=max_entries)
        self._seq = itertools.count(1)

    def append(self, kind: EntryKind, data: dict[str, Any]) -> Entry:
        with self._lock:
            entry = Entry(next(self._seq), kind, data)
            self._entries.append(entry)
        return entry

    def since(self, seq: int, limit: int = 1000) -> tuple[list[Entry], int]:
        """Entries after ``seq`` (oldest first, at most ``limit``) and how many
        after it were already dropped from the journal."""
        with self._lock:
            if not self._entries:
                return [], 0
            first = self._entries[0].seq
            missed = max(0, first - seq - 1)
            start = max(0, seq + 1 - first)
            out = list(itertools.islice(self._entries, start, start + limit))
        return out, missed

    @property
    def last_seq(self) -> int:
        with self._lock:
            return self._entries[-1].seq if self._entries else 0

    def entries(self, kind: EntryKind | None = None) -> list[Entry]:
        with self._lock:
            return [e for e in self._entries if kind is None or e.kind == kind]


def phase_data(change: PhaseChange) -> dict[str, Any]:
    return {
        "mission_id": change.mission_id,
        "phase": change.phase.value,
        "previous": change.previous.value,
        "reason": change.reason,
    }


def event_data(event: Event) -> dict[str, Any]:
    return {
        "vehicle_id": event.vehicle_id,
        "kind": event.kind.value,
        "failsafe": event.failsafe.value if event.failsafe else None,
        "mode": event.mode.value if event.mode else None,
        "detail": event.detail,
    }


def command_data(outcome: Outcome) -> dict[str, Any]:
    reply = outcome.reply
    return {
        "vehicle_id": outcome.command.vehicle_id,
        "kind": outcome.command.kind.value,
        "accepted": bool(reply is not None and reply.accepted),
        "reason": reply.reason if reply is not None else outcome.error,
        "mode": reply.mode.value if reply is not None and reply.mode else None,
        "attempts": outcome.attempts,
    }
