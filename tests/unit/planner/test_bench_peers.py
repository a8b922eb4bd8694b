"""The planner bench's peers: pytorch-mppi solves the planner's problem, the JSON.

The pytorch-mppi tests skip where the optional ``peers`` extra (torch, pytorch-mppi)
is not installed, as in CI; the others run everywhere.
"""

import dataclasses
import json
import math

import numpy as np
import pytest

from groundstation.benchmarks import bench
from groundstation.planner import kernels
from groundstation.scenarios.holding import (
    holding_pattern_config,
    holding_pattern_params,
)
from tests.optional import skip_without


def _peers():
    try:
        import pytorch_mppi  # noqa: F401
        import torch
    except ImportError as exc:
        skip_without("torch", f"{exc.name} is not installed (make bench installs it)")
    return torch


def _random_states(rng, k, m, radius):
    """(k, m, 2) positions and velocities, with two vehicles closer than d_min."""
    p = rng.normal(0.0, 0.6 * radius, (k, m, 2))
    v = rng.normal(0.0, 2.0, (k, m, 2))
    if m > 1:
        p[:, 1] = p[:, 0] + rng.normal(0.0, 0.002, (k, 2))
    return p, v


def _to_torch_states(torch, p, v, dtype):
    rows = [bench.torch_state(pk, vk) for pk, vk in zip(p, v, strict=True)]
    return torch.tensor(np.array(rows), dtype=dtype)


@pytest.mark.parametrize("m", [1, 3, 10, 30])
def test_running_cost_is_the_kernels_state_cost(m):
    torch = _peers()
    cost = holding_pattern_params(m)
    kind, params = cost.pack()
    dt = 1.0 / 15.0
    _, running_cost = bench.torch_holding_problem(m, cost, dt)
    p, v = _random_states(np.random.default_rng(m), 64, m, cost.radius_m)
    expected = np.array(
        [kernels.state_cost(kind, params, pk, vk) for pk, vk in zip(p, v, strict=True)]
    )
    action = torch.zeros(64, 2 * m, dtype=torch.float64)
    got64 = running_cost(_to_torch_states(torch, p, v, torch.float64), action)
    np.testing.assert_allclose(got64.numpy() / dt, expected, rtol=1e-12)
    got32 = running_cost(_to_torch_states(torch, p, v, torch.float32), action.float())
    np.testing.assert_allclose(got32.numpy() / dt, expected, rtol=2e-5)


def test_dynamics_is_semi_implicit_euler():
    torch = _peers()
    m, dt = 4, 0.05
    dynamics, _ = bench.torch_holding_problem(m, holding_pattern_params(m), dt)
    rng = np.random.default_rng(1)
    p, v = _random_states(rng, 8, m, 5.0)
    a = rng.normal(0.0, 1.0, (8, m, 2))
    v_next = v + a * dt
    p_next = p + v_next * dt
    action = torch.tensor(np.array([bench.torch_controls(ak[None])[0] for ak in a]))
    got = dynamics(_to_torch_states(torch, p, v, torch.float64), action).numpy()
    want = np.array(
        [bench.torch_state(pk, vk) for pk, vk in zip(p_next, v_next, strict=True)]
    )
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("gamma", [0.0, 1.0])
def test_library_path_costs_are_the_planners(gamma):
    """S_k of pytorch-mppi's samples, recomputed the planner's way from its noise."""
    torch = _peers()
    m, k = 3, 128
    cfg = dataclasses.replace(
        holding_pattern_config(num_samples=k), horizon_steps=6, gamma=gamma
    )
    cost = holding_pattern_params(m)
    kind, params = cost.pack()
    p0, v0 = bench.ring_state(m, cost.radius_m)
    torch.manual_seed(0)
    ctrl = bench.make_pytorch_mppi(cfg, m, cost, p0, "float64")
    u = ctrl.U.numpy().reshape(cfg.horizon_steps, 2, m).transpose(0, 2, 1)
    ctrl.command(
        torch.tensor(bench.torch_state(p0, v0)), shift_nominal_trajectory=False
    )
    dt, r_gain = cfg.dt_s, cfg.temperature / cfg.noise_variance
    eps = ctrl.noise.numpy().reshape(k, cfg.horizon_steps, 2, m).transpose(0, 1, 3, 2)
    xi = eps * dt  # the velocity increments, the kernels' dxi
    v = v0 + np.cumsum(u[None] * dt + xi, axis=1)
    p = p0 + np.cumsum(v * dt, axis=1)
    r = [
        [kernels.state_cost(kind, params, p[j, t], v[j, t]) for t in range(len(u))]
        for j in range(k)
    ]
    s = np.sum(r, axis=1) * dt + 0.5 * r_gain * dt * np.sum(u * u)
    s += gamma * r_gain * np.einsum("tmd,ktmd->k", u, xi)
    np.testing.assert_allclose(ctrl.cost_total.numpy(), s, rtol=1e-10)


