"""The iLQG baseline as a planner the benchmarks' closed loops can fly.

``IlqgPlanner`` subclasses ``PathIntegralPlanner`` only for its interface (and its
exact state cost, so that both methods are scored by the same r(x)); ``plan``
is iLQG's. Two modes, as in the paper:

- ``reference``: on the first call iLQG solves the whole finite-horizon problem
  from the current state, noise-free (``ilqg_homotopy``, u = 0 at the start),
  and every later call flies that reference with iLQG's own linear feedback,
  u_s = u_ref_s + K_s (x - x_ref_s) (the drunken quadrotor: the paper's MPC
  variant of iLQG was unstable there, so it flew the reference);
- ``mpc``: every call replans from the current state (``ilqg_mpc_step``, the
  previous plan shifted as the warm start) and flies the first control.

The command is the planner's: ``v + u_0 * lead`` (lead = ``command_lead_s`` or
the replan period), plus, with ``control_noise_variance``, the same velocity
kick per command as ``scenario_checks.ControlNoisePlanner`` (the paper's control
noise on the simulated vehicles).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Literal

import numpy as np
import numpy.typing as npt

from groundstation.benchmarks.ilqg import (
    IlqgConfig,
    IlqgProblem,
    IlqgResult,
    ilqg_homotopy,
    ilqg_mpc_step,
)
from groundstation.planner.costs import CostParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig, PlanOutput

FloatArray = npt.NDArray[np.float64]

ADAPTER_SAMPLES = 64
"""The parent's sample buffers are sized for this many samples (iLQG samples none)."""


def stack_state(positions_m: FloatArray, velocities_mps: FloatArray) -> FloatArray:
    """x = (p_x, p_y, v_x, v_y) per vehicle, stacked, from (M, 2) arrays."""
    return np.concatenate([positions_m, velocities_mps], axis=1).ravel()


def swirl_controls(
    positions_m: FloatArray, steps: int, accel_mps2: float
) -> FloatArray:
    """(steps, 2 M) tangential counter-clockwise accelerations: the PI planner's
    ``initial_swirl_mps2`` prior, as iLQG's first warm start."""
    p = np.asarray(positions_m, dtype=np.float64)
    r = np.maximum(np.hypot(p[:, 0], p[:, 1]), 1e-9)
    tangent = np.stack([-p[:, 1] / r, p[:, 0] / r], axis=1) * accel_mps2
    return np.tile(tangent.ravel(), (steps, 1))


