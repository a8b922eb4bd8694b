"""Kernels: compiled code equals its Python source, float32 helpers are accurate."""

import math

import numpy as np
import pytest

from groundstation.planner import costs, kernels
from groundstation.planner.costs import HoldingPatternParams, QuadraticCostParams


def test_cost_codes_agree():
    assert costs.COST_HOLDING == kernels.COST_HOLDING
    assert costs.COST_QUADRATIC == kernels.COST_QUADRATIC
    assert costs.COST_CAT_MOUSE == kernels.COST_CAT_MOUSE
    assert costs.COST_DRUNKEN == kernels.COST_DRUNKEN
    assert costs.COST_FORMATION == kernels.COST_FORMATION


def _cost32(kind, params, p, v):
    m, lanes, w = len(p), kernels.LANES, kernels.WORLD_ROWS
    pairs = np.zeros((max(1, m * (m - 1) // 2), 2), np.int64)
    n = kernels.all_pairs(m, pairs)
    return kernels.state_cost32(
        kind,
        params,
        p,
        v,
        np.zeros(w),
        pairs[:n],
        np.zeros((4, m, lanes), np.float32),
        np.zeros((w, lanes), np.float32),
        np.zeros((m, lanes), np.float32),
    )


def _holding_reference(p, v, prm):
    total = 0.0
    for i in range(len(p)):
        speed = math.hypot(*v[i])
        total += math.exp(speed - prm.vmax_mps) + math.exp(prm.vmin_mps - speed)
        off = math.hypot(*p[i]) - prm.radius_m
        if prm.two_sided:
            # exp(|x|) up to x0, then the tangent line: exp(x0) (1 + |x| - x0)
            x0 = prm.ring_exp_up_to_m
            if abs(off) <= x0:
                total += math.exp(abs(off))
            else:
                total += math.exp(x0) * (1 + abs(off) - x0)
        else:
            total += math.exp(off)
        for j in range(i + 1, len(p)):
            d = max(math.hypot(*(p[i] - p[j])), prm.min_distance_m)
            total += prm.c_hit / d
    return total


@pytest.mark.parametrize(
    "cost",
    [
        HoldingPatternParams(),
        HoldingPatternParams(radius_m=6.0, two_sided=True),
        HoldingPatternParams(radius_m=6.0, two_sided=True, ring_exp_up_to_m=2.0),
        QuadraticCostParams(2.0, 0.5),
    ],
)
def test_state_cost_compiled_equals_py_func_and_float32_block(cost):
    rng = np.random.default_rng(3)
    p = rng.normal(0.0, 5.0, (6, 2))
    v = rng.normal(0.0, 2.0, (6, 2))
    kind, params = cost.pack()
    ref = kernels.state_cost.py_func(kind, params, p, v)
    assert kernels.state_cost(kind, params, p, v) == pytest.approx(ref, rel=1e-12)
    # the sampler evaluates the same cost in float32: show that is accurate enough
    assert _cost32(kind, params, p, v) == pytest.approx(ref, rel=1e-5)
    if isinstance(cost, HoldingPatternParams):
        assert ref == pytest.approx(_holding_reference(p, v, cost), rel=1e-12)


def test_float32_math_helpers_are_accurate():
    x = np.linspace(-0.5, 0.5, 2001).astype(np.float32)
    out = np.zeros((x.size, 6), np.float32)
    kernels.math32_array(x, out)
    xd = x.astype(np.float64)
    np.testing.assert_allclose(out[:, 0], np.exp(xd), rtol=1e-6)
    nz = xd != 0.0
    np.testing.assert_allclose(out[nz, 1], np.log(np.abs(xd[nz])), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(out[:, 2], np.cos(2 * np.pi * xd), atol=3e-6)
    np.testing.assert_allclose(out[:, 3], np.sin(2 * np.pi * xd), atol=3e-6)
    wide = np.linspace(-80.0, 80.0, 4001).astype(np.float32)
    out = np.zeros((wide.size, 6), np.float32)
    kernels.math32_array(wide, out)
    wd = wide.astype(np.float64)
    np.testing.assert_allclose(out[:, 0], np.exp(wd), rtol=1e-6)
    # the pair: one range reduction, exp32's accuracy both ways
    np.testing.assert_allclose(out[:, 4], np.exp(wd), rtol=1e-6)
    np.testing.assert_allclose(out[:, 5], np.exp(-wd), rtol=1e-6)


def test_counter_gaussians_are_standard_normal_and_seeded():
    g = np.zeros((200_000, 2), np.float32)
    kernels.gaussian_array(7, 3, g)
    assert np.all(np.abs(g.mean(axis=0)) < 0.01)
    assert np.all(np.abs(g.var(axis=0) - 1.0) < 0.01)
    assert abs(np.corrcoef(g.T)[0, 1]) < 0.01
    assert abs(np.mean(np.abs(g) > 2.0) - 0.0455) < 0.002
    again = np.zeros_like(g)
    kernels.gaussian_array(7, 3, again)
    np.testing.assert_array_equal(g, again)
    other = np.zeros_like(g)
    kernels.gaussian_array(7, 4, other)
    assert not np.array_equal(g, other)


def test_hash_compiled_equals_py_func():
    with np.errstate(over="ignore"):
        check_hashes()


def check_hashes():
    for x in [0, 1, 12345, 2**32 - 1]:
        assert kernels.hash32(np.uint32(x)) == kernels.hash32.py_func(np.uint32(x))
        assert kernels.splitmix64(np.uint64(x)) == kernels.splitmix64.py_func(
            np.uint64(x)
        )


def _sample_args(
    n_samples=40,
    n_steps=3,
    n_veh=2,
    n_chunks=2,
    gamma=0.5,
    swarm=False,
    antithetic=False,
):
    rng = np.random.default_rng(0)
    lanes = kernels.LANES
    p0 = rng.normal(0.0, 3.0, (n_veh, 2))
    v0 = rng.normal(0.0, 1.0, (n_veh, 2))
    u = rng.normal(0.0, 0.5, (n_steps, n_veh, 2))
    kind, params = HoldingPatternParams().pack()
    pairs = np.zeros((max(1, n_veh * (n_veh - 1) // 2), 2), np.int64)
    n_pairs = kernels.all_pairs(n_veh, pairs)
    groups = n_veh if swarm else 1
    w = kernels.WORLD_ROWS
    return (
        p0,
        v0,
        np.zeros(w),
        u,
        kind,
        params,
        pairs,
        n_pairs,
        swarm,
        np.zeros((n_veh, 2)),
        np.zeros((n_steps, 1, 2)),
        np.zeros((1, 2), np.int64),
        0,
        20.0,
        0.01,
        0.1,
        0.1,
        0.2,
        gamma,
        5,
        2,
        antithetic,
        np.zeros((n_chunks, 4, n_veh, lanes), np.float32),
        np.zeros((n_chunks, w, lanes), np.float32),
        np.zeros((n_chunks, n_steps, n_veh, 2, lanes), np.float32),
        np.zeros((n_chunks, 2, n_veh, lanes), np.float32),
        np.zeros((n_chunks, n_veh + 1, lanes)),
        np.zeros(n_samples),
        np.zeros((n_chunks, n_steps, n_veh, 2)),
        np.zeros((n_chunks, groups, 3)),
    )


@pytest.mark.parametrize(
    ("swarm", "antithetic"), [(False, False), (True, False), (False, True)]
)
def test_sampler_compiled_equals_py_func(swarm, antithetic):
    compiled = _sample_args(swarm=swarm, antithetic=antithetic)
    python = _sample_args(swarm=swarm, antithetic=antithetic)
    kernels.sample_and_weigh(*compiled)
    with np.errstate(over="ignore"):
        kernels.sample_and_weigh.py_func(*python)
    for a, b in zip(compiled[-3:], python[-3:], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)


def _rollouts(args, n_samples: int, antithetic: bool):
    """Each sample's positions at steps 1..T, (K, T, M, 2), rolled out in float64
    from the kernel's own noise (the counter-based draws, antithetic pairs)."""
    p0, v0, u = args[0], args[1], args[3]
    dt, variance, seed, tick = args[15], args[16], args[19], args[20]
    n_steps, n_veh = u.shape[0], u.shape[1]
    stride = n_steps * n_veh
    draws = np.zeros((n_samples * stride, 2), np.float32)
    kernels.gaussian_array(seed, tick, draws)
    lanes, half = kernels.LANES, kernels.LANES // 2
    sig = np.float32(np.sqrt(variance * dt))
    out = np.zeros((n_samples, n_steps, n_veh, 2))
    for k in range(n_samples):
        index, sign = k, 1.0
        if antithetic:
            b0, ln = k - k % lanes, k % lanes
            index, sign = b0 // 2 + ln % half, (1.0 if ln < half else -1.0)
        xi = sign * (sig * draws[index * stride : (index + 1) * stride]).reshape(
            n_steps, n_veh, 2
        )
        p, v = p0.copy(), v0.copy()
        for t in range(n_steps):
            v = v + u[t] * dt + xi[t]
            p = p + v * dt
            out[k, t] = p
    return out


@pytest.mark.parametrize("antithetic", [False, True])
def test_far_field_adds_its_linear_cost_along_every_sample(antithetic):
    """The far field's g_m . p_m per step (folded into the noise-linear term and a
    noise-free shift) against a float64 rollout of each sample's own noise."""
    n_samples, n_steps, n_veh = 300, 4, 3
    plain = _sample_args(n_samples, n_steps, n_veh, swarm=True, antithetic=antithetic)
    far = _sample_args(n_samples, n_steps, n_veh, swarm=True, antithetic=antithetic)
    g = np.array([[0.3, -0.2], [0.0, 0.5], [-0.4, 0.1]])
    far[9][:] = g
    kernels.sample_and_weigh(*plain)
    kernels.sample_and_weigh(*far)
    dt = plain[15]
    positions = _rollouts(plain, n_samples, antithetic)
    expected = dt * np.einsum("ktmd,md->k", positions, g)
    np.testing.assert_allclose(far[-3] - plain[-3], expected, rtol=1e-4, atol=1e-5)


def test_combine_and_weights_agree_with_direct_computation():
    args = _sample_args(n_samples=40, n_chunks=3)
    kernels.sample_and_weigh(*args)
    stats, acc = args[-1], args[-2]
    costs_k = args[-3]
    u = args[3]
    ustar = np.zeros_like(u)
    ess, cmin = kernels.combine_chunks(stats, acc, 0.2, 0.1, u, ustar)
    ustar_py = np.zeros_like(u)
    ess_py, cmin_py = kernels.combine_chunks.py_func(stats, acc, 0.2, 0.1, u, ustar_py)
    np.testing.assert_allclose(ustar, ustar_py, rtol=1e-12)
    w = np.zeros_like(costs_k)
    ess_direct = kernels.normalized_weights(costs_k, 0.2, w)
    assert ess == pytest.approx(ess_py) == pytest.approx(ess_direct, rel=1e-6)
    assert cmin == cmin_py == costs_k.min()


def test_small_kernels_compiled_equal_py_func():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(5, 3, 2))
    for shift in [0.0, 1.0, 0.5, 2.5]:
        for repeat in [True, False]:
            a, b = np.zeros_like(u), np.zeros_like(u)
            kernels.shift_control(u, shift, repeat, a)
            kernels.shift_control.py_func(u, shift, repeat, b)
            np.testing.assert_array_equal(a, b)
    a = np.zeros_like(u)
    kernels.shift_control(u, 1.0, True, a)
    np.testing.assert_array_equal(a[:-1], u[1:])
    np.testing.assert_array_equal(a[-1], u[-1])
    kernels.shift_control(u, 1.0, False, a)
    np.testing.assert_array_equal(a[-1], 0.0)
    p0, v0 = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    path_a, path_b = np.zeros((3, 6, 2)), np.zeros((3, 6, 2))
    kernels.rollout_mean(p0, v0, u, 0.1, path_a)
    kernels.rollout_mean.py_func(p0, v0, u, 0.1, path_b)
    np.testing.assert_allclose(path_a, path_b, rtol=1e-12)
    np.testing.assert_array_equal(path_a[:, 0], p0)
    out_p, out_v = np.zeros((3, 2)), np.zeros((3, 2))
    kernels.propagate_state(p0, v0, u[0], 0.07, out_p, out_v)
    np.testing.assert_allclose(out_v, v0 + 0.07 * u[0])
    np.testing.assert_allclose(out_p, p0 + 0.07 * v0 + 0.5 * 0.07**2 * u[0])


def test_killed_particles_get_no_weight():
    costs_k = np.array([np.inf, 3.0, np.inf, 4.0])
    w = np.zeros(4)
    ess = kernels.normalized_weights(costs_k, 1.0, w)
    assert w[0] == w[2] == 0.0
    assert w.sum() == pytest.approx(1.0)
    assert 1.0 <= ess <= 2.0
    assert kernels.normalized_weights(np.full(3, np.inf), 1.0, np.zeros(3)) == 0.0


def test_antithetic_noise_pairs_lanes_with_opposite_signs():
    lanes = kernels.LANES
    half = lanes // 2
    key = kernels.key_words(3, 7)
    sig = np.float32(0.25)
    stride = np.uint32(4 * 3)
    # antithetic blocks store the first lane of each pair only
    pairs = np.zeros((4, 3, 2, half), np.float32)
    kernels._noise_block(2 * lanes, sig, stride, *key, True, pairs)
    # the pair draws are the independent draws of samples b0 / 2 .. b0 / 2 + LANES / 2
    # (to an ulp: the noise loop's two Box-Muller chains may be contracted differently
    # under fastmath, and a lane sits in the other chain in the other layout)
    plain = np.zeros((4, 3, 2, lanes), np.float32)
    kernels._noise_block(lanes, sig, stride, *key, False, plain)
    np.testing.assert_allclose(pairs, plain[..., :half], rtol=1e-6, atol=1e-7)
    assert np.all(pairs != 0.0)
    # the rollout gives lane half + ln the opposite noise of lane ln
    dt = np.float32(0.1)
    u = np.full((4, 3, 2), 0.5)
    for xi in (pairs, plain):
        st = np.zeros((4, 3, lanes), np.float32)
        lane = np.zeros((2, 3, lanes), np.float32)
        kernels._step_block(0, u, dt, st, xi, lane, True)
        noise = np.concatenate((xi[0], -xi[0]), axis=-1) if xi is pairs else xi[0]
        np.testing.assert_allclose(st[2:], 0.05 + noise.transpose(1, 0, 2), rtol=1e-6)
        np.testing.assert_allclose(st[:2], dt * st[2:], rtol=1e-6)
        np.testing.assert_allclose(lane[1], 0.5 * noise.sum(axis=1), rtol=1e-5)


def test_capped_ring_term_is_continuous_with_its_slope():
    cost = HoldingPatternParams(radius_m=100.0, two_sided=True, ring_exp_up_to_m=3.0)
    h = 1e-6
    for edge in (97.0, 103.0):
        below, at, above = cost.ring_cost(np.array([edge - h, edge, edge + h]))
        assert at == pytest.approx(math.exp(3.0), rel=1e-12)
        assert abs(above - at) / h == pytest.approx(abs(at - below) / h, rel=1e-4)
    # the take-off circle of 100 vehicles, 28.4 m inside: a slope, not exp(28)
    assert cost.ring_cost(np.array([71.6]))[0] == pytest.approx(math.exp(3.0) * 26.4)
    paper = HoldingPatternParams(radius_m=7.0)
    np.testing.assert_allclose(paper.ring_cost(np.array([5.0, 9.0])), np.exp([-2, 2]))
    with pytest.raises(ValueError, match="ring_exp_up_to_m"):
        HoldingPatternParams(ring_exp_up_to_m=0.0)


@pytest.mark.parametrize(("swarm", "antithetic"), [(False, False), (True, True)])
def test_ghost_pairs_add_the_pair_cost_against_a_fixed_path(swarm, antithetic):
    """Each (own m, ghost g) pair adds c_hit / max(|p_m - g_t|, d_min) per step,
    against a float64 rollout of each sample's own noise; ghosts left out of the
    pair list add nothing."""
    n_samples, n_steps, n_veh = 200, 4, 3
    plain = _sample_args(n_samples, n_steps, n_veh, swarm=swarm, antithetic=antithetic)
    ghost = list(
        _sample_args(n_samples, n_steps, n_veh, swarm=swarm, antithetic=antithetic)
    )
    rng = np.random.default_rng(3)
    paths = rng.normal(0.0, 2.0, (n_steps, 2, 2))  # (T, G, 2): two ghosts
    pairs = np.array([[0, 1], [2, 0], [2, 1]], np.int64)  # ghost 0 misses m = 0, 1
    c_hit, d_min = 7.0, 0.5
    ghost[10], ghost[11], ghost[12] = paths, pairs, len(pairs)
    ghost[13], ghost[14] = c_hit, d_min
    kernels.sample_and_weigh(*plain)
    kernels.sample_and_weigh(*ghost)
    dt = plain[15]
    positions = _rollouts(plain, n_samples, antithetic)
    expected = np.zeros(n_samples)
    for m, g in pairs:
        gap = positions[:, :, m, :] - paths[None, :, g, :]
        expected += dt * np.sum(c_hit / np.maximum(np.hypot(*gap.T).T, d_min), axis=1)
    np.testing.assert_allclose(ghost[-3] - plain[-3], expected, rtol=1e-4, atol=1e-4)
