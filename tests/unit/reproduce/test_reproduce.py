"""Smoke test of ``groundstation reproduce``: every experiment at its tiny size."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from groundstation.benchmarks.reproduce import figures, runner
from groundstation.cli import main

FIGURES = {
    "drunken": {"fig3", "fig4"},
    "holding": {"fig5a", "fig5b", "fig5c", "fig5d"},
    "catmouse": {"fig7"},
}
CLAIMED = {"3 (left)", "3 (right)", "4 (left)", "4 (right)"} | {
    "5a",
    "5b",
    "5c",
    "5d",
    "7",
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    runner.run(list(runner.EXPERIMENTS), out, size="tiny", progress=lambda _m: None)
    return out


def _load(path: Path) -> Any:
    return json.loads(path.read_text())


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_each_experiment_writes_its_json_and_figures(tiny_run: Path, name: str) -> None:
    data = _load(tiny_run / f"{name}.json")
    assert {"experiment", "size", "seed", "wall_s", "parameters", "results"} <= set(
        data
    )
    assert data["experiment"] == name
    assert data["size"] == "tiny"
    assert set(data["figures"]) == FIGURES[name]
    for file_name in data["figures"].values():
        png = tiny_run / file_name
        assert png.stat().st_size > 1000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for claim in data["claims"]:
        assert set(claim) == {"figure", "statement", "measured", "holds"}
        assert isinstance(claim["holds"], bool)
        assert claim["measured"]


def test_the_summary_lists_every_claim_of_the_paper(tiny_run: Path) -> None:
    summary = _load(tiny_run / runner.SUMMARY_FILE)
    assert {c["figure"] for c in summary["claims"]} == CLAIMED
    assert summary["cpu"]
    assert summary["wall_s"] > 0.0
    assert set(summary["figures"]) == set().union(*FIGURES.values())


def test_results_hold_the_numbers_the_figures_need(tiny_run: Path) -> None:
    drunken = _load(tiny_run / "drunken.json")["results"]
    methods = {c["method"] for c in drunken["fig3"]["cases"]}
    assert methods == {"pi", "ilqg", "ilqg_open_loop"}
    assert drunken["fig3"]["ilqg_reference_route"] == "gap"
    assert {c["method"] for c in drunken["fig4"]["cases"]} == {"pi", "ilqg"}
    holding = _load(tiny_run / "holding.json")["results"]
    for case in holding["fig5cd"]["cases"]:
        assert case["summary"]["ratio_mean"] > 0.0
        assert case["summary"]["ess_mean"] >= 1.0
    assert {c["vehicles"] for c in holding["fig5b"]["cases"]} >= {30}
    catmouse = _load(tiny_run / "catmouse.json")["results"]
    assert [c["horizon_s"] for c in catmouse["fig7"]["cases"]] == [1.0, 2.0]


def test_the_command_prints_the_summary_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["reproduce", "catmouse", "--size", "tiny", "--out", str(tmp_path)]
    assert main([*argv, "--no-figures"]) == 0
    out = capsys.readouterr()
    assert "figure" in out.out
    assert "\n7 " in out.out
    assert "catmouse: done" in out.err
    assert (tmp_path / "catmouse.json").exists()
    assert not list(tmp_path.glob("*.png"))


def test_without_matplotlib_the_figures_say_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(RuntimeError, match=r"pi-swarm\[reproduce\]"):
        figures._pyplot()
