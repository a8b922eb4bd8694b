"""The replay's Zenoh session: the only module of ``groundstation.recording`` that
imports zenoh (STYLE §8). Opened with the config every program builds."""

import time
from typing import Any

import zenoh

from groundstation.protocol.keys import Keys
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.protocol.zenoh_config import zenoh_config

LIVENESS_TIMEOUT_S = 1.0
"""How long one liveliness query waits for answers [s]."""


class SessionError(RuntimeError):
    """The Zenoh session could not be opened."""


class ReplaySession:
    def __init__(self, endpoints: ZenohEndpoints) -> None:
        """Raises SessionError when Zenoh refuses the session."""
        try:
            self._session = zenoh.open(zenoh_config(endpoints))
        except zenoh.ZError as exc:
            raise SessionError(str(exc)) from exc
        self._publishers: dict[str, Any] = {}

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait until the session reaches a router or a peer (a query sent before
        that hears nobody, and the first puts would go nowhere)."""
        deadline_s = time.monotonic() + timeout_s
        info = self._session.info
        while True:
            if list(info.routers_zid()) or list(info.peers_zid()):
                return True
            if time.monotonic() >= deadline_s:
                return False
            time.sleep(0.05)

    def live_tokens(self, keys: Keys, window_s: float) -> list[str]:
        """Keys of the liveliness tokens (agents, planner) alive in the namespace.

        Asked again for ``window_s``: a session that has just reached its router
        hears nobody for a moment, until Zenoh has connected it to the peers too.
        The window also lets the replay's first puts find their subscribers.
        """
        deadline_s = time.monotonic() + window_s
        while True:
            found: list[str] = []
            for key in (keys.all_alive, keys.planner_alive):
                liveliness = self._session.liveliness()
                for reply in liveliness.get(key, timeout=LIVENESS_TIMEOUT_S):
                    if reply.ok is not None:
                        found.append(str(reply.ok.key_expr))
            if found or time.monotonic() >= deadline_s:
                return sorted(found)
            time.sleep(0.1)

    def put(self, key: str, payload: bytes) -> None:
        publisher = self._publishers.get(key)
        if publisher is None:
            publisher = self._publishers[key] = self._session.declare_publisher(key)
        publisher.put(payload)

    def close(self) -> None:
        for publisher in self._publishers.values():
            publisher.undeclare()
        self._publishers.clear()
        self._session.close()
