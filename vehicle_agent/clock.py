"""Time sources for the agent: the real monotonic clock and a manual one for tests.

Every timer of the agent (setpoint age, failsafe timeouts, take-off ramps) reads an
injected ``Clock`` instead of ``time.monotonic``, so tests drive virtual time
tick by tick (Skybrush's autojump-clock idea, without trio).
"""

import threading
import time
from typing import Protocol


class Clock(Protocol):
    """A monotonic time source plus the wall clock used to stamp messages."""

    def monotonic_s(self) -> float:
        """Seconds on a clock that never goes backwards."""
        ...

    def wall_s(self) -> float:
        """Seconds since the Unix epoch, for message stamps."""
        ...


class MonotonicClock:
    """The process's real clocks."""

    def monotonic_s(self) -> float:
        return time.monotonic()

    def wall_s(self) -> float:
        return time.time()


class ManualClock:
    """A clock that moves only when told to; thread-safe."""

    def __init__(self, start_s: float = 0.0, wall_epoch_s: float = 1.7e9) -> None:
        self._now_s = start_s
        self._wall_offset_s = wall_epoch_s - start_s
        self._lock = threading.Lock()

    def monotonic_s(self) -> float:
        with self._lock:
            return self._now_s

    def wall_s(self) -> float:
        with self._lock:
            return self._now_s + self._wall_offset_s

    def advance(self, dt_s: float) -> None:
        """Move time forward by ``dt_s`` seconds (negative steps are refused)."""
        if dt_s < 0.0:
            raise ValueError(f"a clock does not go backwards (dt_s={dt_s})")
        with self._lock:
            self._now_s += dt_s
