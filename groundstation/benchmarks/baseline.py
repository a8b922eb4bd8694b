"""Plain vectorized NumPy implementation of Algorithm 1: the in-project baseline.

The same problem as ``PathIntegralPlanner`` (semi-implicit Euler double integrator,
the holding-pattern cost, the gamma term, the importance control shifted one step
per replan, the command lead; no swirl prior, no latency prediction), written the
way one would write it first with NumPy: draw all the noise with a Generator, roll
out with cumulative sums, evaluate the cost with broadcasting. Float64, no numba.
Samples are processed in slices so that the pairwise term's (K, T, M, M) temporaries
stay within ``max_elements``. Used by ``bench.py`` for the side-by-side timing and by
the tests as an independent check of the kernels' statistics.

Conclusion: written this way, Algorithm 1 takes 430-490 ms a replan at M = 10,
N = 10^4, T = 15, 130-200 times the kernels' time, and the gap grows with M
(180-210x at M = 30, 250-310x at M = 100 with N = 10^3); at N = 10^4 it misses the
15 Hz period from M = 3 on (70 ms). The side-by-side tables are in
docs/planner-tuning.md ("Speed").
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PlannerConfig

FloatArray = npt.NDArray[np.float64]


class NumpyPathIntegral:
    """Algorithm 1 with NumPy arrays (holding-pattern cost only)."""

    def __init__(
        self,
        config: PlannerConfig,
        num_vehicles: int,
        cost: HoldingPatternParams | None = None,
        max_elements: int = 4_000_000,
    ) -> None:
        self.config = config
        self.cost = cost or HoldingPatternParams()
        self.m = num_vehicles
        self.u = np.zeros((config.horizon_steps, num_vehicles, 2))
        self.rng = np.random.default_rng(config.seed)
        per_sample = config.horizon_steps * num_vehicles * max(num_vehicles, 4)
        self.slice = max(1, max_elements // per_sample)
        self.iu = np.triu_indices(num_vehicles, k=1)
        self.first_control = np.zeros((num_vehicles, 2))

    def state_costs(self, p: FloatArray, v: FloatArray) -> FloatArray:
        """r_HP of (K, T, M, 2) states -> (K, T)."""
        c = self.cost
        speed = np.sqrt(np.sum(v * v, axis=-1))
        dist = np.sqrt(np.sum(p * p, axis=-1))
        r = np.sum(
            np.exp(speed - c.vmax_mps) + np.exp(c.vmin_mps - speed) + c.ring_cost(dist),
            axis=-1,
        )
        if self.m > 1:
            i, j = self.iu
            d = p[:, :, i, :] - p[:, :, j, :]
            pair = np.sqrt(np.sum(d * d, axis=-1))
            r = r + np.sum(c.c_hit / np.maximum(pair, c.min_distance_m), axis=-1)
        return np.asarray(r)

    def plan(
        self, positions_m: FloatArray, velocities_mps: FloatArray
    ) -> tuple[FloatArray, float]:
        """One replan; returns (velocity command (M, 2), ESS)."""
        cfg = self.config
        k_total, t_steps, dt = cfg.num_samples, cfg.horizon_steps, cfg.dt_s
        lam, sig2 = cfg.temperature, cfg.noise_variance
        r_gain = lam / sig2
        u = self.u
        costs = np.empty(k_total)
        noise = np.empty((k_total, t_steps, self.m, 2))
        ctrl = 0.5 * r_gain * dt * float(np.sum(u * u))
        for lo in range(0, k_total, self.slice):
            hi = min(k_total, lo + self.slice)
            xi = self.rng.standard_normal((hi - lo, t_steps, self.m, 2))
            xi *= np.sqrt(sig2 * dt)
            noise[lo:hi] = xi
            v = velocities_mps[None, None] + np.cumsum(u[None] * dt + xi, axis=1)
            p = positions_m[None, None] + np.cumsum(v * dt, axis=1)
            s = np.sum(self.state_costs(p, v), axis=1) * dt + ctrl
            s += cfg.gamma * r_gain * np.einsum("tmd,ktmd->k", u, xi)
            costs[lo:hi] = s
        w = np.exp(-(costs - costs.min()) / lam)
        w /= w.sum()
        ustar = u + np.einsum("k,ktmd->tmd", w, noise) / dt
        self.first_control = ustar[0]
        lead = cfg.command_lead_s or cfg.replan_period_s
        command = velocities_mps + ustar[0] * lead
        tail = ustar[-1:] if cfg.shift_fill == "repeat" else np.zeros_like(ustar[-1:])
        self.u = np.concatenate([ustar[1:], tail], axis=0)  # one step per replan
        return command, float(1.0 / np.sum(w * w))
