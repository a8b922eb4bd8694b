"""The ``simulator`` command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from simulator.__main__ import main


def test_bench_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench.json"
    assert (
        main(["bench", "--vehicles", "3", "--duration", "0.2", "--json", str(out)]) == 0
    )
    result = json.loads(out.read_text())
    assert result["vehicles"] == 3
    assert result["duration_s"] == pytest.approx(0.2)
    assert result["real_time_factor"] > 0.0
    assert result["airborne"] == 3
    assert "real-time factor" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--help"], ["bench", "--help"]])
def test_help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_bad_arguments_exit_nonzero() -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--vehicles", "0"])
    assert exc.value.code == 2


def test_compile_flies_each_world(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile"]) == 0
    out = capsys.readouterr().out
    assert "realistic world" in out
    assert "ideal world" in out


def test_bench_states_its_target_for_the_target_size(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench", "--vehicles", "100", "--duration", "0.1"]) == 0
    assert "target: >= 20x real time per CPU second" in capsys.readouterr().out
