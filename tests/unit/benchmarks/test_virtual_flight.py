"""The real agents and mission control, closed loop on virtual time."""

import pytest

from groundstation.benchmarks.flight_bench import main as bench_main
from groundstation.benchmarks.virtual_flight import fly

pytestmark = pytest.mark.slow


def test_three_vehicles_form_the_ring_in_the_realistic_world():
    result = fly(num_vehicles=3, duration_s=30.0, seed=1, realistic=True)
    m = result.metrics
    assert 6.0 <= m["radius_mean_m"] <= 10.0
    assert m["radius_std_m"] < 1.0
    assert m["angular_gap_cv"] < 0.35
    assert m["min_separation_m"] >= 1.5
    assert "not_tracking_at_end" not in m
    assert result.failsafe_events == 0
    assert result.running_s == pytest.approx(30.0, abs=0.2)


def test_the_same_seed_flies_the_same_flight():
    a = fly(num_vehicles=2, duration_s=3.0, seed=4)
    b = fly(num_vehicles=2, duration_s=3.0, seed=4)
    assert (a.positions_m == b.positions_m).all()


def test_bench_prints_a_row_per_seed_and_writes_json(tmp_path, capsys):
    out = tmp_path / "flight.json"
    assert (
        bench_main(
            ["--vehicles", "2", "--duration", "3", "--seeds", "0,1", "--json", str(out)]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "radius_m" in text
    assert "median" in text
    import json

    assert [r["seed"] for r in json.loads(out.read_text())["runs"]] == [0, 1]


def test_two_planner_shards_fly_the_ring_with_no_collision():
    """Ten vehicles in two shards, each against the other's plans: the ring forms
    and the pairs across the border keep apart (``bench flight --shards``)."""
    result = fly(
        num_vehicles=10,
        duration_s=25.0,
        seed=0,
        shards=2,
        num_samples=1000,
        window_s=10.0,
    )
    summary = result.summary()
    assert summary["shards"] == 2
    assert summary["crashed"] == 0
    assert summary["ticks_with_missing_shard"] == 0
    assert summary["border_min_separation_m"] > 1.5
    assert summary["min_separation_m"] > 1.5
    assert 5.5 < summary["radius_mean_m"] < 9.0
    assert summary["wire_bytes_per_s"] > 0
