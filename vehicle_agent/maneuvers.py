"""Autopilot manoeuvres the agent starts by itself, run off its loop thread.

A failsafe that lands or returns a vehicle with a flight controller of its own
(ArduCopter) does it by switching the autopilot's mode, which means sending a
command and waiting for its acknowledgement: too slow for the 50 Hz loop, which
must keep ticking. ``ManeuverRunner`` runs those blocking calls, in order, on one
worker thread per agent, and hands their results back to the loop, which reports
them as events. Operator commands do not come here: they run on the command
thread and answer the ground station with the result themselves.
"""

import logging
import queue
import threading
from collections.abc import Callable

from vehicle_agent.backends.base import CommandResult

_log = logging.getLogger(__name__)

Maneuver = Callable[[], CommandResult]


class ManeuverRunner:
    """One worker thread that runs manoeuvres in order and keeps their results."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._queue: queue.Queue[tuple[str, Maneuver] | None] = queue.Queue()
        self._results: list[tuple[str, CommandResult]] = []
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self, label: str, maneuver: Maneuver) -> None:
        """Queue ``maneuver`` (run after those already queued)."""
        with self._lock:
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._work, name=f"{self._name}-maneuvers", daemon=True
                )
                self._thread.start()
        self._queue.put((label, maneuver))

    def take_results(self) -> list[tuple[str, CommandResult]]:
        """The results since the last call, oldest first."""
        with self._lock:
            results, self._results = self._results, []
            return results

    def close(self) -> None:
        """Stop the worker after what is queued."""
        self._queue.put(None)

    def _work(self) -> None:
        while (item := self._queue.get()) is not None:
            label, maneuver = item
            try:
                result = maneuver()
            except Exception as exc:  # a backend bug must not kill the thread
                _log.exception("%s: %s failed", self._name, label)
                result = CommandResult(False, f"{type(exc).__name__}: {exc}")
            with self._lock:
                self._results.append((label, result))
