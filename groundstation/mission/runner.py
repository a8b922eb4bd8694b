"""The planner loop: mission control ticked at 15 Hz on its own clock.

Ticks are scheduled on an absolute grid (``t0 + k·period``) so they do not drift.
A tick whose work ends after the next tick's scheduled start is a deadline miss;
the loop then skips the lost slots instead of bursting to catch up. Jitter is the
lateness of each tick's start against its slot.
"""

import logging
import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

from groundstation.mission.clock import Clock, MonotonicClock
from groundstation.mission.control import MissionControl
from groundstation.mission.report import LoopCounters

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LoopStats:
    ticks: int
    running_ticks: int
    deadline_misses: int
    jitter_ms_p50: float
    jitter_ms_p99: float
    replan_ms_p50: float
    replan_ms_p99: float

    @property
    def deadline_miss_ratio(self) -> float:
        return self.deadline_misses / self.ticks if self.ticks else 0.0


class PlannerLoop:
    def __init__(
        self, control: MissionControl, rate_hz: float = 15.0, clock: Clock | None = None
    ) -> None:
        if not 0.1 <= rate_hz <= 200.0:
            raise ValueError("rate_hz must be within [0.1, 200]")
        self._control = control
        self.period_s = 1.0 / rate_hz
        self._clock = clock or MonotonicClock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._ticks = 0
        self._running_ticks = 0
        self._misses = 0
        self._jitter_ms: deque[float] = deque(maxlen=9000)
        self._replan_ms: deque[float] = deque(maxlen=9000)

    def start(self) -> None:
        self._thread = threading.Thread(
            target=self.run, name="planner-loop", daemon=True
        )
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def run(self, max_ticks: int | None = None) -> None:
        """Tick until stopped (or ``max_ticks``, for tests with a manual clock)."""
        slot_s = self._clock.now_s()
        last_start_s = slot_s
        while not self._stop.is_set():
            if max_ticks is not None and self._ticks >= max_ticks:
                return
            self._clock.sleep_until(slot_s, self._stop)
            if self._stop.is_set():
                return
            start_s = self._clock.now_s()
            jitter_ms = max(0.0, (start_s - slot_s) * 1e3)
            interval_ms = (start_s - last_start_s) * 1e3
            last_start_s = start_s
            try:
                report = self._control.tick(start_s)
            except Exception:
                # A tick that raises must not kill the loop: agents would land
                # only after their timeouts. Log it and count it as a miss.
                _log.exception("planner tick failed")
                report = None
                with self._lock:
                    self._misses += 1
            end_s = self._clock.now_s()
            slot_s += self.period_s
            missed = end_s > slot_s
            if missed:
                lost = int((end_s - slot_s) // self.period_s) + 1
                slot_s += lost * self.period_s
            with self._lock:
                self._ticks += 1
                self._jitter_ms.append(jitter_ms)
                if report is not None:
                    self._running_ticks += 1
                    self._replan_ms.append(report.replan_ms)
                if missed:
                    self._misses += 1
                    misses = self._misses
                else:
                    misses = self._misses
            if missed:
                _log.warning("tick overran: %.1f ms", (end_s - start_s) * 1e3)
            if report is not None:
                self._control.publish_stats(report, interval_ms, misses, jitter_ms)

    def counters(self) -> LoopCounters:
        """Ticks and misses so far (cheap: no percentiles but the jitter's)."""
        s = self.stats()
        return LoopCounters(
            ticks=s.ticks,
            deadline_misses=s.deadline_misses,
            jitter_ms_p50=s.jitter_ms_p50,
            jitter_ms_p99=s.jitter_ms_p99,
        )

    def stats(self) -> LoopStats:
        with self._lock:
            jitter = np.array(self._jitter_ms) if self._jitter_ms else np.zeros(1)
            replan = np.array(self._replan_ms) if self._replan_ms else np.zeros(1)
            return LoopStats(
                ticks=self._ticks,
                running_ticks=self._running_ticks,
                deadline_misses=self._misses,
                jitter_ms_p50=float(np.percentile(jitter, 50)),
                jitter_ms_p99=float(np.percentile(jitter, 99)),
                replan_ms_p50=float(np.percentile(replan, 50)),
                replan_ms_p99=float(np.percentile(replan, 99)),
            )
