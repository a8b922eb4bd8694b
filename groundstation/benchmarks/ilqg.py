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
Hessians are a few lines each, fast, and need no autodiff dependency. They are
evaluated for the whole trajectory at once (``StateCost.terms`` on (T, nx)):
vectorised numpy rather than numba, because the arrays are small (4 M states,
T <= 120 steps), the time went into one Python call per step, and numpy needs
no compilation in the benchmarks' processes.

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
as the warm start and a bounded number of iterations (``MPC_CONFIG``), to be
flown at the PI planner's replan rate. ``SmoothHoldingCost`` is the holding
pattern's r_HP with its norms smoothed, for the MPC comparison of the paper's
Fig. 5c.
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
    """r(x) (or phi(x)) on stacked states, with its exact derivatives.

    ``values`` and ``terms`` take a batch of states (n, nx) at once: the whole
    trajectory is costed in a few array operations, not a Python loop per step.
    """

    def values(self, xs: Array) -> Array: ...

    def terms(self, xs: Array) -> tuple[Array, Array, Array]: ...


class _BatchedCost:
    """value / gradient / hessian of one state from the batched ``terms``."""

    def values(self, xs: Array) -> Array:
        return self.terms(xs)[0]

    def terms(self, xs: Array) -> tuple[Array, Array, Array]:
        raise NotImplementedError

    def value(self, x: Array) -> float:
        return float(self.values(np.asarray(x, dtype=np.float64)[None])[0])

    def gradient(self, x: Array) -> Array:
        g: Array = self.terms(np.asarray(x, dtype=np.float64)[None])[1][0]
        return g

    def hessian(self, x: Array) -> Array:
        h: Array = self.terms(np.asarray(x, dtype=np.float64)[None])[2][0]
        return h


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


def _outer(a: Array, b: Array) -> Array:
    """Batched outer products (..., n) x (..., m) -> (..., n, m)."""
    return a[..., :, None] * b[..., None, :]


@dataclass(frozen=True)
class QuadraticCost(_BatchedCost):
    """r = sum_i q_pos |p_i|^2 + q_vel |v_i|^2 (the LQ test problem)."""

    num_vehicles: int
    q_pos: float = 1.0
    """[1/(m^2 s)]"""
    q_vel: float = 0.0
    """[s/m^2]"""

    def _diag(self) -> Array:
        one = np.array([self.q_pos, self.q_pos, self.q_vel, self.q_vel])
        return np.tile(one, self.num_vehicles)

    def values(self, xs: Array) -> Array:
        return np.asarray((xs * xs) @ self._diag())

    def terms(self, xs: Array) -> tuple[Array, Array, Array]:
        d = self._diag()
        hess = np.broadcast_to(np.diag(2.0 * d), (xs.shape[0], d.size, d.size))
        return self.values(xs), 2.0 * d * xs, hess.copy()


