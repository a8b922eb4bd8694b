"""The kernels' on-disk cache is dropped when any kernel source changes."""

from simulator.kernels.jit import drop_stale_cache


def test_a_changed_callee_clears_the_callers_cache(tmp_path):
    (tmp_path / "caller.py").write_text("def f(): pass\n")
    (tmp_path / "callee.py").write_text("def g(): pass\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "caller.f-1.py311.nbi").write_text("old")
    assert drop_stale_cache(tmp_path)
    assert not (cache / "caller.f-1.py311.nbi").exists()
    # Built anew from these sources: kept.
    (cache / "caller.f-1.py311.nbi").write_text("new")
    (cache / "caller.f-1.py311.1.nbc").write_text("new")
    assert not drop_stale_cache(tmp_path)
    assert (cache / "caller.f-1.py311.nbi").exists()
    # The callee changes: the caller's compiled copy is stale.
    (tmp_path / "callee.py").write_text("def g(): return 1\n")
    assert drop_stale_cache(tmp_path)
    assert not (cache / "caller.f-1.py311.nbi").exists()
    assert not (cache / "caller.f-1.py311.1.nbc").exists()
