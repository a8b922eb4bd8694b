"""iLQG (Todorov & Li 2005) on the planner's point-mass model: the paper's baseline.

The finite-horizon problem is the PI planner's, without its noise (iLQG's local
linear-quadratic approximation is certainty equivalent, so the plan does not
depend on sigma_u^2). Each vehicle is the discrete double integrator of
``planner/mppi.py``, semi-implicit Euler with step dt:

    v_{s+1} = v_s + u_s dt,    p_{s+1} = p_s + v_{s+1} dt,

with state x = (p_x, p_y, v_x, v_y) per vehicle (stacked) and control u the
acceleration (2 per vehicle). The cost of a control sequence u_0 .. u_{T-1} is

    J = sum_{s=0}^{T-1} [r(x_{s+1}) dt + 1/2 u_s' R u_s dt] + phi(x_T),

the state cost taken on the states the rollout visits, as in the PI planner;
R = R_scalar I (the planner's lambda / sigma_u^2) and phi an optional terminal
cost. Derivatives are written analytically: the model is linear (A and B are
constants) and the costs are sums of simple terms, so the exact gradients and
Hessians are a few lines each, fast, and need no autodiff dependency.

The algorithm: roll out the current controls; backward pass of the local LQ
problem with Levenberg-Marquardt regularisation Q_uu + mu I (mu raised when
Q_uu is not positive definite, lowered after a successful step); forward pass
with a backtracking line search on alpha, u = u_bar + alpha k + K (x - x_bar),
accepting a step whose actual decrease is a fixed fraction of the predicted one;
stop on a relative cost change below ``tolerance``. Initialised with u = 0. On a
linear-quadratic problem the first iteration (alpha = 1, mu = 0) is exactly the
finite-horizon LQR solution.

The drunken quadrotor's hard boxes are replaced by a smooth proximity penalty
w_o exp(-(d - margin) / rho) on a smoothed signed distance d to each box (smooth
|.| per axis, log-sum-exp for the max over axes, shifted so that d never
overestimates the true distance), and the target term is w sqrt(|p - t|^2 + eps^2).
From u = 0 at rest at (0, 0), iLQG on the sharp penalty (rho = 0.15 m,
kappa = 0.1 m) stops at the building's west face on y = 0: the start and target
lie on one line through the building, the log-sum-exp is dominated by the x face
there, so the y gradient is nil and the face is a saddle the local LQ steps do
not leave. ``ilqg_homotopy`` removes that without a hand-made initial guess:
it solves first with a broad penalty (rho = kappa = 1 m), where the building's
centre (y = 1) lying north of the line pushes the plan south, and warm-starts
each sharper problem from the last. The route found then goes through the
1.5 m gap (the shortest route, as in the paper); the route round the north of
the building is another local minimum, reached from an initialisation that
already goes north.

``ilqg_mpc_step`` replans from the current state with the previous plan shifted
as the warm start and a bounded number of iterations, to be flown at the PI
planner's replan rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import Box, DrunkenQuadrotorParams

Array = npt.NDArray[np.float64]

_DRUNKEN = DrunkenQuadrotorParams()


class StateCost(Protocol):
    """r(x) (or phi(x)) on the stacked state x, with its exact derivatives."""

    def value(self, x: Array) -> float: ...

    def gradient(self, x: Array) -> Array: ...

    def hessian(self, x: Array) -> Array: ...


def point_mass_matrices(num_vehicles: int, dt_s: float) -> tuple[Array, Array]:
    """(A, B) of x_{s+1} = A x_s + B u_s for the stacked semi-implicit Euler model."""
    a1 = np.array(
        [[1.0, 0.0, dt_s, 0.0], [0.0, 1.0, 0.0, dt_s], [0, 0, 1, 0], [0, 0, 0, 1]],
        dtype=np.float64,
    )
    b1 = np.array(
        [[dt_s**2, 0.0], [0.0, dt_s**2], [dt_s, 0.0], [0.0, dt_s]], dtype=np.float64
    )
    eye = np.eye(num_vehicles)
    kron_a: Array = np.kron(eye, a1).astype(np.float64)
    kron_b: Array = np.kron(eye, b1).astype(np.float64)
    return kron_a, kron_b


@dataclass(frozen=True)
class QuadraticCost:
    """r = sum_i q_pos |p_i|^2 + q_vel |v_i|^2 (the LQ test problem)."""

    num_vehicles: int
    q_pos: float = 1.0
    """[1/(m^2 s)]"""
    q_vel: float = 0.0
    """[s/m^2]"""

    def _diag(self) -> Array:
        one = np.array([self.q_pos, self.q_pos, self.q_vel, self.q_vel])
        return np.tile(one, self.num_vehicles)

    def value(self, x: Array) -> float:
        return float(np.dot(self._diag(), x * x))

    def gradient(self, x: Array) -> Array:
        return 2.0 * self._diag() * x

    def hessian(self, x: Array) -> Array:
        return np.diag(2.0 * self._diag())


@dataclass(frozen=True)
class SmoothDrunkenCost:
    """Drunken quadrotor, smoothed: w sqrt(|p - t|^2 + eps^2) + box proximity.

    Per vehicle and box: w_o exp(-(d - margin) / rho), d the smoothed signed
    distance to the box (negative inside), d <= the true signed distance.
    """

    num_vehicles: int = 1
    target_m: tuple[float, float] = _DRUNKEN.target_m
    target_weight: float = _DRUNKEN.target_weight
    """w [cost / (m s)]."""
    target_eps_m: float = 0.5
    """eps, smoothing of the distance to the target [m]."""
    obstacles: tuple[Box, ...] = _DRUNKEN.obstacles
    obstacle_weight: float = 10.0
    """w_o, penalty at d = margin [cost / s]."""
    obstacle_rho_m: float = 0.15
    """rho, decay length of the penalty [m]."""
    obstacle_margin_m: float = 0.0
    """Distance at which the penalty equals w_o [m]."""
    abs_delta_m: float = 0.05
    """delta of the smooth |x| = sqrt(x^2 + delta^2) - delta [m]."""
    max_kappa_m: float = 0.1
    """kappa of the log-sum-exp max over the two axes [m]."""

    def _box_terms(self, p: Array) -> tuple[float, Array, Array]:
        """(value, gradient (2,), Hessian (2, 2)) of the obstacle penalty at p."""
        val = 0.0
        grad = np.zeros(2)
        hess = np.zeros((2, 2))
        dl, kap = self.abs_delta_m, self.max_kappa_m
        for x0, x1, y0, y1 in self.obstacles:
            c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            h = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
            e = p - c
            s = np.sqrt(e * e + dl * dl)
            q = s - dl - h
            dq = e / s
            d2q = dl * dl / s**3
            m = float(np.max(q))
            w = np.exp((q - m) / kap)
            sw = float(np.sum(w))
            pi = w / sw
            d = m + kap * math.log(sw) - kap * math.log(2.0)
            # d = kap log sum exp(q_i / kap) - kap log 2; dd/dq = pi,
            # d2d/dq2 = (diag(pi) - pi pi') / kap
            g_d = pi * dq
            h_d = (np.diag(pi) - np.outer(pi, pi)) / kap * np.outer(dq, dq)
            h_d += np.diag(pi * d2q)
            b = self.obstacle_weight * math.exp(
                -(d - self.obstacle_margin_m) / self.obstacle_rho_m
            )
            r = self.obstacle_rho_m
            val += b
            grad += -b / r * g_d
            hess += b / (r * r) * np.outer(g_d, g_d) - b / r * h_d
        return val, grad, hess

    def _target_terms(self, p: Array) -> tuple[float, Array, Array]:
        e = p - np.asarray(self.target_m)
        n = math.sqrt(float(e @ e) + self.target_eps_m**2)
        w = self.target_weight
        return w * n, w * e / n, w * (np.eye(2) / n - np.outer(e, e) / n**3)

    def _terms(self, x: Array) -> tuple[float, Array, Array]:
        val = 0.0
        grad = np.zeros_like(x)
        hess = np.zeros((x.size, x.size))
        for i in range(self.num_vehicles):
            sl = slice(4 * i, 4 * i + 2)
            p = x[sl]
            v1, g1, h1 = self._target_terms(p)
            v2, g2, h2 = self._box_terms(p)
            val += v1 + v2
            grad[sl] = g1 + g2
            hess[sl, sl] = h1 + h2
        return val, grad, hess

    def value(self, x: Array) -> float:
        return self._terms(x)[0]

    def gradient(self, x: Array) -> Array:
        return self._terms(x)[1]

    def hessian(self, x: Array) -> Array:
        return self._terms(x)[2]

    def signed_distance_m(self, p: Array) -> float:
        """Exact signed distance from p to the nearest box [m] (negative inside)."""
        best = math.inf
        for x0, x1, y0, y1 in self.obstacles:
            qx = max(x0 - p[0], p[0] - x1)
            qy = max(y0 - p[1], p[1] - y1)
            out = math.hypot(max(qx, 0.0), max(qy, 0.0))
            best = min(best, out + min(max(qx, qy), 0.0))
        return best


@dataclass(frozen=True)
class IlqgProblem:
    """The finite-horizon problem: model, horizon, running and terminal cost."""

    num_vehicles: int
    state_cost: StateCost
    horizon_steps: int
    dt_s: float = 1.0 / 15.0
    control_weight: float = 1.0
    """R = control_weight I, as lambda / sigma_u^2 in the PI planner [s^3/m^2]."""
    terminal_cost: StateCost | None = None


@dataclass(frozen=True)
class IlqgConfig:
    """Tunables of the optimiser."""

    max_iterations: int = 200
    tolerance: float = 1e-6
    """Stop when |J_old - J_new| / |J_old| falls below this."""
    mu_init: float = 0.0
    mu_min: float = 1e-6
    mu_max: float = 1e10
    mu_factor: float = 4.0
    alphas: tuple[float, ...] = tuple(0.5**k for k in range(11))
    accept_ratio: float = 1e-4
    """Accept a step whose actual decrease is this fraction of the predicted."""


@dataclass
class IlqgResult:
    """Controls (T, nu), trajectory (T + 1, nx), and the cost per iteration."""

    controls: Array
    states: Array
    costs: list[float] = field(default_factory=list)
    iterations: int = 0
    converged: bool = False
    feedback: Array | None = None
    """K (T, nu, nx) of the last backward pass."""


def rollout(problem: IlqgProblem, x0: Array, controls: Array) -> Array:
    """States x_0 .. x_T under the controls, open loop."""
    a, b = point_mass_matrices(problem.num_vehicles, problem.dt_s)
    xs = np.empty((controls.shape[0] + 1, x0.size))
    xs[0] = x0
    for s in range(controls.shape[0]):
        xs[s + 1] = a @ xs[s] + b @ controls[s]
    return xs


def total_cost(problem: IlqgProblem, states: Array, controls: Array) -> float:
    """J of the module docstring."""
    dt = problem.dt_s
    j = 0.5 * problem.control_weight * dt * float(np.sum(controls * controls))
    for x in states[1:]:
        j += dt * problem.state_cost.value(x)
    if problem.terminal_cost is not None:
        j += problem.terminal_cost.value(states[-1])
    return j


def _backward(
    problem: IlqgProblem, states: Array, controls: Array, mu: float
) -> tuple[Array, Array, float, float] | None:
    """(k, K, dV1, dV2) or None when some Q_uu + mu I is not positive definite."""
    a, b = point_mass_matrices(problem.num_vehicles, problem.dt_s)
    dt = problem.dt_s
    n_t, nu = controls.shape
    r_uu = problem.control_weight * dt * np.eye(nu)
    x_t = states[-1]
    v_x = dt * problem.state_cost.gradient(x_t)
    v_xx = dt * problem.state_cost.hessian(x_t)
    if problem.terminal_cost is not None:
        v_x = v_x + problem.terminal_cost.gradient(x_t)
        v_xx = v_xx + problem.terminal_cost.hessian(x_t)
    k = np.zeros((n_t, nu))
    big_k = np.zeros((n_t, nu, states.shape[1]))
    dv1 = dv2 = 0.0
    for s in range(n_t - 1, -1, -1):
        l_x = dt * problem.state_cost.gradient(states[s]) if s > 0 else 0.0
        l_xx = dt * problem.state_cost.hessian(states[s]) if s > 0 else 0.0
        q_x = l_x + a.T @ v_x
        q_u = r_uu @ controls[s] + b.T @ v_x
        q_xx = l_xx + a.T @ v_xx @ a
        q_ux = b.T @ v_xx @ a
        q_uu = r_uu + b.T @ v_xx @ b
        q_uu_reg = q_uu + mu * np.eye(nu)
        try:
            chol = np.linalg.cholesky(0.5 * (q_uu_reg + q_uu_reg.T))
        except np.linalg.LinAlgError:
            return None
        rhs = np.column_stack([q_u, q_ux])
        sol = -np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))
        k[s], big_k[s] = sol[:, 0], sol[:, 1:]
        ks, kk = k[s], big_k[s]
        dv1 += float(ks @ q_u)
        dv2 += 0.5 * float(ks @ q_uu @ ks)
        v_x = q_x + kk.T @ q_uu @ ks + kk.T @ q_u + q_ux.T @ ks
        v_xx = q_xx + kk.T @ q_uu @ kk + kk.T @ q_ux + q_ux.T @ kk
        v_xx = 0.5 * (v_xx + v_xx.T)
    return k, big_k, dv1, dv2


def _forward(
    problem: IlqgProblem,
    states: Array,
    controls: Array,
    k: Array,
    big_k: Array,
    alpha: float,
) -> tuple[Array, Array]:
    a, b = point_mass_matrices(problem.num_vehicles, problem.dt_s)
    xs = np.empty_like(states)
    us = np.empty_like(controls)
    xs[0] = states[0]
    for s in range(controls.shape[0]):
        us[s] = controls[s] + alpha * k[s] + big_k[s] @ (xs[s] - states[s])
        xs[s + 1] = a @ xs[s] + b @ us[s]
    return xs, us


def ilqg(
    problem: IlqgProblem,
    x0: Array,
    u_init: Array | None = None,
    config: IlqgConfig | None = None,
) -> IlqgResult:
    """Solve the problem from x0, starting from u_init (default u = 0)."""
    cfg = config or IlqgConfig()
    nu = 2 * problem.num_vehicles
    x0 = np.asarray(x0, dtype=np.float64).ravel()
    if u_init is None:
        u = np.zeros((problem.horizon_steps, nu))
    else:
        u = np.array(u_init, dtype=np.float64).reshape(problem.horizon_steps, nu)
    xs = rollout(problem, x0, u)
    j = total_cost(problem, xs, u)
    result = IlqgResult(controls=u, states=xs, costs=[j])
    mu = cfg.mu_init
    for it in range(1, cfg.max_iterations + 1):
        result.iterations = it
        back = _backward(problem, xs, u, mu)
        while back is None:
            mu = max(cfg.mu_min, mu * cfg.mu_factor)
            if mu > cfg.mu_max:
                return result
            back = _backward(problem, xs, u, mu)
        k, big_k, dv1, dv2 = back
        if -dv1 <= 1e-14 * max(abs(j), 1.0):
            # no predicted decrease: the local LQ problem is solved
            result.converged = True
            result.feedback = big_k
            return result
        accepted = False
        for alpha in cfg.alphas:
            expected = -(alpha * dv1 + alpha * alpha * dv2)
            if expected <= 0.0:
                continue
            xs_new, u_new = _forward(problem, xs, u, k, big_k, alpha)
            j_new = total_cost(problem, xs_new, u_new)
            if (j - j_new) / expected > cfg.accept_ratio:
                accepted = True
                break
        if not accepted:
            mu = max(cfg.mu_min, mu * cfg.mu_factor)
            if mu > cfg.mu_max:
                return result
            continue
        rel = abs(j - j_new) / max(abs(j), 1e-300)
        xs, u, j = xs_new, u_new, j_new
        mu = mu / cfg.mu_factor if mu > cfg.mu_min else 0.0
        result.controls, result.states, result.feedback = u, xs, big_k
        result.costs.append(j)
        if rel < cfg.tolerance:
            result.converged = True
            return result
    return result


DRUNKEN_SMOOTHING_SCHEDULE: tuple[tuple[float, float], ...] = ((1.0, 1.0), (0.15, 0.1))
"""(rho, kappa) [m] of ``ilqg_homotopy`` for the drunken quadrotor: broad, then
the default sharp penalty."""


def ilqg_homotopy(
    problems: list[IlqgProblem],
    x0: Array,
    u_init: Array | None = None,
    config: IlqgConfig | None = None,
) -> IlqgResult:
    """Solve each problem in turn, each warm-started by the last one's controls.

    The result is that of the last problem, with the costs and iterations of all.
    """
    u = u_init
    costs: list[float] = []
    iterations = 0
    result: IlqgResult | None = None
    for problem in problems:
        result = ilqg(problem, x0, u_init=u, config=config)
        u = result.controls
        costs.extend(result.costs)
        iterations += result.iterations
    if result is None:
        raise ValueError("ilqg_homotopy needs at least one problem")
    result.costs, result.iterations = costs, iterations
    return result


def drunken_problems(
    horizon_steps: int,
    dt_s: float,
    schedule: tuple[tuple[float, float], ...] = DRUNKEN_SMOOTHING_SCHEDULE,
    cost: SmoothDrunkenCost | None = None,
    control_weight: float = 1.0,
) -> list[IlqgProblem]:
    """The drunken quadrotor at each (rho, kappa) of the schedule, one vehicle."""
    base = cost or SmoothDrunkenCost()
    return [
        IlqgProblem(
            num_vehicles=base.num_vehicles,
            state_cost=replace(base, obstacle_rho_m=rho, max_kappa_m=kappa),
            horizon_steps=horizon_steps,
            dt_s=dt_s,
            control_weight=control_weight,
        )
        for rho, kappa in schedule
    ]


def shift_controls(controls: Array, steps: int) -> Array:
    """The plan advanced by ``steps`` steps, the tail filled with zeros."""
    out = np.zeros_like(controls)
    if steps < controls.shape[0]:
        out[: controls.shape[0] - steps] = controls[steps:]
    return out


def ilqg_mpc_step(
    state: Array,
    u_warm: Array | None,
    problem: IlqgProblem,
    config: IlqgConfig | None = None,
    shift_steps: int = 1,
) -> IlqgResult:
    """One replan from the current state, warm-started by the previous plan.

    ``u_warm`` is the previous tick's plan (None on the first tick): it is shifted
    by ``shift_steps`` (the replan period over dt) before use. Fly
    ``result.controls[0]`` (or the first ``shift_steps``) and pass
    ``result.controls`` back next tick. Bound the work per tick with
    ``config.max_iterations`` (default here: 5).
    """
    cfg = config or IlqgConfig(max_iterations=5)
    warm = None if u_warm is None else shift_controls(u_warm, shift_steps)
    return ilqg(problem, state, u_init=warm, config=cfg)