@dataclass(frozen=True)
class SmoothDrunkenCost(_BatchedCost):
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

    def _box_terms(self, p: Array) -> tuple[Array, Array, Array]:
        """(value (n,), gradient (n, 2), Hessian (n, 2, 2)) of the penalty at p."""
        n = p.shape[0]
        val = np.zeros(n)
        grad = np.zeros((n, 2))
        hess = np.zeros((n, 2, 2))
        dl, kap, r = self.abs_delta_m, self.max_kappa_m, self.obstacle_rho_m
        eye = np.eye(2)
        for x0, x1, y0, y1 in self.obstacles:
            c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            h = np.array([(x1 - x0) / 2, (y1 - y0) / 2])
            e = p - c
            s = np.sqrt(e * e + dl * dl)
            q = s - dl - h
            dq = e / s
            d2q = dl * dl / s**3
            m = np.max(q, axis=1)
            w = np.exp((q - m[:, None]) / kap)
            sw = np.sum(w, axis=1)
            pi = w / sw[:, None]
            d = m + kap * np.log(sw) - kap * math.log(2.0)
            # d = kap log sum exp(q_i / kap) - kap log 2; dd/dq = pi,
            # d2d/dq2 = (diag(pi) - pi pi') / kap
            g_d = pi * dq
            h_d = (pi[:, :, None] * eye - _outer(pi, pi)) / kap * _outer(dq, dq)
            h_d += (pi * d2q)[:, :, None] * eye
            b = self.obstacle_weight * np.exp(-(d - self.obstacle_margin_m) / r)
            val += b
            grad += -(b / r)[:, None] * g_d
            hess += (b / (r * r))[:, None, None] * _outer(g_d, g_d)
            hess -= (b / r)[:, None, None] * h_d
        return val, grad, hess

    def _target_terms(self, p: Array) -> tuple[Array, Array, Array]:
        e = p - np.asarray(self.target_m)
        n = np.sqrt(np.sum(e * e, axis=1) + self.target_eps_m**2)
        w = self.target_weight
        g = w * e / n[:, None]
        h = w * (np.eye(2) / n[:, None, None] - _outer(e, e) / (n**3)[:, None, None])
        return w * n, g, h

    def terms(self, xs: Array) -> tuple[Array, Array, Array]:
        xs = np.atleast_2d(xs)
        n, nx = xs.shape
        val = np.zeros(n)
        grad = np.zeros((n, nx))
        hess = np.zeros((n, nx, nx))
        for i in range(self.num_vehicles):
            sl = slice(4 * i, 4 * i + 2)
            p = xs[:, sl]
            v1, g1, h1 = self._target_terms(p)
            v2, g2, h2 = self._box_terms(p)
            val += v1 + v2
            grad[:, sl] = g1 + g2
            hess[:, sl, sl] = h1 + h2
        return val, grad, hess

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
class SmoothHoldingCost(_BatchedCost):
    """The holding pattern's r_HP (paper Eq. 4) with its norms smoothed.

    r = sum_i [exp(|v_i|_e - vmax) + exp(vmin - |v_i|_e) + exp(|p_i|_e - d)]
        + sum_{i<j} c_hit / |p_i - p_j|_e,

    |x|_e = sqrt(|x|^2 + eps^2): twice differentiable everywhere, within eps of
    the planner's cost (``HoldingPatternParams``, one-sided ring term).
    """

    num_vehicles: int
    vmin_mps: float = 1.0
    vmax_mps: float = 3.0
    radius_m: float = 7.0
    c_hit: float = 20.0
    eps_m: float = 0.01
    """eps of the smoothed norms [m or m/s]; the planner's pair floor."""

    def _pairs(self) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], Array]:
        """(i, j) of every pair i < j, and the (pairs, M) incidence (+1 i, -1 j)."""
        ii, jj = np.triu_indices(self.num_vehicles, k=1)
        inc = np.zeros((ii.size, self.num_vehicles))
        inc[np.arange(ii.size), ii] = 1.0
        inc[np.arange(ii.size), jj] = -1.0
        return ii, jj, inc

    def _norms(self, xs: Array) -> tuple[Array, Array, Array, Array, Array]:
        """(p, v (n, M, 2), |p|_e, |v|_e (n, M), pair differences (n, K, 2))."""
        st = xs.reshape(xs.shape[0], self.num_vehicles, 4)
        p, v = st[..., :2], st[..., 2:]
        ii, jj, _ = self._pairs()
        eps2 = self.eps_m**2
        rp = np.sqrt(np.sum(p * p, axis=-1) + eps2)
        rv = np.sqrt(np.sum(v * v, axis=-1) + eps2)
        return p, v, rp, rv, p[:, ii] - p[:, jj]

    def values(self, xs: Array) -> Array:
        xs = np.atleast_2d(xs)
        _, _, rp, rv, e = self._norms(xs)
        q = np.sqrt(np.sum(e * e, axis=-1) + self.eps_m**2)
        single = (
            np.exp(rv - self.vmax_mps)
            + np.exp(self.vmin_mps - rv)
            + np.exp(rp - self.radius_m)
        )
        return np.asarray(np.sum(single, axis=1) + self.c_hit * np.sum(1.0 / q, axis=1))

    def terms(self, xs: Array) -> tuple[Array, Array, Array]:
        xs = np.atleast_2d(xs)
        n, m = xs.shape[0], self.num_vehicles
        p, v, rp, rv, e = self._norms(xs)
        eye = np.eye(2)
        # speed terms: exp(|v| - vmax) + exp(vmin - |v|)
        gv_s = v / rv[..., None]
        hv_s = (eye - _outer(v, v) / (rv * rv)[..., None, None]) / rv[..., None, None]
        e_hi, e_lo = np.exp(rv - self.vmax_mps), np.exp(self.vmin_mps - rv)
        g_v = (e_hi - e_lo)[..., None] * gv_s
        h_v = (e_hi + e_lo)[..., None, None] * _outer(gv_s, gv_s)
        h_v += (e_hi - e_lo)[..., None, None] * hv_s
        # ring term: exp(|p| - d)
        gp_s = p / rp[..., None]
        hp_s = (eye - _outer(p, p) / (rp * rp)[..., None, None]) / rp[..., None, None]
        e_r = np.exp(rp - self.radius_m)
        g_p = e_r[..., None] * gp_s
        h_pp_diag = e_r[..., None, None] * (_outer(gp_s, gp_s) + hp_s)
        # pair terms: c_hit / |p_i - p_j|
        ii, jj, inc = self._pairs()
        q = np.sqrt(np.sum(e * e, axis=-1) + self.eps_m**2)
        c = self.c_hit
        g_pair = -c * e / (q**3)[..., None]
        h_pair = c * (
            3.0 * _outer(e, e) / (q**5)[..., None, None] - eye / (q**3)[..., None, None]
        )
        g_p = g_p + np.einsum("nkc,km->nmc", g_pair, inc)
        h_pp_diag = h_pp_diag + np.einsum("nkab,km->nmab", h_pair, np.abs(inc))
        val = np.sum(e_hi + e_lo + e_r, axis=1) + c * np.sum(1.0 / q, axis=1)
        grad = np.concatenate([g_p, g_v], axis=-1).reshape(n, 4 * m)
        hess5 = np.zeros((n, m, 4, m, 4))
        idx = np.arange(m)
        hess5[:, idx, :2, idx, :2] = np.moveaxis(h_pp_diag, 1, 0)
        hess5[:, idx, 2:, idx, 2:] = np.moveaxis(h_v, 1, 0)
        hess5[:, ii, :2, jj, :2] = -np.moveaxis(h_pair, 1, 0)
        hess5[:, jj, :2, ii, :2] = -np.moveaxis(h_pair, 1, 0)
        return val, grad, hess5.reshape(n, 4 * m, 4 * m)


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
    bu = controls @ b.T
    for s in range(controls.shape[0]):
        xs[s + 1] = a @ xs[s] + bu[s]
    return xs


