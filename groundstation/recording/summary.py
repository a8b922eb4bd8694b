"""``MissionSummary``: one past mission, as the catalogue lists it.

A finished recording ``<mission_id>.mcap`` has a sidecar ``<mission_id>.json`` next
to it holding its summary, written atomically (a temporary file in the same
directory, then ``os.replace``), so a reader sees the old file, the new one or none,
never half of one. A recording without a sidecar (the ground station was killed)
gets a summary built from the file itself, with ``complete`` false.
"""

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import msgspec


class MissionSummary(msgspec.Struct, frozen=True, kw_only=True):
    mission_id: str
    namespace: str
    scenario: str
    parameters: dict[str, Any] = {}
    vehicles: list[str] = []
    software_version: str = ""
    started_at_s: float
    """Wall clock when the recording started, seconds since the Unix epoch."""
    ended_at_s: float | None = None
    """Log time of the last message (or the close) [s since the epoch]."""
    complete: bool
    """The recording was closed: it has its MCAP summary section and a sidecar."""
    counts: dict[str, int] = {}
    """Messages recorded per topic."""
    dropped: int = 0
    """Messages not recorded because the writer's queue was full."""
    rejected: dict[str, int] = {}
    """Records refused, by reason (unknown topic, wrong type, not encodable)."""
    recording: str = ""
    """File name of the MCAP recording, relative to the sidecar's directory."""
    size_bytes: int = 0
    outcome: dict[str, Any] = {}
    """What mission control said of the mission when it ended (``close(summary)``)."""

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    @property
    def duration_s(self) -> float | None:
        return None if self.ended_at_s is None else self.ended_at_s - self.started_at_s


_decoder = msgspec.json.Decoder(MissionSummary)


def write_sidecar(path: Path, summary: MissionSummary) -> None:
    """Write ``summary`` as JSON to ``path`` atomically (and durably: fsync'd)."""
    data = msgspec.json.format(msgspec.json.encode(summary), indent=2)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def read_sidecar(path: Path) -> MissionSummary:
    """Read a sidecar.

    Raises:
        OSError: the file cannot be read.
        ValueError: it is not a valid summary.
    """
    try:
        return _decoder.decode(path.read_bytes())
    except msgspec.DecodeError as exc:  # ValidationError is a DecodeError
        raise ValueError(f"{path.name}: {exc}") from None
