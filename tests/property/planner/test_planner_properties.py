"""Hypothesis: path-integral weights and the planner's statistics."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.planner import kernels
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig

costs_st = st.lists(
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False), min_size=1, max_size=200
)
lam_st = st.floats(min_value=1e-3, max_value=1e3)


@settings(deadline=None, max_examples=200)
@given(costs=costs_st, lam=lam_st)
def test_weights_are_a_distribution_and_ess_in_range(costs, lam):
    s = np.array(costs)
    w = np.zeros_like(s)
    ess = kernels.normalized_weights(s, lam, w)
    assert np.all(w >= 0.0)
    assert abs(w.sum() - 1.0) < 1e-9
    assert 1.0 - 1e-9 <= ess <= len(s) + 1e-9


@settings(deadline=None, max_examples=200)
@given(
    costs=costs_st,
    lam=lam_st,
    shift=st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
)
def test_weights_invariant_to_a_constant_added_to_every_cost(costs, lam, shift):
    s = np.array(costs)
    w1, w2 = np.zeros_like(s), np.zeros_like(s)
    kernels.normalized_weights(s, lam, w1)
    kernels.normalized_weights(s + shift, lam, w2)
    # both subtract their own minimum first: equal up to rounding of the shifted costs
    scale = np.spacing(np.max(np.abs(s)) + abs(shift)) * 4 / lam
    np.testing.assert_allclose(w1, w2, rtol=0, atol=max(1e-12, 10 * scale))


@settings(deadline=None, max_examples=25)
@given(
    m=st.integers(1, 4),
    n=st.integers(1, 300),
    lam=st.floats(0.01, 10.0),
    gamma=st.sampled_from([0.0, 0.5, 1.0]),
    seed=st.integers(0, 2**31),
    spread=st.floats(0.5, 10.0),
)
def test_planner_ess_in_range_and_consistent_with_its_costs(
    m, n, lam, gamma, seed, spread
):
    cfg = PlannerConfig(
        num_samples=n, temperature=lam, gamma=gamma, seed=seed, num_chunks=7
    )
    planner = PathIntegralPlanner(cfg, m)
    rng = np.random.default_rng(seed)
    out = planner.plan(rng.normal(0, spread, (m, 2)), rng.normal(0, 1, (m, 2)))
    assert 1.0 - 1e-9 <= out.ess <= n + 1e-9
    w = np.zeros(n)
    assert abs(kernels.normalized_weights(planner.sample_costs, lam, w) - out.ess) <= (
        1e-6 * out.ess
    )
    assert np.isfinite(out.velocity_command_mps).all()
