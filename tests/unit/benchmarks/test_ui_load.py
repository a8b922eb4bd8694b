"""The UI load bench's verdict and frame figures (the runs themselves need
Chromium and minutes: ``groundstation bench ui``, make bench)."""

import pytest

from groundstation.benchmarks.ui_load import RunResult, within


def test_within_ten_percent_or_under_the_floor() -> None:
    assert within(0.02, 0.0219, floor=0.01) is True
    assert within(0.02, 0.0221, floor=0.01) is False
    assert (
        within(0.001, 0.009, floor=0.01) is True
    )  # both under 1 %: no verdict of ratios
    assert within(None, 0.5, floor=0.01) is None


def test_frame_summary() -> None:
    run = RunResult(
        tabs=3,
        deadline_miss_ratio=0.0,
        replan_ms_p99=9.0,
        replan_ms_p50=5.0,
        ticks=900,
        frame_ms=[16.0, 17.0, 18.0, 100.0],
    )
    summary = run.frame_summary()
    assert summary["frame_ms_p50"] == pytest.approx(17.5)
    assert summary["fps_p50"] == pytest.approx(1000.0 / 17.5)
    assert RunResult(0, None, None, None, None).frame_summary()["frame_ms_p50"] is None
