"""``Idempotency-Key`` for ``POST /api/v1/missions``.

(draft-ietf-httpapi-idempotency-key-header)

A retried request with the same key and the same body gets the first response
again, without starting a second mission; the same key with another body is
refused with 422; a request whose key is being processed waits for it. Keys are
kept for ``TTL_S`` and at most ``MAX_KEYS`` of them.
"""

import hashlib
import json
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

TTL_S = 24 * 3600.0
MAX_KEYS = 1000
MAX_KEY_LENGTH = 255


class KeyReused(ValueError):
    """The key was used before for a different request."""


@dataclass(frozen=True)
class Stored:
    fingerprint: str
    status_code: int
    body: dict[str, Any]
    at_s: float


def fingerprint(body: Any) -> str:
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def valid_key(key: str) -> bool:
    return 0 < len(key) <= MAX_KEY_LENGTH and key.isascii() and key.isprintable()


class IdempotencyStore:
    def __init__(self, ttl_s: float = TTL_S, max_keys: int = MAX_KEYS) -> None:
        self._ttl_s = ttl_s
        self._max_keys = max_keys
        self._stored: OrderedDict[str, Stored] = OrderedDict()
        self.lock = threading.Lock()
        """Held while a keyed request is processed: a retry racing the first
        waits for it instead of starting a second mission."""

    def lookup(self, key: str, print_: str) -> Stored | None:
        """The stored response for ``key`` (caller holds ``lock``).

        Raises:
            KeyReused: ``key`` was stored for a different request.
        """
        self._expire()
        stored = self._stored.get(key)
        if stored is None:
            return None
        if stored.fingerprint != print_:
            raise KeyReused(f"Idempotency-Key {key!r} was used for a different request")
        return stored

    def store(
        self, key: str, print_: str, status_code: int, body: dict[str, Any]
    ) -> None:
        self._stored[key] = Stored(print_, status_code, body, time.monotonic())
        self._stored.move_to_end(key)
        while len(self._stored) > self._max_keys:
            self._stored.popitem(last=False)

    def _expire(self) -> None:
        now = time.monotonic()
        while self._stored:
            key, first = next(iter(self._stored.items()))
            if now - first.at_s <= self._ttl_s:
                return
            del self._stored[key]
