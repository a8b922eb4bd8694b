"""``groundstation bench scenarios``: CLI, JSON, classifiers, one closed loop."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from groundstation.benchmarks.point_mass import fly_point_masses
from groundstation.benchmarks.scenario_checks import QUICK
from groundstation.benchmarks.scenario_verdicts import (
    classify_route,
    classify_surround,
    is_ring,
)
from groundstation.benchmarks.scenarios_bench import budget_from, main, parser
from groundstation.cli import _parser as cli_parser
from groundstation.planner.costs import DrunkenQuadrotorParams
from groundstation.scenarios.holding import (
    holding_pattern_config,
    holding_pattern_params,
    takeoff_layout_m,
)


def test_the_cli_routes_bench_scenarios_and_parses_its_options() -> None:
    args = cli_parser().parse_args(["bench", "scenarios", "--quick", "--no-sim"])
    assert args.what == "scenarios"
    assert args.rest == ["--quick", "--no-sim"]
    opts = parser().parse_args(
        ["--checks", "ring,drunken", "--seeds", "3,4", "--duration", "12", "--quick"]
    )
    budget = budget_from(opts)
    assert budget.seeds == (3, 4)
    assert budget.drunken_seeds == (3, 4)
    assert budget.ring_s == 12.0
    assert budget.window_s == 6.0
    assert budget.ring_vehicles == QUICK.ring_vehicles


def test_an_unknown_check_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--checks", "tag"]) == 2
    assert "unknown check" in capsys.readouterr().err


def test_a_tiny_run_writes_json_with_every_check_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scenarios.json"
    code = main(
        [
            "--checks",
            "drunken,cat_mouse",
            "--seeds",
            "0",
            "--duration",
            "2",
            "--no-sim",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "drunken" in text
    assert "cat_mouse" in text
    report = json.loads(out.read_text())
    assert set(report) >= {"argv", "quick", "budget", "passed", "wall_s", "checks"}
    assert [c["name"] for c in report["checks"]] == ["drunken", "cat_mouse"]
    for check in report["checks"]:
        assert set(check) >= {
            "name",
            "model",
            "expectation",
            "parameters",
            "seeds",
            "cases",
            "passed",
            "summary",
        }
        assert check["seeds"] == [0]
        assert isinstance(check["passed"], bool)
        for case in check["cases"]:
            assert len(case["runs"]) == 1
            assert case["runs"][0]["seed"] == 0
            assert "summary" in case
    drunken = report["checks"][0]
    assert [c["noise_variance"] for c in drunken["cases"]] == [0.001, 1.0]
    assert set(drunken["cases"][0]["summary"]) >= {"gap", "around", "crashed"}
    cat_mouse = report["checks"][1]
    assert [c["horizon_s"] for c in cat_mouse["cases"]] == [2.0, 1.0]
    assert set(cat_mouse["cases"][0]["runs"][0]) >= {
        "outcome",
        "mouse_inside_fraction",
        "mean_cat_mouse_distance_m",
    }


def _line(
    a: tuple[float, float], b: tuple[float, float], n: int = 60
) -> npt.NDArray[np.float64]:
    return np.linspace(a, b, n)


def test_route_classifier_on_hand_made_paths() -> None:
    # through the gap: along y = -4.75 between the wall and the building
    gap = np.vstack(
        [_line((0, 0), (7, -4.75)), _line((7, -4.75), (13, -4.75)), [(20, 0)]]
    )
    north = np.vstack([_line((0, 0), (7, 7)), _line((7, 7), (13, 7)), [(20, 0)]])
    south = np.vstack(
        [_line((0, 0), (9, -13.5)), _line((9, -13.5), (11, -13.5)), [(20, 0)]]
    )
    stalled = _line((0, 0), (7.5, 0))
    crash = _line((0, 0), (20, 0))  # straight through the building
    corner = np.array([(7.9, -3.6), (8.3, -4.3)])  # cuts the corner between samples
    assert classify_route(gap)["route"] == "gap"
    assert classify_route(gap)["arrived"]
    assert classify_route(gap)["min_clearance_m"] == pytest.approx(0.75, abs=0.01)
    assert classify_route(north)["route"] == "around"
    assert classify_route(north)["side"] == "north"
    assert classify_route(south)["route"] == "around"
    assert classify_route(south)["side"] == "south"
    assert classify_route(stalled)["route"] == "stalled"
    assert not classify_route(stalled)["arrived"]
    assert classify_route(crash)["route"] == "crashed"
    assert classify_route(corner)["route"] == "crashed"


def test_surround_classifier_on_hand_made_paths() -> None:
    t = np.linspace(0.0, 6.0, 90)[:, None]
    ring = np.array([(5, 0), (0, 5), (-5, 0), (0, -5)], dtype=float)
    # held: the cats turn round the mouse, which drifts slowly
    angle = 0.3 * t
    rot = np.stack([np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)], -1)
    cats = np.einsum("tij,mj->tmi", rot.reshape(-1, 2, 2), ring)
    mouse = np.hstack([0.2 * t, 0.0 * t])
    held = classify_surround(cats + mouse[:, None, :], mouse)
    assert held["outcome"] == "surrounded"
    assert held["mouse_inside_fraction"] == 1.0
    # escaped: the mouse runs east at 3 m/s and the cats stay
    runner = np.hstack([3.0 * t, 0.0 * t])
    gone = classify_surround(np.repeat(ring[None], t.size, axis=0), runner)
    assert gone["outcome"] == "escaped"
    # mean distance (2 x + 2 sqrt(x^2 + 25)) / 4 = 15 m at x = 875 / 60 m
    assert gone["escaped_at_s"] == pytest.approx(875 / 60 / 3.0, abs=0.1)
    # chased: all cats on one side, the mouse stays close
    behind = ring - (7.0, 0.0)
    chased = classify_surround(np.repeat(behind[None], t.size, axis=0), 0.0 * mouse)
    assert chased["outcome"] == "chased"


def test_geodesic_distance_goes_round_the_building() -> None:
    d = DrunkenQuadrotorParams()
    straight = DrunkenQuadrotorParams(target_distance="euclidean")
    start = np.array([0.0, 0.0])
    assert straight.distance_m(start) == pytest.approx(20.0)
    # via the gap, 0.7 m clear of the building's corners: longer than 20 m,
    # shorter than round the north side
    assert 21.9 < float(d.distance_m(start)) < 23.0
    assert float(d.distance_m(np.array([20.0, 0.0]))) == pytest.approx(0.0)
    # the packed grid the kernels interpolate agrees with the exact distance
    from groundstation.planner import kernels

    kind, params = d.pack()
    lanes = kernels.LANES
    rows = kernels.WORLD_ROWS
    for point in ([0.0, 0.0], [5.0, 8.0], [14.0, -3.0], [10.0, -4.75]):
        got = kernels.state_cost32(
            kind,
            params,
            np.array([point]),
            np.zeros((1, 2)),
            np.zeros(rows),
            np.zeros((1, 2), dtype=np.int64),
            np.zeros((4, 1, lanes), np.float32),
            np.zeros((rows, lanes), np.float32),
            np.zeros((1, lanes), np.float32),
        )
        assert got == pytest.approx(float(d.distance_m(np.array(point))), rel=0.05)


def test_three_point_masses_form_the_ring_deterministically() -> None:
    cfg = dataclasses.replace(
        holding_pattern_config(3, num_samples=1000), command_lead_s=None
    )
    cost = holding_pattern_params(3)
    runs = [
        fly_point_masses(cfg, cost, takeoff_layout_m(3), 25.0, seed=1003)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].positions_m, runs[1].positions_m)
    from groundstation import metrics

    p = runs[0].positions_m
    values = metrics.ring_metrics(p[-150:])
    values["min_separation_m"] = metrics.min_separation_m(p)
    assert is_ring(values, cost.radius_m), values
