"""The 15 Hz loop's schedule, deadline accounting and resilience, on virtual time."""

from groundstation.mission.clock import ManualClock
from groundstation.mission.control import TickReport
from groundstation.mission.runner import PlannerLoop


class ScriptedControl:
    """Ticks that take a scripted amount of virtual time; one raises."""

    def __init__(self, clock: ManualClock, durations_s: list[float]) -> None:
        self.clock = clock
        self.durations_s = durations_s
        self.starts: list[float] = []
        self.published = 0

    def tick(self, now_s: float):
        self.starts.append(now_s)
        duration = self.durations_s[len(self.starts) - 1]
        if duration < 0:
            raise RuntimeError("boom")
        self.clock.advance(duration)
        return TickReport(duration * 1e3, 10.0, 1.0, 100, 15, 3)

    def publish_stats(self, report, interval_ms, misses, jitter_ms) -> None:
        self.published += 1


def test_ticks_on_a_fixed_grid_and_counts_overruns():
    clock = ManualClock(0.0)
    period = 1 / 15
    control = ScriptedControl(clock, [0.01, 0.01, 0.2, 0.01, -1, 0.01])
    loop = PlannerLoop(control, rate_hz=15, clock=clock)
    loop.run(max_ticks=6)
    starts = control.starts
    # the first two ticks sit on the grid
    assert abs(starts[1] - period) < 1e-9
    # the 0.2 s tick overran: the loop skips the lost slots instead of bursting
    assert starts[3] - starts[2] >= 0.2
    assert abs((starts[3] / period) - round(starts[3] / period)) < 1e-6
    stats = loop.stats()
    assert stats.ticks == 6
    assert stats.deadline_misses == 2  # the overrun and the tick that raised
    assert stats.running_ticks == 5
    assert control.published == 5
    assert stats.replan_ms_p50 == 10.0


def test_rate_is_validated():
    import pytest

    with pytest.raises(ValueError, match="rate_hz"):
        PlannerLoop(ScriptedControl(ManualClock(), []), rate_hz=0.0)
