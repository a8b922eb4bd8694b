"""MAVLink 2 signing for the agent's link: the key file, the timestamp and its record.

Pure (no pymavlink): the link (``link.py``) applies them to its connection.

- The key is a file of exactly 32 raw bytes (MAVLink's secret key; the same file
  ``simulator sitl --signing-key`` takes), readable by its owner only: a key that
  group or others can read is refused, as ``ssh`` refuses such a private key.
- Timestamps are MAVLink's: 10 µs units since 2015-01-01 00:00:00 UTC. An
  autopilot drops a signed message whose timestamp is not above the last one it
  had from the same (link id, system, component), so a restarted agent must not
  start below where it stopped. pymavlink starts from the wall clock, which a
  companion computer without a real-time clock can set back at boot: the link
  records the timestamp it has reached in ``<key file>.timestamp`` every
  ``TIMESTAMP_SAVE_S`` and on close, and starts from the later of the wall clock
  and the record plus ``TIMESTAMP_SAVE_S``. The record is a convenience: where it
  cannot be written the agent warns and relies on the wall clock.
"""

from __future__ import annotations

import logging
import os
import stat
import time
from dataclasses import dataclass, field
from pathlib import Path

_log = logging.getLogger(__name__)

KEY_BYTES = 32
"""MAVLink 2's secret key length (SETUP_SIGNING.secret_key)."""
EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC, MAVLink's signing epoch, in Unix seconds."""
TICKS_PER_S = 100_000
"""Signing timestamp units per second (10 µs each)."""
TIMESTAMP_SAVE_S = 10.0
"""How often the link records its timestamp, and the margin a restart adds [s]."""
LINK_ID = 0
"""The agent's signing link id: one link per agent process."""


class SigningKeyError(ValueError):
    """The signing key file cannot be used (the message says why)."""


def load_key(path: Path) -> bytes:
    """The 32-byte key in ``path``.

    Raises:
        SigningKeyError: the file is missing or unreadable, is not 32 bytes, or
            can be read by group or others.
    """
    try:
        mode = path.stat().st_mode
        data = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(
            f"cannot read the signing key {path}: {exc.strerror or exc}"
        ) from None
    if not stat.S_ISREG(mode):
        raise SigningKeyError(f"the signing key {path} is not a regular file")
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(
            f"the signing key {path} is accessible by group or others (mode "
            f"{stat.S_IMODE(mode):03o}): chmod 600 it"
        )
    if len(data) != KEY_BYTES:
        raise SigningKeyError(
            f"the signing key {path} holds {len(data)} bytes, not {KEY_BYTES} raw "
            "bytes (make one with: head -c 32 /dev/urandom > FILE)"
        )
    return data


def timestamp_at(unix_s: float) -> int:
    """MAVLink's signing timestamp of a Unix time (10 µs units since 2015)."""
    return max(0, int((unix_s - EPOCH_UNIX_S) * TICKS_PER_S))


@dataclass(frozen=True)
class SigningConfig:
    """How the link signs (``LinkConfig.signing``)."""

    key: bytes = field(repr=False)
    """The 32-byte secret key."""
    install: bool = False
    """Send SETUP_SIGNING with the key to the autopilot (else it is provisioned)."""
    timestamp_path: Path | None = None
    """Where the timestamp is recorded across restarts (None: nowhere)."""

    def __post_init__(self) -> None:
        if len(self.key) != KEY_BYTES:
            raise ValueError(f"a signing key is {KEY_BYTES} bytes")

    @classmethod
    def from_file(cls, path: Path, install: bool = False) -> SigningConfig:
        """The key of ``path`` (``load_key``), its record beside it."""
        return cls(load_key(path), install, path.with_name(path.name + ".timestamp"))


class TimestampRecord:
    """The signing timestamp a link reached, kept in a file across restarts."""

    def __init__(self, path: Path | None) -> None:
        self._path = path
        self._warned = False
        self._saved_s = -1.0e9

    def initial(self, unix_s: float | None = None) -> int:
        """Where a new link starts: the wall clock, or past the record."""
        now = timestamp_at(time.time() if unix_s is None else unix_s)
        recorded = self._read()
        if recorded is None:
            return now
        return max(now, recorded + int(TIMESTAMP_SAVE_S * TICKS_PER_S))

    def _read(self) -> int | None:
        if self._path is None:
            return None
        try:
            return int(self._path.read_text().strip())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            _log.warning("signing timestamp record %s unreadable: %s", self._path, exc)
            return None

    def save(self, timestamp: int, now_s: float, force: bool = False) -> None:
        """Record ``timestamp`` (at most every ``TIMESTAMP_SAVE_S`` unless
        ``force``); a failure is a warning, once."""
        if self._path is None or (
            not force and now_s - self._saved_s < TIMESTAMP_SAVE_S
        ):
            return
        self._saved_s = now_s
        temporary = self._path.with_name(self._path.name + ".new")
        try:
            fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(f"{timestamp}\n")
            os.replace(temporary, self._path)
        except OSError as exc:
            if not self._warned:
                self._warned = True
                _log.warning(
                    "cannot record the signing timestamp in %s (%s): a restart "
                    "starts from the wall clock",
                    self._path,
                    exc,
                )
