"""SampleBudget: as many samples per replan as the tick's deadline allows.

A ground station sharing its CPU with other work (simulated vehicles, a browser,
another planner) must not miss its 15 Hz deadline because a replan got slower. The
budget models a tick as ``overhead_s + samples * per_sample_s`` from the ticks it
has seen (exponentially weighted) and gives the next replan the most samples that
keep the predicted tick within ``target_fraction`` of the period, between
``min_fraction`` and all of the planner's configured N. It cuts at once when ticks
get slower and grows by at most ``growth`` per tick, so one fast tick does not
overshoot. With no observation yet it grants the full N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SampleBudgetConfig:
    """Tunables of the sample budget."""

    target_fraction: float = 0.5
    """Predicted tick work as a fraction of the period [1]."""
    min_fraction: float = 0.1
    """Fewest samples, as a fraction of the configured N [1]."""
    growth: float = 1.25
    """Largest increase of the sample count from one tick to the next [ratio]."""
    smoothing: float = 0.3
    """Weight of the newest tick in the running estimates [1]."""

    def __post_init__(self) -> None:
        if not 0.0 < self.target_fraction <= 1.0:
            raise ValueError("target_fraction must be in (0, 1]")
        if not 0.0 < self.min_fraction <= 1.0:
            raise ValueError("min_fraction must be in (0, 1]")
        if not (math.isfinite(self.growth) and self.growth >= 1.0):
            raise ValueError("growth must be >= 1")
        if not 0.0 < self.smoothing <= 1.0:
            raise ValueError("smoothing must be in (0, 1]")


class SampleBudget:
    """Chooses each replan's N from the measured cost of the previous ticks."""

    def __init__(self, period_s: float, config: SampleBudgetConfig | None = None):
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError("period_s must be > 0")
        self._period_s = period_s
        self._config = config or SampleBudgetConfig()
        self._per_sample_s: float | None = None
        self._overhead_s = 0.0
        self._last: int | None = None

    def reset(self) -> None:
        """Forget the estimates (a new planner: another M or scenario)."""
        self._per_sample_s = None
        self._overhead_s = 0.0
        self._last = None

    def next_samples(self, max_samples: int) -> int:
        """N for the next replan, 1 .. max_samples."""
        cfg = self._config
        floor = max(1, min(max_samples, math.ceil(cfg.min_fraction * max_samples)))
        if self._per_sample_s is None or self._per_sample_s <= 0.0:
            n = max_samples
        else:
            room_s = cfg.target_fraction * self._period_s - self._overhead_s
            n = int(room_s / self._per_sample_s) if room_s > 0.0 else floor
        if self._last is not None:
            n = min(n, math.ceil(self._last * cfg.growth))
        n = max(floor, min(max_samples, n))
        self._last = n
        return n

    def observe(self, samples: int, plan_s: float, tick_s: float) -> None:
        """Record one tick: its N, the replan's time and the whole tick's work [s]."""
        if samples < 1 or not (math.isfinite(plan_s) and math.isfinite(tick_s)):
            return
        a = self._config.smoothing
        per_sample = max(plan_s, 0.0) / samples
        overhead = max(tick_s - plan_s, 0.0)
        if self._per_sample_s is None:
            self._per_sample_s = per_sample
            self._overhead_s = overhead
        else:
            self._per_sample_s += a * (per_sample - self._per_sample_s)
            self._overhead_s += a * (overhead - self._overhead_s)