def total_cost(problem: IlqgProblem, states: Array, controls: Array) -> float:
    """J of the module docstring."""
    dt = problem.dt_s
    j = 0.5 * problem.control_weight * dt * float(np.sum(controls * controls))
    j += dt * float(np.sum(problem.state_cost.values(states[1:])))
    if problem.terminal_cost is not None:
        j += float(problem.terminal_cost.values(states[-1:])[0])
    return j


def _backward(
    problem: IlqgProblem,
    states: Array,
    controls: Array,
    mu: float,
    derivatives: tuple[Array, Array] | None = None,
) -> tuple[Array, Array, float, float] | None:
    """(k, K, dV1, dV2) or None when some Q_uu + mu I is not positive definite.

    ``derivatives``: the state cost's (gradients, Hessians) at states[1:], when
    already computed for this trajectory (they do not depend on mu).
    """
    a, b = point_mass_matrices(problem.num_vehicles, problem.dt_s)
    dt = problem.dt_s
    n_t, nu = controls.shape
    if derivatives is None:
        _, grads, hessians = problem.state_cost.terms(states[1:])
    else:
        grads, hessians = derivatives
    l_x_all = dt * grads
    l_xx_all = dt * hessians
    r_w = problem.control_weight * dt
    eye_u = np.eye(nu)
    v_x = l_x_all[-1].copy()
    v_xx = l_xx_all[-1].copy()
    if problem.terminal_cost is not None:
        _, g_t, h_t = problem.terminal_cost.terms(states[-1:])
        v_x += g_t[0]
        v_xx += h_t[0]
    k = np.zeros((n_t, nu))
    big_k = np.zeros((n_t, nu, states.shape[1]))
    dv1 = dv2 = 0.0
    at, bt = a.T, b.T
    for s in range(n_t - 1, -1, -1):
        vxx_a = v_xx @ a
        bt_vxx = bt @ v_xx
        q_u = r_w * controls[s] + bt @ v_x
        q_ux = bt_vxx @ a
        q_uu = r_w * eye_u + bt_vxx @ b
        q_uu_reg = q_uu + mu * eye_u
        try:
            chol = np.linalg.cholesky(0.5 * (q_uu_reg + q_uu_reg.T))
        except np.linalg.LinAlgError:
            return None
        rhs = np.column_stack([q_u, q_ux])
        sol = -np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))
        ks, kk = sol[:, 0], sol[:, 1:]
        k[s], big_k[s] = ks, kk
        dv1 += float(ks @ q_u)
        dv2 += 0.5 * float(ks @ q_uu @ ks)
        if s == 0:
            break
        q_x = l_x_all[s - 1] + at @ v_x
        q_xx = l_xx_all[s - 1] + at @ vxx_a
        kt_quu = kk.T @ q_uu
        v_x = q_x + kt_quu @ ks + kk.T @ q_u + q_ux.T @ ks
        v_xx = q_xx + kt_quu @ kk + kk.T @ q_ux + q_ux.T @ kk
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
    u_ff = controls + alpha * k
    for s in range(controls.shape[0]):
        us[s] = u_ff[s] + big_k[s] @ (xs[s] - states[s])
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
    derivatives: tuple[Array, Array] | None = None
    for it in range(1, cfg.max_iterations + 1):
        result.iterations = it
        if derivatives is None:
            _, grads, hessians = problem.state_cost.terms(xs[1:])
            derivatives = (grads, hessians)
        back = _backward(problem, xs, u, mu, derivatives)
        while back is None:
            mu = max(cfg.mu_min, mu * cfg.mu_factor)
            if mu > cfg.mu_max:
                return result
            back = _backward(problem, xs, u, mu, derivatives)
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
        derivatives = None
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


MPC_CONFIG = IlqgConfig(
    max_iterations=2, tolerance=1e-4, alphas=(1.0, 0.5, 0.25, 0.125), mu_max=1e8
)
"""The per-tick budget of ``ilqg_mpc_step``: the shifted previous plan is already
near the optimum, so two Newton-like steps and a short line search do."""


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
    ``result.controls`` back next tick. The work per tick is bounded by
    ``config.max_iterations`` (default ``MPC_CONFIG``).
    """
    cfg = config or MPC_CONFIG
    warm = None if u_warm is None else shift_controls(u_warm, shift_steps)
    return ilqg(problem, state, u_init=warm, config=cfg)
