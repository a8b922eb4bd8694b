"""The mission summary, and each scenario's own metrics, on hand-made runs."""

import numpy as np
import pytest

from groundstation.mission.lifecycle import Mission
from groundstation.mission.recorder import RecordedRun
from groundstation.mission.report import LoopCounters, build_report, mission_summary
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


def test_a_holding_missions_summary_judges_the_ring_after_it_formed():
    """The ring metrics of the summary are the last REPORT_WINDOW_S seconds'; the
    holding pattern's own (over the whole run) do not replace them."""
    sc = get_scenario("holding")
    ids = ["v0", "v1", "v2"]
    mission = Mission("m-0000000001", sc, sc.default_params(3), ids, {}, sc.roles(ids))
    rate_hz = 15
    t = np.arange(60 * rate_hz) / rate_hz
    # 30 s bunched on one side at 4 m, then 30 s evenly spaced at 7 m
    bunched = t < 30.0
    offsets = np.where(bunched[:, None], [0.0, 0.3, 0.6], [0.0, 2.094, 4.189])
    radius = np.where(bunched, 4.0, 7.0)[:, None]
    angle = 0.3 * t[:, None] + offsets
    positions = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
    r = RecordedRun("m-0000000001", ids, t, positions, np.ones(3), 0.0)
    report = mission_summary(mission, r, None, {}, [])
    whole = sc.metrics(mission.params, ids, positions)
    assert whole["angular_gap_cv"] > 0.4  # the bunched half counts over the run
    assert report["angular_gap_cv"] == pytest.approx(0.0, abs=1e-3)
    assert report["radius_mean_m"] == pytest.approx(7.0)
    assert report["radius_std_m"] == pytest.approx(0.0, abs=1e-9)
