"""Scenario metrics of the mission report, on hand-made runs."""

import numpy as np

from groundstation.mission.recorder import RecordedRun
from groundstation.mission.report import scenario_metrics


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


def test_mouse_inside_the_cats_and_outside():
    cats = [(5, 0), (0, 5), (-5, 0), (0, -5)]
    inside = [[*cats, (0, 0)]]
    outside = [[*cats, (10, 0)]]
    m = scenario_metrics("cat_mouse", run(inside + outside))
    assert m["mouse_inside_fraction"] == 0.5
    assert m["mean_cat_mouse_distance_m"] > 5.0


def test_drunken_route_through_the_gap_or_around():
    gap = [[(x, -4.7)] for x in np.linspace(0, 20, 40)]
    around = [[(x, 7.0)] for x in np.linspace(0, 20, 40)]
    assert scenario_metrics("drunken", run(gap))["route"] == "gap"
    assert scenario_metrics("drunken", run(around))["route"] == "around"
    assert scenario_metrics("drunken", run(gap))["final_distance_to_target_m"] < 5
    assert scenario_metrics("holding", run(gap)) == {}
