"""PathIntegralPlanner: Algorithm 1 of Gomez et al. (AAAI 2016), MPC with importance
sampling.

The orchestrator of the planner: validates the configuration once, packs the cost,
pre-allocates every buffer, keeps the importance-control sequence between replans and
calls the kernels of ``kernels.py``. No I/O, no threads, no numba here; it must not
import the simulator, zenoh or fastapi.

One replan (``plan``), for the joint state of M vehicles:

1. predict the state to the time the setpoint will apply (``latency_s``);
2. sample K noise sequences, roll out and cost them, weigh them by
   ``w_k = exp(-(S_k - min S)/lambda) / sum`` (``kernels.sample_and_weigh``);
3. ``u*_s = u_s + (1/dt) sum_k w_k dxi_{k,s}``, ESS ``= 1 / sum w^2``;
4. command ``v_ref + u*_0 * command_lead_s`` (paper: ``v_t' = v_t + (t'-t) u*_t``);
5. keep ``u*`` shifted by one replan period as the next importance control.

Vehicle count: ``set_num_vehicles(m)`` re-allocates the buffers and clears the
importance control (the kernels do not recompile: they depend on array types, not
shapes). Scenario parameters: ``set_cost(params)`` takes effect at the next tick.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from groundstation.planner import kernels
from groundstation.planner.costs import (
    CatMouseParams,
    CostParams,
    FormationTransitParams,
    HoldingPatternParams,
)

FloatArray = npt.NDArray[np.float64]

CACHE_LINE_BYTES = 64
"""Alignment of the kernels' lane buffers: one AVX-512 vector, one cache line."""


def aligned_zeros(
    shape: tuple[int, ...], dtype: type[np.generic] = np.float64
) -> npt.NDArray[Any]:
    """np.zeros(shape, dtype) starting on a cache line.

    numpy's large arrays start 16 bytes into a page (malloc's header), so every
    64-byte vector load of a lane loop spanned two cache lines: at that offset the
    replan took 1.15-1.17 times as long (M = 10 exact, M = 100 swarm; AVX-512), and
    the loss changed with each allocation's offset.
    """
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    raw = np.zeros(size + CACHE_LINE_BYTES, dtype=np.uint8)
    start = -raw.ctypes.data % CACHE_LINE_BYTES
    return raw[start : start + size].view(dtype).reshape(shape)


