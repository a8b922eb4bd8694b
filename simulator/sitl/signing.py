"""MAVLink 2 signing as ArduCopter does it: the key file, and what is taken unsigned.

What the SITL imitates (ArduPilot's ``libraries/GCS_MAVLink/GCS_Signing.cpp``,
Copter 4.7, checked against the SITL binary by the reference tests):

- a key comes from SETUP_SIGNING (refused while armed: "ERROR: Won't setup
  signing when armed"), or here also from ``--signing-key FILE`` at start; an
  all-zero key with timestamp 0 switches signing off. ArduCopter keeps the key in
  its storage; the SITL keeps it in memory for the life of the process;
- with a key, everything the vehicle sends is signed, on every port;
- with a key, an incoming message without a valid signature (unsigned, another
  key, a replayed timestamp) is dropped, except on SERIAL0 (ArduPilot's channel
  0, "assumed to be secure channel", USB on a flight controller; TCP
  ``5760 + 10 i`` on SITL), which takes everything, and except RADIO_STATUS and
  RADIO (a telemetry radio's own reports, which radios do not sign) on any port.

The key file is the agent's format (``vehicle_agent``'s ``--mavlink-signing-key``):
exactly 32 raw bytes, not readable by group or others.

Leaf module: stdlib only.
"""

from __future__ import annotations

import stat
import time
from pathlib import Path

__all__ = [
    "KEY_BYTES",
    "UNSIGNED_ACCEPTED",
    "accepts_unsigned",
    "load_key",
    "timestamp_now",
]

KEY_BYTES = 32
"""SETUP_SIGNING.secret_key's length."""
UNSIGNED_ACCEPTED = frozenset({109, 166})
"""RADIO_STATUS (109) and RADIO (166): taken unsigned on every port
(``GCS_Signing.cpp`` ``accept_list``)."""
SECURE_SERIAL = 0
"""The serial port that takes unsigned messages (ArduPilot's channel 0)."""
_EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC: the signing timestamp's epoch."""


def load_key(path: Path) -> bytes:
    """The 32-byte key in ``path``.

    Raises:
        ValueError: the file is unreadable, not 32 bytes, or readable by group or
            others (the message says which).
    """
    try:
        mode = path.stat().st_mode
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc.strerror or exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ValueError(
            f"{path} is accessible by group or others "
            f"(mode {stat.S_IMODE(mode):03o}): chmod 600 it"
        )
    if len(data) != KEY_BYTES:
        raise ValueError(f"{path} holds {len(data)} bytes, not {KEY_BYTES} raw bytes")
    return data


def accepts_unsigned(serial: int, msg_id: int) -> bool:
    """Whether a keyed vehicle takes message ``msg_id`` without a valid signature
    on serial port ``serial``."""
    return serial == SECURE_SERIAL or msg_id in UNSIGNED_ACCEPTED


def timestamp_now() -> int:
    """The signing timestamp of the wall clock (10 µs units since 2015)."""
    return max(0, int((time.time() - _EPOCH_UNIX_S) * 100_000))