class IlqgPlanner(PathIntegralPlanner):
    """iLQG flown through the PI planner's interface (see the module docstring)."""

    def __init__(
        self,
        config: PlannerConfig,
        num_vehicles: int,
        cost: CostParams,
        problems: list[IlqgProblem],
        mode: Literal["reference", "mpc"],
        *,
        solve_config: IlqgConfig | None = None,
        mpc_config: IlqgConfig | None = None,
        initial_swirl_mps2: float = 0.0,
        control_noise_variance: float = 0.0,
        noise_seed: int = 0,
        reference: IlqgResult | None = None,
        feedback: bool = True,
    ) -> None:
        """Args:
        config: the PI planner's config (period, lead, dt); N is not used.
        num_vehicles: M.
        cost: the exact state cost, to report r(x) as the PI planner does.
        problems: iLQG's problem, or a homotopy of them (the last one is flown
            and used by MPC).
        mode: ``reference`` or ``mpc``.
        solve_config: iLQG's settings for the reference solve.
        mpc_config: per-tick settings of MPC (default ``ilqg.MPC_CONFIG``).
        initial_swirl_mps2: the first warm start's tangential acceleration
            (the PI planner's prior); 0: u = 0.
        control_noise_variance: q of the kick added to every command [m^2/s^3].
        noise_seed: seed of that kick.
        reference: a reference already solved from the same start (reused:
            it is deterministic).
        feedback: ``reference`` mode with iLQG's feedback K (True), or the
            reference's controls open loop (False).
        """
        small = dataclasses.replace(
            config, num_samples=min(config.num_samples, ADAPTER_SAMPLES)
        )
        super().__init__(small, num_vehicles, cost)
        self._problems = problems
        self._mode = mode
        self._solve_config = solve_config
        self._mpc_config = mpc_config
        self._swirl = initial_swirl_mps2
        self._noise_std = math.sqrt(control_noise_variance * config.replan_period_s)
        self._noise = np.random.default_rng(noise_seed)
        self._reference = reference
        self._feedback = feedback
        self._plan_u: FloatArray | None = None
        self._ilqg_tick = 0
        self._lead = (
            config.command_lead_s
            if config.command_lead_s is not None
            else config.replan_period_s
        )
        self._period_steps = max(1, round(config.replan_period_s / problems[-1].dt_s))

    @property
    def reference(self) -> IlqgResult | None:
        """The solved reference (``reference`` mode, after the first plan)."""
        return self._reference

    def reset(self) -> None:
        super().reset()
        self._plan_u = None
        self._ilqg_tick = 0

    def _exact_state_cost(self, p: FloatArray, v: FloatArray) -> float:
        np.copyto(self._p0, p)
        np.copyto(self._v0, v)
        return self._state_cost_now()

    def _control(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(u_0 (2 M,), planned states (T + 1, nx)) for the current state."""
        problem = self._problems[-1]
        if self._mode == "reference":
            if self._reference is None:
                self._reference = ilqg_homotopy(
                    self._problems, x, config=self._solve_config
                )
            ref = self._reference
            if ref.feedback is None:
                raise RuntimeError("iLQG returned no feedback gains")
            steps = ref.controls.shape[0]
            s = self._ilqg_tick * self._period_steps
            gain = 1.0 if self._feedback else 0.0
            if s < steps:
                u = ref.controls[s] + gain * ref.feedback[s] @ (x - ref.states[s])
            else:  # past the horizon: hold the reference's end
                u = gain * ref.feedback[-1] @ (x - ref.states[-1])
            return u, ref.states
        warm = self._plan_u
        shift = self._period_steps
        if warm is None:
            p = x.reshape(-1, 4)[:, :2]
            warm = swirl_controls(p, problem.horizon_steps, self._swirl)
            shift = 0
        result = ilqg_mpc_step(x, warm, problem, self._mpc_config, shift_steps=shift)
        self._plan_u = result.controls
        return result.controls[0], result.states

    def plan(
        self,
        positions_m: npt.ArrayLike,
        velocities_mps: npt.ArrayLike,
        num_samples: int | None = None,
    ) -> PlanOutput:
        started = time.perf_counter()
        p = np.array(positions_m, dtype=np.float64).reshape(-1, 2)
        v = np.array(velocities_mps, dtype=np.float64).reshape(-1, 2)
        if not (np.isfinite(p).all() and np.isfinite(v).all()):
            raise ValueError("positions and velocities must be finite")
        m = p.shape[0]
        x = stack_state(p, v)
        u, states = self._control(x)
        u = u.reshape(m, 2)
        command = v + u * self._lead
        if self._noise_std > 0.0:
            command = command + self._noise_std * self._noise.standard_normal((m, 2))
        r_now = self._exact_state_cost(p, v)
        path = states.reshape(states.shape[0], m, 4)[:, :, :2].transpose(1, 0, 2)
        tick = self._ilqg_tick
        self._ilqg_tick += 1
        return PlanOutput(
            velocity_command_mps=command,
            mean_path_m=np.ascontiguousarray(path),
            first_control_mps2=u.copy(),
            ess=math.nan,
            cost_min=math.nan,
            state_cost=r_now,
            num_samples=self.config.num_samples,
            horizon_steps=self._problems[-1].horizon_steps,
            tick=tick,
            compute_time_s=time.perf_counter() - started,
        )