@dataclass(frozen=True)
class PlannerConfig:
    """Tunables of the path-integral planner (defaults: docs/planner-tuning.md)."""

    num_samples: int = 10_000
    """N (K in the kernels), sampled noise sequences per replan (paper: 10^4)."""
    horizon_steps: int = 15
    """T, rollout steps of dt_s each; H = T dt_s (paper: H = 1 s)."""
    dt_s: float = 1.0 / 15.0
    """Rollout step [s]."""
    noise_variance: float = 0.1
    """sigma_u^2, variance rate of the control noise [m^2/s^3] (paper: 0.1)."""
    temperature: float = 0.1
    """lambda; R = lambda / sigma_u^2. Lower is greedier (fewer effective samples)."""
    gamma: float = 0.0
    """Weight of the importance-sampling term gamma u'R dxi in S (1: unbiased)."""
    seed: int = 0
    """Seed of the counter-based noise; with the tick number it fixes every draw."""
    replan_period_s: float = 1.0 / 15.0
    """Time between replans [s]; the importance control shifts by this much a tick."""
    shift_fill: Literal["repeat", "zero"] = "zero"
    """What fills the tail of the shifted importance control: zero (default; with
    gamma = 0 nothing else pulls an unobserved tail back, and repeating it lets it
    random-walk) or a repeat of the last step."""
    latency_s: float = 0.0
    """State-to-actuation delay to predict over before planning [s] (0: none)."""
    velocity_reference: Literal["measured", "commanded"] = "measured"
    """v_t, the velocity the rollouts start from and the command adds u*_0 lead to:
    the measured velocity, or the last command sent (the planner's own velocity
    state; positions are always measured). See docs/planner-tuning.md."""
    command_lead_s: float | None = 0.6
    """t' - t in the command v_t + u*_0 (t' - t) [s]; None: replan_period_s (the
    paper). The default 0.6 s leads a velocity loop with a ~0.6 s lag, so the
    vehicle realises the planned acceleration (docs/planner-tuning.md)."""
    initial_swirl_mps2: float = 1.0
    """Prior importance control of the first replan after construction or a reset
    (unless set_importance_control was called): this tangential, counter-clockwise
    acceleration for every vehicle and step [m/s^2]; 0: zeros. The paper's "prior
    knowledge" initialisation; it breaks the rotation symmetry of the ring."""
    mode: Literal["exact", "swarm"] = "exact"
    """exact: one weight per joint sample (Algorithm 1). swarm: per-vehicle weights
    from local costs with a neighbour cut-off, for large M (docs/planner-tuning.md)."""
    neighbour_radius_m: float = 15.0
    """Swarm mode: pairs farther apart than this at plan time are left out [m]."""
    num_chunks: int = 64
    """Fixed chunks of samples (the unit of parallel work) [count]."""
    antithetic: bool = True
    """Draw the samples in antithetic pairs (dxi, -dxi): half the Gaussian draws, each
    sample still exactly N(0, sigma_u^2 dt) (docs/planner-tuning.md, "Antithetic
    sampling")."""

    def __post_init__(self) -> None:
        checks = [
            (self.num_samples >= 1, "num_samples must be >= 1"),
            (self.horizon_steps >= 1, "horizon_steps must be >= 1"),
            (math.isfinite(self.dt_s) and self.dt_s > 0, "dt_s must be > 0"),
            (
                math.isfinite(self.noise_variance) and self.noise_variance > 0,
                "noise_variance must be > 0",
            ),
            (
                math.isfinite(self.temperature) and self.temperature > 0,
                "temperature must be > 0",
            ),
            (0.0 <= self.gamma <= 1.0, "gamma must be in [0, 1]"),
            (0 <= self.seed < 2**63, "seed must be in [0, 2^63)"),
            (
                math.isfinite(self.replan_period_s) and self.replan_period_s > 0,
                "replan_period_s must be > 0",
            ),
            (self.shift_fill in ("repeat", "zero"), "shift_fill: 'repeat' or 'zero'"),
            (
                math.isfinite(self.latency_s) and self.latency_s >= 0,
                "latency_s must be >= 0",
            ),
            (
                self.velocity_reference in ("measured", "commanded"),
                "velocity_reference: 'measured' or 'commanded'",
            ),
            (
                self.command_lead_s is None
                or (math.isfinite(self.command_lead_s) and self.command_lead_s > 0),
                "command_lead_s must be > 0 or None",
            ),
            (self.num_chunks >= 1, "num_chunks must be >= 1"),
            (self.mode in ("exact", "swarm"), "mode: 'exact' or 'swarm'"),
            (
                math.isfinite(self.neighbour_radius_m) and self.neighbour_radius_m > 0,
                "neighbour_radius_m must be > 0",
            ),
            (
                math.isfinite(self.initial_swirl_mps2),
                "initial_swirl_mps2 must be finite",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    @property
    def horizon_s(self) -> float:
        """H = T dt [s]."""
        return self.horizon_steps * self.dt_s

    @property
    def shift_steps(self) -> float:
        """Rollout steps the importance control moves per replan (period / dt)."""
        return self.replan_period_s / self.dt_s


@dataclass(frozen=True)
class PlanOutput:
    """One replan. The arrays are copies owned by this object."""

    velocity_command_mps: FloatArray
    """(M, 2) target velocity (east, north) for each vehicle [m/s]."""
    mean_path_m: FloatArray
    """(M, T + 1, 2) each vehicle's planned path under u* [m]."""
    first_control_mps2: FloatArray
    """(M, 2) u*_0, the estimated optimal first control [m/s^2]."""
    ess: float
    """Effective sample size 1 / sum w^2, in [1, N] (0 if every sample was killed)."""
    cost_min: float
    """min_k S_k of this replan."""
    state_cost: float
    """r(x) of the (latency-predicted) current state."""
    num_samples: int
    horizon_steps: int
    tick: int
    """Replans since construction or the last reset (0-based)."""
    compute_time_s: float = field(default=0.0)
    """Wall time of this replan [s]."""
    withheld_rows: tuple[int, ...] = ()
    """Rows given no command on purpose (NaN): a planner shard that did not
    answer in time (``groundstation.sharding``); the vehicle gets no setpoint."""


class PathIntegralPlanner:
    """Receding-horizon PI controller for M point-mass vehicles (Algorithm 1)."""

    def __init__(
        self,
        config: PlannerConfig,
        num_vehicles: int,
        cost: CostParams | None = None,
    ) -> None:
        """Validate, pack and allocate; no compilation (see warm_up).

        Args:
            config: planner tunables.
            num_vehicles: M >= 1.
            cost: state-cost parameters; default HoldingPatternParams().
        """
        self._config = config
        self._cost: CostParams = cost if cost is not None else HoldingPatternParams()
        self._kind, self._params = self._cost.pack()
        self._key_seed = config.seed
        self._repeat_last = config.shift_fill == "repeat"
        self._lead_s = (
            config.command_lead_s
            if config.command_lead_s is not None
            else config.replan_period_s
        )
        self._shift = min(config.shift_steps, float(config.horizon_steps))
        self._chunks = min(config.num_chunks, config.num_samples)
        self._per_vehicle = config.mode == "swarm"
        self._world = np.zeros(kernels.WORLD_ROWS)
        self._allocate(num_vehicles)

    def _allocate(self, num_vehicles: int) -> None:
        if num_vehicles < 1:
            raise ValueError("num_vehicles must be >= 1")
        cfg = self._config
        m, t, c, k = num_vehicles, cfg.horizon_steps, self._chunks, cfg.num_samples
        lanes, w = kernels.LANES, kernels.WORLD_ROWS
        groups = m if self._per_vehicle else 1
        self._m = m
        self._p0 = np.zeros((m, 2))
        self._v0 = np.zeros((m, 2))
        self._u = np.zeros((t, m, 2))
        self._ustar = np.zeros((t, m, 2))
        slots = min(c, kernels.scratch_slots())  # one scratch per worker thread
        self._scratch_state = aligned_zeros((slots, 4, m, lanes), np.float32)
        self._scratch_world = aligned_zeros((slots, w, lanes), np.float32)
        xi_lanes = lanes // 2 if cfg.antithetic else lanes  # antithetic: one of a pair
        self._scratch_xi = aligned_zeros((slots, t, m, 2, xi_lanes), np.float32)
        self._scratch_lane = aligned_zeros((slots, 2, m, lanes), np.float32)
        self._scratch_cost = aligned_zeros((slots, m + 1, lanes))
        self._costs = aligned_zeros((k,))
        self._last_samples = k
        self._acc = np.zeros((c, t, m, 2))
        self._stats = np.zeros((c, groups, 3))
        self._all_pairs = np.zeros((max(1, m * (m - 1) // 2), 2), dtype=np.int64)
        self._n_all_pairs = kernels.all_pairs(m, self._all_pairs)
        self._pairs = self._all_pairs.copy()
        self._n_pairs = self._n_all_pairs
        self._far = np.zeros((m, 2))
        self._ghost_now = np.zeros((0, 2))
        self._ghost_steps = np.zeros((t, 1, 2))
        self._ghost_pairs = np.zeros((1, 2), dtype=np.int64)
        self._n_ghost_pairs = 0
        self._r_state = aligned_zeros((4, m, lanes), np.float32)
        self._r_world = aligned_zeros((w, lanes), np.float32)
        self._r_out = aligned_zeros((m, lanes), np.float32)
        self._path = np.zeros((m, t + 1, 2))
        self._command = np.zeros((m, 2))
        self._last_command = np.zeros((m, 2))
        self._plan_from_command = cfg.velocity_reference == "commanded"
        self._tick = 0
        self._has_command = False
        self._prior_pending = True

    @property
    def config(self) -> PlannerConfig:
        return self._config

    @property
    def num_vehicles(self) -> int:
        return self._m

    @property
    def cost(self) -> CostParams:
        return self._cost

    @property
    def importance_control(self) -> FloatArray:
        """(T, M, 2) copy of the importance control the next replan samples around."""
        return self._u.copy()

    @property
    def sample_costs(self) -> FloatArray:
        """(N,) copy of the path costs S_k of the last replan (swarm: sum_i S_k^i)."""
        return self._costs[: self._last_samples].copy()

    @property
    def num_pairs(self) -> int:
        """Pair terms the last replan evaluated (swarm mode: within the cut-off)."""
        return int(self._n_pairs)

    @property
    def buffer_bytes(self) -> int:
        """Bytes held in the planner's pre-allocated buffers."""
        return sum(v.nbytes for v in vars(self).values() if isinstance(v, np.ndarray))

    def set_importance_control(self, u: npt.ArrayLike) -> None:
        """Replace the importance control, (T, M, 2) [m/s^2] (tests, warm starts)."""
        arr = np.asarray(u, dtype=np.float64)
        if arr.shape != self._u.shape or not np.isfinite(arr).all():
            raise ValueError(
                f"importance control must be finite, shape {self._u.shape}"
            )
        self._u[:] = arr
        self._prior_pending = False

    def set_cost(self, cost: CostParams) -> None:
        """Swap the state cost; takes effect at the next plan (no recompilation)."""
        self._kind, self._params = cost.pack()
        self._cost = cost

    def set_world_state(self, world: npt.ArrayLike) -> None:
        """The scenario's moving world at the next plan (cat and mouse: the mouse's
        east, north position [m]); up to WORLD_ROWS numbers, the rest zero."""
        arr = np.asarray(world, dtype=np.float64).ravel()
        if arr.size > self._world.size or not np.isfinite(arr).all():
            raise ValueError(f"world state: at most {self._world.size} finite numbers")
        self._world[:] = 0.0
        self._world[: arr.size] = arr

    def set_neighbours(self, paths_m: npt.ArrayLike | None) -> None:
        """Vehicles planned elsewhere, by their planned paths, from the next plan on.

        paths_m: (G, T + 1, 2) each neighbour's east, north positions [m] at the
        plan's start (index 0, the time the commands apply) and at each of its T
        steps; None or G = 0: none. Each own vehicle pays the cost's pair term
        against each neighbour's path (exact mode: every neighbour; swarm mode:
        those within neighbour_radius_m now, the rest in the far field), as against
        a vehicle whose rollouts are not sampled: a planner shard's vehicles against
        the neighbouring shards' latest plans. No effect on a cost without pairs.
        """
        t = self._config.horizon_steps
        if paths_m is None:
            arr = np.zeros((0, t + 1, 2))
        else:
            arr = np.asarray(paths_m, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[1:] != (t + 1, 2) or not np.isfinite(arr).all():
            raise ValueError(f"neighbour paths must be finite, shape (G, {t + 1}, 2)")
        g = arr.shape[0]
        self._ghost_now = np.ascontiguousarray(arr[:, 0])
        self._ghost_steps = np.ascontiguousarray(
            arr[:, 1:].transpose(1, 0, 2) if g else np.zeros((t, 1, 2))
        )
        if self._ghost_pairs.shape[0] < self._m * g:
            self._ghost_pairs = np.zeros((self._m * g, 2), dtype=np.int64)
        self._n_ghost_pairs = 0

    @property
    def num_neighbour_pairs(self) -> int:
        """(own, neighbour) pair terms the last replan evaluated."""
        return int(self._n_ghost_pairs)

    def set_num_vehicles(self, num_vehicles: int) -> None:
        """Re-allocate for a new vehicle count; clears the importance control."""
        self._allocate(num_vehicles)

    def reset(self) -> None:
        """Forget the importance control, last command and tick (a new mission)."""
        self._u[:] = 0.0
        self._last_command[:] = 0.0
        self._has_command = False
        self._tick = 0
        self._prior_pending = True

    def warm_up(self) -> None:
        """Compile (or load from cache) every kernel by planning once on dummy data.

        The kernels take the scenario as data, so one warm-up covers every scenario
        and both modes' code paths are compiled into the same specialisation.
        """
        m = self._m
        angles = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
        p = np.stack([np.cos(angles), np.sin(angles)], axis=1) * 3.0
        self.plan(p, np.zeros((m, 2)))
        # and with a neighbour planned elsewhere (a planner shard's first tick
        # must not compile its kernels: it would miss its deadlines)
        far = np.full((1, self._config.horizon_steps + 1, 2), 1.0e3)
        self.set_neighbours(far)
        self.plan(p, np.zeros((m, 2)))
        self.set_neighbours(None)
        self.reset()

    def plan(
        self,
        positions_m: npt.ArrayLike,
        velocities_mps: npt.ArrayLike,
        num_samples: int | None = None,
    ) -> PlanOutput:
        """One replan from the current joint state.

        Args:
            positions_m: (M, 2) east, north positions [m].
            velocities_mps: (M, 2) east, north velocities [m/s].
            num_samples: N for this replan, 1 .. config.num_samples (a deadline's
                sample budget); None: config.num_samples.

        Returns:
            The plan; see PlanOutput.

        Raises:
            ValueError: on a wrong shape or a non-finite number.
        """
        started = time.perf_counter()
        cfg = self._config
        n = cfg.num_samples if num_samples is None else int(num_samples)
        if not 1 <= n <= cfg.num_samples:
            raise ValueError(f"num_samples must be in [1, {cfg.num_samples}], got {n}")
        np.copyto(self._p0, positions_m)
        np.copyto(self._v0, velocities_mps)
        if not (kernels.all_finite(self._p0) and kernels.all_finite(self._v0)):
            raise ValueError("positions and velocities must be finite")
        if self._has_command and self._plan_from_command:
            self._v0[:] = self._last_command
        kernels.propagate_state(
            self._p0, self._v0, self._u[0], cfg.latency_s, self._p0, self._v0
        )
        if self._prior_pending:
            kernels.swirl_control(self._p0, cfg.initial_swirl_mps2, self._u)
            self._prior_pending = False
        self._has_command = True
        self._last_samples = n
        self._sample(self._costs[:n])
        ess, cost_min = kernels.combine_chunks(
            self._stats, self._acc, cfg.temperature, cfg.dt_s, self._u, self._ustar
        )
        kernels.rollout_mean(self._p0, self._v0, self._ustar, cfg.dt_s, self._path)
        kernels.velocity_command(self._v0, self._ustar[0], self._lead_s, self._command)
        self._last_command[:] = self._command
        kernels.shift_control(self._ustar, self._shift, self._repeat_last, self._u)
        r_now = self._state_cost_now()
        tick = self._tick
        self._tick += 1
        return PlanOutput(
            velocity_command_mps=self._command.copy(),
            mean_path_m=self._path.copy(),
            first_control_mps2=self._ustar[0].copy(),
            ess=float(ess),
            cost_min=float(cost_min),
            state_cost=float(r_now),
            num_samples=n,
            horizon_steps=cfg.horizon_steps,
            tick=tick,
            compute_time_s=time.perf_counter() - started,
        )

    def _state_cost_now(self) -> float:
        """The state cost r of the state in the input buffers (every pair)."""
        return float(
            kernels.state_cost32(
                self._kind,
                self._params,
                self._p0,
                self._v0,
                self._world,
                self._all_pairs[: self._n_all_pairs],
                self._r_state,
                self._r_world,
                self._r_out,
            )
        )

    def _sample(self, costs: FloatArray) -> None:
        """Sample len(costs) sequences, cost them into costs, weigh them (swarm:
        per-vehicle weights, neighbour cut-off)."""
        cfg = self._config
        pair_terms = self._pair_terms()
        if self._per_vehicle:
            self._n_pairs = kernels.neighbour_pairs(
                self._p0, cfg.neighbour_radius_m, self._pairs
            )
            if pair_terms is None:
                self._far[:] = 0.0
            else:
                kernels.far_field_gradient(
                    self._p0, cfg.neighbour_radius_m, *pair_terms, self._far
                )
        self._n_ghost_pairs = 0
        if pair_terms is not None and self._ghost_now.shape[0] > 0:
            radius = cfg.neighbour_radius_m if self._per_vehicle else math.inf
            self._n_ghost_pairs = kernels.ghost_pairs_within(
                self._p0, self._ghost_now, radius, self._ghost_pairs
            )
            if self._per_vehicle:
                kernels.add_far_field_of_ghosts(
                    self._p0, self._ghost_now, radius, *pair_terms, self._far
                )
        c_hit, min_distance = pair_terms if pair_terms is not None else (0.0, 1.0)
        kernels.sample_and_weigh(
            self._p0,
            self._v0,
            self._world,
            self._u,
            self._kind,
            self._params,
            self._pairs,
            self._n_pairs,
            self._per_vehicle,
            self._far,
            self._ghost_steps,
            self._ghost_pairs,
            self._n_ghost_pairs,
            c_hit,
            min_distance,
            cfg.dt_s,
            cfg.noise_variance,
            cfg.temperature,
            cfg.gamma,
            self._key_seed,
            self._tick,
            cfg.antithetic,
            self._scratch_state,
            self._scratch_world,
            self._scratch_xi,
            self._scratch_lane,
            self._scratch_cost,
            costs,
            self._acc,
            self._stats,
        )

    def _pair_terms(self) -> tuple[float, float] | None:
        """(c_hit, min distance) of the cost's pair terms, None if it has none."""
        cost = self._cost
        if isinstance(
            cost, HoldingPatternParams | CatMouseParams | FormationTransitParams
        ):
            return cost.c_hit, cost.min_distance_m
        return None
