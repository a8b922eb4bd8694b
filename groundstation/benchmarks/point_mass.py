"""The planner against its own model: point masses with process noise, virtual time.

Each vehicle is the planner's double integrator (``planner/model.py``, the paper's
Eq. 3) flown in closed loop with the planner at its replan rate: between two
replans it accelerates from its velocity towards the commanded one, which it would
reach at the next replan, plus a Wiener process noise of variance rate
``process_noise_variance`` (by default the planner's own sigma_u^2, so the
vehicle is the stochastic system the planner assumes). With the paper's command
``v + u*_0 (t' - t)`` (``command_lead_s=None``) the acceleration is u*_0. In cat
and mouse the mouse is flown by the same flee law as the live one
(``scenarios.cat_mouse.mouse_flee_velocity_mps``) from the cats' positions at every
sub-step.

Deterministic: the planner's noise is fixed by its config's seed, the process
noise by ``seed``. No simulator, no agents, no threads of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import (
    CatMouseParams,
    CostParams,
    DrunkenQuadrotorParams,
)
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios.cat_mouse import mouse_flee_velocity_mps

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PointMassRun:
    """One closed-loop run, one row per replan."""

    times_s: FloatArray
    """(ticks,) virtual time of each replan [s]."""
    positions_m: FloatArray
    """(ticks, M, 2) the planned vehicles' positions at each replan [m]."""
    mouse_m: FloatArray | None
    """(ticks, 2) the mouse's positions (cat and mouse), else None."""
    state_cost: FloatArray
    """(replans,) r(x) the planner saw; one row fewer than the positions when the
    run ended on arrival or in a crash (the last row is not planned from)."""
    ess: FloatArray
    """(replans,) effective sample size of each replan."""
    compute_time_s: FloatArray
    """(replans,) wall time of each replan [s]."""
    stopped_early: bool
    """True when the run ended before ``duration_s``: arrived, crashed into an
    obstacle (the last row is inside it) or a non-finite state."""

    @property
    def all_positions_m(self) -> FloatArray:
        """(ticks, M (+ 1), 2): the vehicles, then the mouse if there is one."""
        if self.mouse_m is None:
            return self.positions_m
        return np.concatenate([self.positions_m, self.mouse_m[:, None, :]], axis=1)


def fly_point_masses(
    config: PlannerConfig,
    cost: CostParams,
    start_m: npt.ArrayLike,
    duration_s: float,
    seed: int = 0,
    mouse_start_m: tuple[float, float] | None = None,
    process_noise_variance: float | None = None,
    substeps: int = 4,
    stop_within_m: float | None = None,
    target_m: tuple[float, float] | None = None,
    max_speed_mps: float | None = 4.5,
    planner: PathIntegralPlanner | None = None,
) -> PointMassRun:
    """Fly M point masses from rest at ``start_m`` for ``duration_s`` of virtual time.

    Args:
        config: planner configuration; its ``replan_period_s`` is the loop period.
        cost: the scenario's state cost.
        start_m: (M, 2) start positions [m].
        duration_s: virtual time to fly [s].
        seed: seed of the process noise (the planner's noise follows config.seed).
        mouse_start_m: the mouse's start (required for ``CatMouseParams``).
        process_noise_variance: variance rate of the vehicles' acceleration noise
            [m^2/s^3]; None: the planner's sigma_u^2.
        substeps: integration steps per replan period.
        stop_within_m: end the run once every vehicle is this close to
            ``target_m`` [m] (the drunken quadrotor's arrival), None: never.
        target_m: the target for ``stop_within_m``.
        max_speed_mps: commands faster than this are cut to it, keeping their
            direction, as mission control does (its default 4.5 m/s); None: no cut.
        planner: the controller to fly (a subclass with another ``plan``, such
            as the iLQG baseline); None: ``PathIntegralPlanner(config, M, cost)``.

    Returns:
        The recorded run.
    """
    p = np.array(start_m, dtype=np.float64).reshape(-1, 2)
    m = p.shape[0]
    v = np.zeros_like(p)
    has_mouse = isinstance(cost, CatMouseParams)
    if has_mouse and mouse_start_m is None:
        raise ValueError("cat and mouse needs mouse_start_m")
    mouse = np.array(mouse_start_m if has_mouse else (0.0, 0.0), dtype=np.float64)
    vmax_mouse = cost.vmax_mouse_mps if isinstance(cost, CatMouseParams) else 0.0
    if planner is None:
        planner = PathIntegralPlanner(config, m, cost)
    rng = np.random.default_rng(seed)
    period = config.replan_period_s
    h = period / substeps
    q = process_noise_variance
    if q is None:
        q = config.noise_variance
    noise_step = math.sqrt(max(q, 0.0) * h)
    n_ticks = round(duration_s / period)
    times = np.zeros(n_ticks)
    positions = np.zeros((n_ticks, m, 2))
    mice = np.zeros((n_ticks, 2))
    costs = np.zeros(n_ticks)
    ess = np.zeros(n_ticks)
    wall = np.zeros(n_ticks)
    boxes = cost.obstacles if isinstance(cost, DrunkenQuadrotorParams) else ()
    done = planned = n_ticks
    for tick in range(n_ticks):
        times[tick] = tick * period
        positions[tick] = p
        mice[tick] = mouse
        if any(_inside(p, box) for box in boxes):
            done, planned = tick + 1, tick  # crashed: it flies no further
            break
        if stop_within_m is not None and target_m is not None:
            gap = np.hypot(p[:, 0] - target_m[0], p[:, 1] - target_m[1])
            if np.all(gap <= stop_within_m):
                done, planned = tick + 1, tick  # arrived
                break
        if has_mouse:
            planner.set_world_state(mouse)
        try:
            out = planner.plan(p, v)
        except ValueError:  # a state went non-finite: the run is over
            done = planned = tick
            break
        costs[tick] = out.state_cost
        ess[tick] = out.ess
        wall[tick] = out.compute_time_s
        command = out.velocity_command_mps
        if max_speed_mps is not None:
            speed = np.hypot(command[:, 0], command[:, 1])
            cut = speed > max_speed_mps
            command[cut] *= (max_speed_mps / speed[cut])[:, None]
        accel = (command - v) / period
        for _ in range(substeps):
            if has_mouse:
                mouse = mouse + h * mouse_flee_velocity_mps(p, mouse, vmax_mouse)
            v = v + accel * h + noise_step * rng.standard_normal(v.shape)
            p = p + v * h
    return PointMassRun(
        times_s=times[:done],
        positions_m=positions[:done],
        mouse_m=mice[:done] if has_mouse else None,
        state_cost=costs[:planned],
        ess=ess[:planned],
        compute_time_s=wall[:planned],
        stopped_early=done < n_ticks,
    )


def _inside(p: FloatArray, box: tuple[float, float, float, float]) -> bool:
    x0, x1, y0, y1 = box
    x, y = p[:, 0], p[:, 1]
    return bool(np.any((x > x0) & (x < x1) & (y > y0) & (y < y1)))
