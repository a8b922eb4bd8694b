"""Clocks for periodic logic: the real monotonic one and a manual one for tests."""

import threading
import time
from typing import Protocol


class Clock(Protocol):
    """Monotonic seconds and a way to wait until a point in that time."""

    def now_s(self) -> float: ...

    def sleep_until(self, deadline_s: float, stop: threading.Event) -> None:
        """Return at ``deadline_s`` or as soon as ``stop`` is set."""
        ...


class MonotonicClock:
    def now_s(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline_s: float, stop: threading.Event) -> None:
        delay_s = deadline_s - time.monotonic()
        if delay_s > 0.0:
            stop.wait(delay_s)


class ManualClock:
    """Virtual time: ``sleep_until`` jumps straight to the deadline."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._now_s = start_s

    def now_s(self) -> float:
        return self._now_s

    def advance(self, duration_s: float) -> None:
        self._now_s += duration_s

    def sleep_until(self, deadline_s: float, stop: threading.Event) -> None:
        self._now_s = max(self._now_s, deadline_s)