def test_command_on_the_ring_is_finite():
    torch = _peers()
    m = 10
    cfg = holding_pattern_config(num_samples=1000)
    cost = holding_pattern_params(m)
    p, v = bench.ring_state(m, cost.radius_m)
    ctrl = bench.make_pytorch_mppi(cfg, m, cost, p)
    with torch.no_grad():
        u0 = ctrl.command(torch.tensor(bench.torch_state(p, v), dtype=torch.float32))
    assert u0.shape == (2 * m,)
    assert u0.dtype == torch.float32
    assert torch.isfinite(u0).all()


def test_bench_pytorch_mppi_times_each_thread_count():
    _peers()
    out = bench.bench_pytorch_mppi(3, 256, 5, 3, bench.TorchOptions(threads=(1, 2)))
    assert out is not None
    assert [r["threads"] for r in out["runs"]] == [1, 2]
    assert out["median_ms"] == min(r["median_ms"] for r in out["runs"])
    assert all(r["finite"] and r["median_ms"] > 0 for r in out["runs"])


def test_torch_is_left_out_above_its_work_limit_and_in_swarm_mode():
    row = bench.run_case(2, 128, 3, 3, "exact", False, bench.TorchOptions(max_work=1))
    assert "N T M^2" in row["pytorch_mppi_skipped"]
    assert "pytorch_mppi" not in row
    assert "nan" in bench._fmt(row)
    row = bench.run_case(2, 128, 3, 3, "swarm", False, bench.TorchOptions())
    assert "exact mode" in row["pytorch_mppi_skipped"]


def test_json_carries_versions_threads_and_rows(tmp_path, capsys):
    out = tmp_path / "bench.json"
    args = ["--agents", "2", "--samples", "256", "--horizon-steps", "5"]
    assert bench.main([*args, "--repeat", "3", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert set(report["versions"]) == {"numpy", "numba", "torch", "pytorch-mppi"}
    assert report["versions"]["numpy"] == np.__version__
    assert report["threads"]["numba"] >= 1
    assert report["cpu_model"]
    (row,) = report["rows"]
    assert row["numba"]["median_ms"] > 0
    assert row["numpy_over_numba"] > 0
    if bench.peers_installed():
        assert row["pytorch_mppi_over_numba"] > 0
        assert report["versions"]["torch"]
        assert "torch:" in capsys.readouterr().out
    else:
        assert "not installed" in row["pytorch_mppi_skipped"]
        assert math.isnan(float(bench._fmt(row).split()[-2]))


def test_without_the_extra_the_torch_column_is_nan_with_a_note(monkeypatch, capsys):
    monkeypatch.setattr(bench, "peers_installed", lambda: False)
    assert bench.bench_pytorch_mppi(2, 128, 3, 3) is None
    assert bench.main(["--agents", "2", "--samples", "128", "--repeat", "3"]) == 0
    out = capsys.readouterr().out
    assert "torch not run (nan): not installed (make bench installs torch" in out
    assert out.splitlines()[1].split()[-3:] == ["nan", "nan", "*"]


def test_a_single_case_runs_the_repeats_asked_for(tmp_path):
    # N T M^2 = 6e8: the table would cap this case at 5 repeats (3e9 / work)
    out = tmp_path / "swarm.json"
    args = ["--agents", "100", "--samples", "4096", "--mode", "swarm"]
    assert bench.main([*args, "--repeat", "7", "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["rows"]
    assert row["numba"]["repeat"] == 7
