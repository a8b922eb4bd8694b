"""PathIntegralPlanner: configuration, determinism, statistics, LQR consistency."""

import dataclasses

import numba
import numpy as np
import pytest

from groundstation.planner import kernels
from groundstation.planner.costs import HoldingPatternParams, QuadraticCostParams
from groundstation.planner.model import PointMassModel
from groundstation.planner.mppi import (
    CACHE_LINE_BYTES,
    PathIntegralPlanner,
    PlannerConfig,
    aligned_zeros,
)
from groundstation.scenarios.holding import takeoff_layout_m

SMALL = PlannerConfig(num_samples=2000, temperature=0.1)


def ring_state(m=10, radius=7.0, speed=2.0):
    ang = np.linspace(0, 2 * np.pi, m, endpoint=False)
    p = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    v = speed * np.stack([-np.sin(ang), np.cos(ang)], axis=1)
    return p, v


@pytest.mark.parametrize(
    "change",
    [
        {"num_samples": 0},
        {"horizon_steps": 0},
        {"dt_s": 0.0},
        {"noise_variance": -1.0},
        {"temperature": 0.0},
        {"temperature": float("nan")},
        {"gamma": 1.5},
        {"seed": -1},
        {"shift_fill": "wrap"},
        {"velocity_reference": "guess"},
        {"latency_s": -0.1},
        {"command_lead_s": 0.0},
    ],
)
def test_config_is_validated(change):
    with pytest.raises(ValueError, match=r"must|:"):
        dataclasses.replace(PlannerConfig(), **change)


def test_plan_output_shapes_and_ranges():
    planner = PathIntegralPlanner(SMALL, 10)
    p, v = ring_state()
    out = planner.plan(p, v)
    assert out.velocity_command_mps.shape == (10, 2)
    assert out.mean_path_m.shape == (10, SMALL.horizon_steps + 1, 2)
    np.testing.assert_allclose(out.mean_path_m[:, 0], p)
    assert 1.0 <= out.ess <= SMALL.num_samples
    assert out.num_samples == SMALL.num_samples
    assert out.horizon_steps == SMALL.horizon_steps
    assert out.state_cost == pytest.approx(
        kernels.state_cost(*HoldingPatternParams().pack(), p, v), rel=1e-5
    )
    lead = SMALL.command_lead_s
    np.testing.assert_allclose(
        out.velocity_command_mps, v + out.first_control_mps2 * lead, rtol=1e-12
    )
    assert out.cost_min == pytest.approx(planner.sample_costs.min())


def test_reported_ess_matches_weights_of_sample_costs():
    planner = PathIntegralPlanner(SMALL, 4)
    p = takeoff_layout_m(4)
    out = planner.plan(p, np.zeros_like(p))
    w = np.zeros(SMALL.num_samples)
    ess = kernels.normalized_weights(planner.sample_costs, SMALL.temperature, w)
    # the kernels' weights come from exp32 (relative error 2.1e-7), summed in float64
    assert out.ess == pytest.approx(ess, rel=1e-6)
    assert w.min() >= 0.0
    assert w.sum() == pytest.approx(1.0)


def _trajectory(config, steps=5, m=5):
    planner = PathIntegralPlanner(config, m)
    p = takeoff_layout_m(m)
    v = np.zeros_like(p)
    outs = []
    for _ in range(steps):
        out = planner.plan(p, v)
        v = out.velocity_command_mps
        p = p + v * config.replan_period_s
        outs.append(out)
    return outs


def test_same_seed_same_plan_and_other_seed_differs():
    a = _trajectory(SMALL)
    b = _trajectory(SMALL)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.velocity_command_mps, y.velocity_command_mps)
        np.testing.assert_array_equal(x.mean_path_m, y.mean_path_m)
        assert x.ess == y.ess
    c = _trajectory(dataclasses.replace(SMALL, seed=1))
    assert not np.array_equal(a[-1].velocity_command_mps, c[-1].velocity_command_mps)


def test_result_does_not_depend_on_thread_count():
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _trajectory(SMALL, steps=2)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = _trajectory(SMALL, steps=2)
    finally:
        numba.set_num_threads(previous)
    np.testing.assert_array_equal(
        one[-1].velocity_command_mps, many[-1].velocity_command_mps
    )


def test_reset_and_vehicle_count_and_cost_swap():
    planner = PathIntegralPlanner(SMALL, 3)
    p = takeoff_layout_m(3)
    first = planner.plan(p, np.zeros_like(p))
    assert np.any(planner.importance_control != 0.0)
    planner.reset()
    assert np.all(planner.importance_control == 0.0)
    again = planner.plan(p, np.zeros_like(p))
    np.testing.assert_array_equal(
        first.velocity_command_mps, again.velocity_command_mps
    )
    planner.set_num_vehicles(5)
    out = planner.plan(takeoff_layout_m(5), np.zeros((5, 2)))
    assert out.velocity_command_mps.shape == (5, 2)
    planner.set_cost(QuadraticCostParams())
    out = planner.plan(takeoff_layout_m(5), np.zeros((5, 2)))
    assert out.state_cost == pytest.approx(float(np.sum(takeoff_layout_m(5) ** 2)))
    with pytest.raises(ValueError, match="finite"):
        planner.plan(np.full((5, 2), np.nan), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="broadcast"):
        planner.plan(np.zeros((4, 2)), np.zeros((4, 2)))


