"""What a mission did, kept for its report: positions while running, replan times.

Samples are taken by the planner loop at each running tick from the same
latency-compensated states the planner saw. Memory is bounded (one hour at 15 Hz).
"""

import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

_MAX_SAMPLES = 15 * 3600


@dataclass(frozen=True)
class RecordedRun:
    mission_id: str
    vehicles: list[str]
    times_s: np.ndarray
    """(T,) loop-clock time of each complete sample."""
    positions_m: np.ndarray
    """(T, M, 2) horizontal positions of the mission vehicles, ``vehicles`` order."""
    replan_ms: np.ndarray
    """(R,) every replan's duration, including ticks with fewer vehicles."""
    running_since_s: float | None
    replan_samples: np.ndarray = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64)
    )
    """(R,) every replan's N (below the configured N when the budget cut it)."""


class MissionRecorder:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._mission_id = ""
        self._vehicles: list[str] = []
        self._times: deque[float] = deque(maxlen=_MAX_SAMPLES)
        self._positions: deque[np.ndarray] = deque(maxlen=_MAX_SAMPLES)
        self._replan_ms: deque[float] = deque(maxlen=_MAX_SAMPLES)
        self._replan_samples: deque[int] = deque(maxlen=_MAX_SAMPLES)
        self._running_since_s: float | None = None

    def begin(self, mission_id: str, vehicles: list[str]) -> None:
        with self._lock:
            self._mission_id = mission_id
            self._vehicles = list(vehicles)
            self._times.clear()
            self._positions.clear()
            self._replan_ms.clear()
            self._replan_samples.clear()
            self._running_since_s = None

    def running(self, now_s: float) -> None:
        with self._lock:
            self._running_since_s = now_s

    def sample(
        self,
        now_s: float,
        members: list[str],
        positions_m: np.ndarray,
        replan_ms: float,
        num_samples: int = 0,
    ) -> None:
        with self._lock:
            self._replan_ms.append(replan_ms)
            self._replan_samples.append(num_samples)
            if members != self._vehicles:
                return
            self._times.append(now_s)
            self._positions.append(np.array(positions_m, dtype=float, copy=True))

    def snapshot(self) -> RecordedRun:
        with self._lock:
            count = len(self._times)
            m = len(self._vehicles)
            return RecordedRun(
                mission_id=self._mission_id,
                vehicles=list(self._vehicles),
                times_s=np.array(self._times, dtype=float),
                positions_m=(
                    np.stack(list(self._positions)) if count else np.zeros((0, m, 2))
                ),
                replan_ms=np.array(self._replan_ms, dtype=float),
                running_since_s=self._running_since_s,
                replan_samples=np.array(self._replan_samples, dtype=np.int64),
            )
