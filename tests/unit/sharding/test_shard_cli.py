"""``groundstation planner-shard``: its mistakes are told before anything starts."""

import pytest

from groundstation.cli import main


def test_a_shard_name_that_is_no_key_chunk_is_refused(capsys):
    assert main(["planner-shard", "--shard", "a/b"]) == 2
    assert "invalid shard name 'a/b'" in capsys.readouterr().err


def test_an_invalid_locator_is_refused(capsys):
    assert main(["planner-shard", "--shard", "a", "--connect", "bogus"]) == 2
    assert "invalid locator 'bogus'" in capsys.readouterr().err


def test_the_shard_name_is_required(capsys):
    with pytest.raises(SystemExit):
        main(["planner-shard"])
    assert "--shard" in capsys.readouterr().err


def test_serve_takes_planner_shards_from_the_flag_or_the_environment(monkeypatch):
    from groundstation.cli import _parser, _serve_settings

    assert _serve_settings(_parser().parse_args(["serve"])).planner_shards is False
    flag = _parser().parse_args(["serve", "--planner-shards"])
    assert _serve_settings(flag).planner_shards is True
    monkeypatch.setenv("GS_PLANNER_SHARDS", "true")
    assert _serve_settings(_parser().parse_args(["serve"])).planner_shards is True
