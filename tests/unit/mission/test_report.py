"""The mission summary, and each scenario's own metrics, on hand-made runs."""

import numpy as np
import pytest

from groundstation.mission.recorder import RecordedRun
from groundstation.mission.report import LoopCounters, build_report
from groundstation.scenarios import get_scenario


def run(positions) -> RecordedRun:
    p = np.asarray(positions, dtype=float)
    return RecordedRun(
        "m",
        [f"v{i}" for i in range(p.shape[1])],
        np.arange(p.shape[0]) / 15,
        p,
        np.ones(3),
        0.0,
    )


def metrics(name: str, positions) -> dict:
    scenario = get_scenario(name)
    r = run(positions)
    params = scenario.default_params(len(r.vehicles))
    return scenario.metrics(params, r.vehicles, r.positions_m)


def test_mouse_inside_the_cats_and_outside():
    cats = [(5, 0), (0, 5), (-5, 0), (0, -5)]
    inside = [[*cats, (0, 0)]]
    outside = [[*cats, (10, 0)]]
    m = metrics("cat_mouse", inside + outside)
    assert m["mouse_inside_fraction"] == 0.5
    assert m["mean_cat_mouse_distance_m"] > 5.0


def test_drunken_route_through_the_gap_or_around():
    gap = [[(x, -4.7)] for x in np.linspace(0, 20, 40)]
    around = [[(x, 7.0)] for x in np.linspace(0, 20, 40)]
    assert metrics("drunken", gap)["route"] == "gap"
    assert metrics("drunken", around)["route"] == "around"
    assert metrics("drunken", gap)["final_distance_to_target_m"] < 5


def test_the_summary_counts_the_missions_own_ticks_and_keeps_its_metrics():
    ring = [
        [(7 * np.cos(a + t), 7 * np.sin(a + t)) for a in np.linspace(0, 6, 4)]
        for t in np.linspace(0, 1, 30)
    ]
    loop = LoopCounters(ticks=150, deadline_misses=3).since(
        LoopCounters(ticks=50, deadline_misses=1)
    )
    report = build_report(
        run(ring),
        loop,
        {},
        [],
        extra={"scenario": "holding"},
        scenario_metrics={"x": 1},
    )
    assert report["ticks"] == 100
    assert report["deadline_misses"] == 2
    assert report["deadline_miss_ratio"] == 0.02
    assert report["radius_mean_m"] == pytest.approx(7.0)
    assert report["x"] == 1
    assert "ticks" not in build_report(run(ring), None, {}, [])