def test_warm_up_leaves_a_fresh_planner():
    planner = PathIntegralPlanner(SMALL, 3)
    planner.warm_up()
    fresh = PathIntegralPlanner(SMALL, 3)
    p = takeoff_layout_m(3)
    np.testing.assert_array_equal(
        planner.plan(p, np.zeros_like(p)).velocity_command_mps,
        fresh.plan(p, np.zeros_like(p)).velocity_command_mps,
    )


def lqr_first_control(x0, q_pos, q_vel, r_weight, dt, steps):
    """Finite-horizon discrete LQR for one axis of the planner's model.

    Cost sum_{s=0}^{T-1} [q(x_{s+1}) dt + 1/2 r u_s^2 dt], x' = A x + B (u dt).
    """
    a_d, b_d = PointMassModel(dt).transition_matrices()
    b_u = b_d * dt
    q = 2.0 * dt * np.diag([q_pos, q_vel])
    p_next = np.zeros((2, 2))
    gain = None
    for _ in range(steps):
        w = q + p_next
        s = r_weight * dt + (b_u.T @ w @ b_u)
        gain = np.linalg.solve(s, b_u.T @ w @ a_d)
        p_next = a_d.T @ w @ a_d - a_d.T @ w @ b_u @ gain
    return float(-(gain @ x0)[0])


@pytest.mark.parametrize("importance", ["zero", "biased"])
def test_gamma_one_converges_to_lqr_whatever_the_importance_control(importance):
    lam, sigma2, dt, steps = 1.0, 1.0, 0.1, 10
    cost = QuadraticCostParams(q_pos=1.0, q_vel=0.2)
    x0 = np.array([2.0, -0.5])
    expected = lqr_first_control(x0, 1.0, 0.2, lam / sigma2, dt, steps)
    errors = {}
    for n in (300, 30_000):
        estimates = []
        for seed in range(4):
            cfg = PlannerConfig(
                num_samples=n,
                horizon_steps=steps,
                dt_s=dt,
                replan_period_s=dt,
                noise_variance=sigma2,
                temperature=lam,
                gamma=1.0,
                seed=seed,
            )
            planner = PathIntegralPlanner(cfg, 1, cost)
            if importance == "biased":
                u = np.zeros((steps, 1, 2))
                u[:, 0, 0] = np.linspace(1.0, -0.5, steps)  # far from the optimum
                planner.set_importance_control(u)
            out = planner.plan(
                x0[None, :1].repeat(2, axis=1) * [[1, 0]], [[x0[1], 0.0]]
            )
            estimates.append(out.first_control_mps2[0, 0])
        errors[n] = float(np.sqrt(np.mean((np.array(estimates) - expected) ** 2)))
    assert errors[30_000] < errors[300]
    assert errors[30_000] < 0.05 * abs(expected) + 0.02


def test_gamma_zero_is_biased_by_the_importance_control():
    """The printed Algorithm 1 (gamma = 0) depends on u (docs/architecture.md,
    "Planner")."""
    lam, sigma2, dt, steps = 1.0, 1.0, 0.1, 10
    cost = QuadraticCostParams(q_pos=1.0, q_vel=0.2)
    cfg = PlannerConfig(
        num_samples=30_000,
        horizon_steps=steps,
        dt_s=dt,
        replan_period_s=dt,
        noise_variance=sigma2,
        temperature=lam,
        gamma=0.0,
    )
    firsts = []
    for offset in (0.0, 1.0):
        planner = PathIntegralPlanner(cfg, 1, cost)
        planner.set_importance_control(np.full((steps, 1, 2), offset))
        firsts.append(
            planner.plan([[2.0, 0.0]], [[-0.5, 0.0]]).first_control_mps2[0, 0]
        )
    assert abs(firsts[1] - firsts[0]) > 0.3


def test_a_replan_can_use_fewer_samples_than_configured():
    planner = PathIntegralPlanner(SMALL, num_vehicles=3)
    p = np.array([[5.0, 0.0], [-3.0, 4.0], [-3.0, -4.0]])
    v = np.zeros((3, 2))
    full = planner.plan(p, v)
    assert full.num_samples == SMALL.num_samples
    assert planner.sample_costs.shape == (SMALL.num_samples,)
    planner.reset()
    few = planner.plan(p, v, num_samples=300)
    assert few.num_samples == 300
    assert planner.sample_costs.shape == (300,)
    assert np.isfinite(planner.sample_costs).all()
    assert 1.0 <= few.ess <= 300.0
    # the first 300 samples are the same draws in both replans (same seed, tick 0)
    planner.reset()
    again = planner.plan(p, v, num_samples=300)
    np.testing.assert_array_equal(again.velocity_command_mps, few.velocity_command_mps)
    for bad in (0, SMALL.num_samples + 1):
        with pytest.raises(ValueError, match="num_samples"):
            planner.plan(p, v, num_samples=bad)


def test_lane_buffers_start_on_cache_lines():
    for dtype in (np.float32, np.float64, np.uint8):
        for shape in ((3,), (2, 5, 7), (1000, 33)):
            a = aligned_zeros(shape, dtype)
            assert a.shape == shape
            assert a.dtype == dtype
            assert not a.any()
            assert a.ctypes.data % CACHE_LINE_BYTES == 0
            assert a.flags.c_contiguous
            assert a.flags.writeable
    planner = PathIntegralPlanner(SMALL, 3)
    buffers = [a for name, a in vars(planner).items() if name.startswith("_scratch")]
    assert len(buffers) == 5
    assert all(a.ctypes.data % CACHE_LINE_BYTES == 0 for a in buffers)
