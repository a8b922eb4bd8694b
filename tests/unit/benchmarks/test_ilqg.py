"""iLQG on the planner's point-mass model: LQR match, exact derivatives, the gap."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from groundstation.benchmarks.ilqg import (
    MPC_CONFIG,
    Array,
    IlqgConfig,
    IlqgProblem,
    QuadraticCost,
    SmoothDrunkenCost,
    SmoothHoldingCost,
    drunken_problems,
    ilqg,
    ilqg_homotopy,
    ilqg_mpc_step,
    point_mass_matrices,
    rollout,
    shift_controls,
)


def _lqr_controls(
    a: Array, b: Array, q: Array, r: Array, qf: Array, x0: Array, steps: int
) -> Array:
    """Finite-horizon LQR of sum_{s<T} 1/2 (x_{s+1}' Q x_{s+1} + u_s' R u_s)
    + 1/2 x_T' Qf x_T, by the discrete Riccati recursion, flown from x0."""
    p = q + qf
    gains = []
    for s in range(steps - 1, -1, -1):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        q_s = q if s > 0 else np.zeros_like(q)
        p = q_s + a.T @ p @ (a - b @ k)
        p = 0.5 * (p + p.T)
        gains.append(k)
    gains.reverse()
    x = x0.copy()
    us = []
    for k in gains:
        u = -k @ x
        us.append(u)
        x = a @ x + b @ u
    return np.array(us)


@pytest.mark.parametrize("num_vehicles", [1, 2])
def test_one_iteration_on_lq_problem_is_finite_horizon_lqr(num_vehicles: int) -> None:
    dt, steps, rw = 0.1, 30, 0.7
    running = QuadraticCost(num_vehicles, q_pos=1.3, q_vel=0.4)
    terminal = QuadraticCost(num_vehicles, q_pos=5.0, q_vel=2.0)
    problem = IlqgProblem(
        num_vehicles, running, steps, dt_s=dt, control_weight=rw, terminal_cost=terminal
    )
    rng = np.random.default_rng(3)
    x0 = rng.normal(scale=3.0, size=4 * num_vehicles)
    result = ilqg(problem, x0, config=IlqgConfig(max_iterations=1, mu_init=0.0))

    a, b = point_mass_matrices(num_vehicles, dt)
    q = np.diag(2.0 * dt * np.tile([1.3, 1.3, 0.4, 0.4], num_vehicles))
    qf = np.diag(2.0 * np.tile([5.0, 5.0, 2.0, 2.0], num_vehicles))
    r = rw * dt * np.eye(2 * num_vehicles)
    expected = _lqr_controls(a, b, q, r, qf, x0, steps)
    assert result.costs[1] < result.costs[0]
    np.testing.assert_allclose(result.controls, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.states, rollout(problem, x0, expected), atol=1e-9)


def _fd_check(
    cost: QuadraticCost | SmoothDrunkenCost | SmoothHoldingCost, x: Array
) -> None:
    h = 1e-6
    eye = np.eye(x.size)
    g_fd = np.array(
        [(cost.value(x + h * e) - cost.value(x - h * e)) / (2 * h) for e in eye]
    )
    h_fd = np.array(
        [(cost.gradient(x + h * e) - cost.gradient(x - h * e)) / (2 * h) for e in eye]
    )
    g, hess = cost.gradient(x), cost.hessian(x)
    scale_g = 1.0 + np.max(np.abs(g))
    scale_h = 1.0 + np.max(np.abs(hess))
    np.testing.assert_allclose(g, g_fd, atol=1e-6 * scale_g)
    np.testing.assert_allclose(hess, h_fd, atol=1e-5 * scale_h)
    np.testing.assert_allclose(hess, hess.T, atol=1e-12 * scale_h)


POINTS = [
    (0.0, 0.0),
    (7.6, 0.2),  # at the building's face
    (10.0, -4.75),  # in the gap
    (12.3, 6.4),  # off a corner
    (9.0, 1.0),  # inside the building
    (10.0, -8.0),  # inside the wall
    (19.5, 0.3),  # near the target
]


@pytest.mark.parametrize("point", POINTS)
def test_drunken_derivatives_match_finite_differences(
    point: tuple[float, float],
) -> None:
    rng = np.random.default_rng(int(10 * point[0] + point[1]) % 1000)
    for cost in (
        SmoothDrunkenCost(),
        SmoothDrunkenCost(obstacle_rho_m=1.0, max_kappa_m=1.0),
    ):
        x = np.array([point[0], point[1], *rng.normal(size=2)])
        _fd_check(cost, x)
    two = SmoothDrunkenCost(num_vehicles=2)
    x2 = np.array([point[0], point[1], 1.0, -0.5, 10.0 - point[0], point[1] - 3, 0, 2])
    _fd_check(two, x2)


