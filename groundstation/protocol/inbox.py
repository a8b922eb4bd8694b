"""Receive-side helpers shared by every subscriber of the protocol.

Zenoh runs callbacks on its own threads; a callback must never block. The pattern
used everywhere is: decode in the callback (microseconds), store the newest value
under a lock, count rejections by reason, and let the owner's loop read the latest
values at its own rate. Pure standard library.
"""

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Generic, TypeVar

import msgspec

from groundstation.protocol.codec import DecodeError, decode

T = TypeVar("T", bound=msgspec.Struct)

_log = logging.getLogger(__name__)


class Received(msgspec.Struct, Generic[T], frozen=True):
    """A decoded message and the receiver's monotonic time of arrival."""

    message: T
    received_monotonic_s: float


class LatestByKey(Generic[T]):
    """Newest decoded message per key, filled from Zenoh callbacks.

    ``offer(key, payload)`` is safe to call from any thread and never raises: a
    payload that fails to decode is counted under its failure reason and logged
    (rate-limited), and the previous good value is kept.
    """

    def __init__(
        self,
        message_type: type[T],
        clock: Callable[[], float] = time.monotonic,
        key_of: Callable[[str, T], str | None] | None = None,
    ) -> None:
        self._type = message_type
        self._clock = clock
        self._key_of = key_of
        self._lock = threading.Lock()
        self._latest: dict[str, Received[T]] = {}
        self._rejected: Counter[str] = Counter()
        self._accepted = 0
        self._last_log_s = -1.0e9

    def offer(self, key: str, payload: bytes) -> T | None:
        """Decode ``payload`` and store it under ``key``; None when rejected."""
        try:
            message = decode(payload, self._type)
        except DecodeError as exc:
            self._reject(key, exc.failure.value, exc.detail)
            return None
        try:
            store_key = key if self._key_of is None else self._key_of(key, message)
        except Exception as exc:
            self._reject(key, "mismatched_key", f"key_of raised {exc!r}")
            return None
        if store_key is None:
            self._reject(key, "mismatched_key", "payload does not belong to key")
            return None
        entry = Received(message, self._clock())
        with self._lock:
            self._latest[store_key] = entry
            self._accepted += 1
        return message

    def _reject(self, key: str, reason: str, detail: str) -> None:
        with self._lock:
            self._rejected[reason] += 1
            now = self._clock()
            should_log = now - self._last_log_s > 1.0
            if should_log:
                self._last_log_s = now
        if should_log:
            _log.warning(
                "rejected %s on %s: %s: %s", self._type.__name__, key, reason, detail
            )

    def snapshot(self) -> dict[str, Received[T]]:
        """A copy of the newest entry per key."""
        with self._lock:
            return dict(self._latest)

    def get(self, key: str) -> Received[T] | None:
        with self._lock:
            return self._latest.get(key)

    def discard(self, key: str) -> None:
        with self._lock:
            self._latest.pop(key, None)

    @property
    def accepted(self) -> int:
        with self._lock:
            return self._accepted

    @property
    def rejected(self) -> dict[str, int]:
        """Rejections so far, by reason (``oversized``, ``invalid``, ...)."""
        with self._lock:
            return dict(self._rejected)