def test_quadratic_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(1)
    _fd_check(QuadraticCost(2, q_pos=1.5, q_vel=0.3), rng.normal(size=8))


def _dense_path(states: Array, per_step: int = 50) -> Array:
    """Positions between the steps: p moves linearly with v_{s+1} over a step."""
    return np.concatenate(
        [
            np.linspace(states[s, :2], states[s + 1, :2], per_step, endpoint=False)
            for s in range(states.shape[0] - 1)
        ]
        + [states[-1:, :2]]
    )


def _crossings_y(path: Array, x_line: float) -> list[float]:
    ys = []
    for p, q in itertools.pairwise(path):
        if (p[0] - x_line) * (q[0] - x_line) <= 0.0 and p[0] != q[0]:
            t = (x_line - p[0]) / (q[0] - p[0])
            ys.append(float(p[1] + t * (q[1] - p[1])))
    return ys


def test_drunken_quadrotor_takes_the_gap() -> None:
    dt, horizon_s = 0.1, 8.0
    problems = drunken_problems(round(horizon_s / dt), dt)
    result = ilqg_homotopy(problems, np.zeros(4))
    assert result.converged
    path = _dense_path(result.states)
    checker = SmoothDrunkenCost()
    clearance = min(checker.signed_distance_m(p) for p in path)
    assert clearance > 0.0
    crossings = _crossings_y(path, 10.0)
    assert len(crossings) == 1
    assert -5.5 <= crossings[0] <= -4.0
    final = float(np.hypot(*(result.states[-1, :2] - np.array([20.0, 0.0]))))
    assert final < 2.0


def test_the_sharp_penalty_alone_stops_at_the_building() -> None:
    """Why the homotopy: from u = 0 the sharp problem alone ends at the face."""
    problem = drunken_problems(80, 0.1, schedule=((0.15, 0.1),))[0]
    result = ilqg(problem, np.zeros(4))
    assert result.states[-1, 0] < 8.0
    assert abs(result.states[-1, 1]) < 1e-6


def test_mpc_step_flies_on_from_the_shifted_plan() -> None:
    dt = 0.1
    problems = drunken_problems(80, dt)
    plan = ilqg_homotopy(problems, np.zeros(4)).controls
    a, b = point_mass_matrices(1, dt)
    x = np.zeros(4)
    checker = SmoothDrunkenCost()
    for _ in range(10):
        result = ilqg_mpc_step(x, plan, problems[-1])
        plan = result.controls
        x = a @ x + b @ plan[0]
        assert checker.signed_distance_m(x[:2]) > 0.0
    assert x[0] > 0.2
    assert result.costs[-1] <= result.costs[0]


def test_shift_controls_fills_the_tail_with_zeros() -> None:
    u = np.arange(10.0).reshape(5, 2)
    np.testing.assert_array_equal(shift_controls(u, 2)[:3], u[2:])
    np.testing.assert_array_equal(shift_controls(u, 2)[3:], 0.0)
    np.testing.assert_array_equal(shift_controls(u, 7), 0.0)


def test_holding_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(5)
    for x in (rng.normal(scale=3.0, size=16), np.zeros(16) + 0.1 * np.arange(16)):
        _fd_check(SmoothHoldingCost(4), x)


def test_holding_cost_is_the_planners_within_the_smoothing() -> None:
    from groundstation.planner.costs import HoldingPatternParams

    rng = np.random.default_rng(6)
    x = rng.normal(scale=4.0, size=12)
    exact = HoldingPatternParams()
    p, v = x.reshape(3, 4)[:, :2], x.reshape(3, 4)[:, 2:]
    speed, dist = np.hypot(*v.T), np.hypot(*p.T)
    r = np.sum(np.exp(speed - 3.0) + np.exp(1.0 - speed) + np.exp(dist - 7.0))
    for i, j in itertools.combinations(range(3), 2):
        r += exact.c_hit / np.hypot(*(p[i] - p[j]))
    assert SmoothHoldingCost(3).value(x) == pytest.approx(r, rel=1e-3)


def test_mpc_step_is_bounded_and_keeps_the_plan_finite() -> None:
    """Warm-started, a replan of the drunken quadrotor's 3 s plan does at most
    MPC_CONFIG's iterations and never lets the cost grow over its warm start (its
    time per replan is the reproduce bench's business, not a unit test's)."""
    dt = 1.0 / 15.0
    problems = drunken_problems(45, dt)
    plan = ilqg_homotopy(problems, np.zeros(4)).controls
    a, b = point_mass_matrices(1, dt)
    x = np.zeros(4)
    for _ in range(15):
        result = ilqg_mpc_step(x, plan, problems[-1])
        assert result.iterations <= MPC_CONFIG.max_iterations
        assert np.isfinite(result.controls).all()
        assert result.costs[-1] <= result.costs[0] + 1e-9
        plan = result.controls
        x = a @ x + b @ plan[0]
