"""Closed-loop point-mass test bed and parameter sweep of the holding pattern.

Runs the planner at its replan rate against a simulated vehicle that is either

- ``ideal``: its velocity equals the last command, instantly, no noise; or
- ``lag``: its velocity follows the command through a first-order lag (``tau_s``)
  after a transport delay (``latency_s``), with white acceleration noise and noisy
  state measurements, a stand-in for a quadrotor under a velocity PID,

and scores the run with the ring metrics of ``groundstation.metrics`` over the last
window. ``python -m groundstation.benchmarks.tuning --help`` sweeps temperature, rollout
step, gamma and take-off layout over several seeds and writes a table and JSON.
No simulator import: this is the planner's own test bed.

Conclusion: the defaults (lambda = 0.1, gamma = 0, dt = 1/15 s, the shifted
control's tail filled with zeros, the command led by 0.6 s, a circle take-off
layout and a swirl prior after a reset) form the ring on 5/5 seeds against the
lagging vehicles (tau 0.3, 0.6 and 1.0 s); gamma = 1 and the paper's 1/15 s lead
lose it there, while against the ideal vehicle the paper's lead is the one that
works. The sweep's table and the reasons, in the order they were learnt, are in
docs/planner-tuning.md ("How they were chosen", "Sweep results").
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from groundstation.metrics import ring_metrics
from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios.holding import (
    grid_layout_m,
    holding_pattern_config,
    holding_pattern_params,
    takeoff_layout_m,
)

FloatArray = npt.NDArray[np.float64]

RING_LIMITS = {
    "radius_mean_m": (6.0, 10.0),
    "radius_std_m": (0.0, 1.0),
    "angular_gap_cv": (0.0, 0.35),
    "min_separation_m": (1.5, math.inf),
}
"""The holding pattern's acceptance band (lo <= value <= hi)."""


@dataclass(frozen=True)
class VehicleModel:
    """Simulated vehicle of the test bed (all vehicles identical)."""

    tau_s: float = 0.0
    """First-order velocity lag [s]; 0: the velocity is the command (ideal)."""
    latency_s: float = 0.0
    """Transport delay from plan to actuation [s]."""
    accel_noise: float = 0.0
    """White acceleration noise density [m/s^2 / sqrt(Hz)]."""
    position_noise_m: float = 0.0
    """Std of the position measurement noise [m]."""
    velocity_noise_mps: float = 0.0
    """Std of the velocity measurement noise [m/s]."""
    substeps: int = 10
    """Integration steps per replan period."""


IDEAL = VehicleModel()
LAGGED = VehicleModel(
    tau_s=0.6,
    latency_s=0.07,
    accel_noise=0.2,
    position_noise_m=0.05,
    velocity_noise_mps=0.05,
)
SLUGGISH = dataclasses.replace(LAGGED, tau_s=1.0)
"""The slow end of the real vehicles' range (tau 1 s)."""
QUICK = dataclasses.replace(LAGGED, tau_s=0.3)
"""A crisper velocity loop than the real vehicles (tau 0.3 s)."""
VEHICLES = {"ideal": IDEAL, "lag": LAGGED, "lag1": SLUGGISH, "lag03": QUICK}


def layout(name: str, num_vehicles: int) -> FloatArray:
    """Start positions by name.

    circle (the take-off layout, 3 m spacing), circle2.5; grid (3 m), grid2.5;
    line (2.5 m along east).
    """
    if name == "circle":
        return takeoff_layout_m(num_vehicles)
    if name.startswith("circle"):
        return takeoff_layout_m(num_vehicles, float(name[6:]))
    if name == "grid":
        return grid_layout_m(num_vehicles)
    if name.startswith("grid"):
        return grid_layout_m(num_vehicles, float(name[4:]))
    if name == "line":
        east = (np.arange(num_vehicles) - (num_vehicles - 1) / 2.0) * 2.5
        return np.stack([east, np.zeros(num_vehicles)], axis=1)
    raise ValueError(f"unknown layout {name!r}")


@dataclass(frozen=True)
class ClosedLoopRun:
    """Recorded closed-loop run, one row per replan."""

    positions_m: FloatArray
    """(ticks, M, 2) true positions at each replan."""
    state_cost: FloatArray
    """(ticks,) r(x) seen by the planner."""
    ess: FloatArray
    """(ticks,)."""
    compute_time_s: FloatArray
    """(ticks,)."""


def run_closed_loop(
    config: PlannerConfig,
    num_vehicles: int,
    vehicle: VehicleModel,
    duration_s: float,
    start_m: FloatArray,
    cost: HoldingPatternParams | None = None,
    sim_seed: int = 0,
) -> ClosedLoopRun:
    """Fly the planner against the simulated vehicles for duration_s seconds.

    Args:
        config: planner configuration; its replan_period_s is the loop period.
        num_vehicles: M.
        vehicle: simulated vehicle dynamics.
        duration_s: simulated time [s].
        start_m: (M, 2) start positions, at rest [m].
        cost: holding-pattern parameters (default: the paper's).
        sim_seed: seed of the vehicle and measurement noise.
    """
    planner = PathIntegralPlanner(config, num_vehicles, cost or HoldingPatternParams())
    rng = np.random.default_rng(sim_seed)
    period = config.replan_period_s
    h = period / vehicle.substeps
    delay = round(vehicle.latency_s / h)
    n_ticks = round(duration_s / period)
    p = np.array(start_m, dtype=np.float64)
    v = np.zeros_like(p)
    line = np.zeros((delay + 1, num_vehicles, 2))
    head = 0
    positions = np.zeros((n_ticks, num_vehicles, 2))
    costs = np.zeros(n_ticks)
    ess = np.zeros(n_ticks)
    times = np.zeros(n_ticks)
    noise_step = vehicle.accel_noise * math.sqrt(h)
    alpha = 1.0 if vehicle.tau_s <= 0.0 else 1.0 - math.exp(-h / vehicle.tau_s)
    for tick in range(n_ticks):
        positions[tick] = p
        meas_p = p + vehicle.position_noise_m * rng.standard_normal(p.shape)
        meas_v = v + vehicle.velocity_noise_mps * rng.standard_normal(p.shape)
        try:
            out = planner.plan(meas_p, meas_v)
        except ValueError:  # diverged to non-finite states: score as no ring
            positions[tick:] = np.nan
            costs[tick:] = np.inf
            break
        costs[tick] = out.state_cost
        ess[tick] = out.ess
        times[tick] = out.compute_time_s
        cmd = out.velocity_command_mps
        for _ in range(vehicle.substeps):
            line[head] = cmd
            head = (head + 1) % (delay + 1)
            applied = line[head]
            v += alpha * (applied - v)
            if noise_step > 0.0:
                v += noise_step * rng.standard_normal(v.shape)
            p += v * h
    return ClosedLoopRun(positions, costs, ess, times)


def score(
    run: ClosedLoopRun, period_s: float, window_s: float = 20.0
) -> dict[str, float]:
    """Ring metrics over the last window_s, plus state-cost and ESS summaries."""
    window = max(1, round(window_s / period_s))
    if not np.isfinite(run.positions_m).all():
        nan = float("nan")
        return {
            "radius_mean_m": nan,
            "radius_std_m": nan,
            "angular_gap_cv": nan,
            "min_separation_m": nan,
            "state_cost_start": nan,
            "state_cost_end": nan,
            "ess_median": nan,
            "replan_ms_median": nan,
            "ring": 0.0,
            "diverged": 1.0,
        }
    metrics = ring_metrics(run.positions_m, window)
    early = max(1, round(2.0 / period_s))
    metrics["state_cost_start"] = float(np.mean(run.state_cost[:early]))
    metrics["state_cost_end"] = float(np.mean(run.state_cost[-window:]))
    metrics["ess_median"] = float(np.median(run.ess))
    metrics["replan_ms_median"] = float(np.median(run.compute_time_s) * 1e3)
    metrics["ring"] = float(is_ring(metrics))
    metrics["diverged"] = 0.0
    return metrics


def is_ring(metrics: dict[str, float]) -> bool:
    """True if every ring metric lies in the acceptance band (RING_LIMITS)."""
    return all(lo <= metrics[name] <= hi for name, (lo, hi) in RING_LIMITS.items())


def _floats(text: str) -> list[float]:
    return [float(eval_fraction(x)) for x in text.split(",") if x]


def eval_fraction(text: str) -> float:
    """Parse '0.1' or '1/15'."""
    if "/" in text:
        num, den = text.split("/")
        return float(num) / float(den)
    return float(text)


def main(argv: Sequence[str] | None = None) -> int:
    """Sweep the holding pattern in closed loop; print a table, maybe write JSON."""
    parser = argparse.ArgumentParser(
        prog="python -m groundstation.benchmarks.tuning",
        description=__doc__.split("\n")[0],
    )
    parser.add_argument("--vehicles", type=int, default=10)
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--duration", type=float, default=90.0, help="seconds")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..S-1")
    parser.add_argument("--model", choices=sorted(VEHICLES), default="lag")
    parser.add_argument("--lambdas", default="", help="temperatures, comma-separated")
    parser.add_argument("--dts", default="", help="rollout steps [s], e.g. 1/15,0.1")
    parser.add_argument("--horizon", type=float, default=1.0, help="H [s]")
    parser.add_argument("--gammas", default="", help="e.g. 0,0.5,1")
    parser.add_argument("--layouts", default="circle", help="circle,grid,grid2.5,line")
    parser.add_argument("--noise", type=float, default=None, help="sigma_u^2")
    parser.add_argument("--latency-comp", type=float, default=None, help="latency_s")
    parser.add_argument("--reference", choices=["measured", "commanded"], default=None)
    parser.add_argument("--lead", type=float, default=None, help="command_lead_s")
    parser.add_argument("--fill", choices=["repeat", "zero"], default=None)
    parser.add_argument("--radius", type=float, default=None, help="d [m]")
    parser.add_argument("--swirl", type=float, default=None, help="prior [m/s^2]")
    parser.add_argument("--json", default=None, help="write every run here")
    args = parser.parse_args(argv)

    base = holding_pattern_config(num_samples=args.samples)
    lambdas = _floats(args.lambdas) or [base.temperature]
    dts = _floats(args.dts) or [base.dt_s]
    gammas = _floats(args.gammas) or [base.gamma]
    layouts = [x for x in args.layouts.split(",") if x]
    vehicle = VEHICLES[args.model]
    cost = (
        HoldingPatternParams(radius_m=args.radius)
        if args.radius
        else holding_pattern_params(args.vehicles)
    )
    overrides: dict[str, object] = {}
    for name, value in (
        ("noise_variance", args.noise),
        ("latency_s", args.latency_comp),
        ("velocity_reference", args.reference),
        ("command_lead_s", args.lead),
        ("shift_fill", args.fill),
        ("initial_swirl_mps2", args.swirl),
    ):
        if value is not None:
            overrides[name] = value
    rows: list[dict[str, object]] = []
    header = (
        f"{'lambda':>7} {'dt':>6} {'gamma':>5} {'layout':>8} | {'ring':>5} "
        f"{'r_mean':>11} {'r_std':>11} {'gap_cv':>11} {'min_sep':>11} "
        f"{'ess':>7} {'ms':>6}"
    )
    print(header)
    for lam, dt, gamma, lay in itertools.product(lambdas, dts, gammas, layouts):
        cfg = dataclasses.replace(
            base,
            temperature=lam,
            dt_s=dt,
            horizon_steps=max(1, round(args.horizon / dt)),
            gamma=gamma,
            **overrides,  # type: ignore[arg-type]
        )
        runs = []
        for seed in range(args.seeds):
            started = time.perf_counter()
            run = run_closed_loop(
                dataclasses.replace(cfg, seed=seed),
                args.vehicles,
                vehicle,
                args.duration,
                layout(lay, args.vehicles),
                cost,
                sim_seed=1000 + seed,
            )
            metrics = score(run, cfg.replan_period_s)
            metrics["wall_s"] = time.perf_counter() - started
            runs.append(metrics)
            rows.append(
                {
                    "temperature": lam,
                    "dt_s": dt,
                    "gamma": gamma,
                    "layout": lay,
                    "seed": seed,
                    "model": args.model,
                    "vehicles": args.vehicles,
                    "samples": args.samples,
                    **{k: v for k, v in overrides.items()},
                    **metrics,
                }
            )

        def agg(name: str, runs: list[dict[str, float]] = runs) -> str:
            vals = np.array([r[name] for r in runs])
            return f"{vals.mean():5.2f}±{vals.std():4.2f}"

        rings = sum(int(r["ring"]) for r in runs)
        print(
            f"{lam:7.3g} {dt:6.3f} {gamma:5.2f} {lay:>8} | {rings:2d}/{len(runs):<2d} "
            f"{agg('radius_mean_m')} {agg('radius_std_m')} {agg('angular_gap_cv')} "
            f"{agg('min_separation_m')} "
            f"{np.median([r['ess_median'] for r in runs]):7.1f} "
            f"{np.median([r['replan_ms_median'] for r in runs]):6.2f}",
            flush=True,
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"argv": list(argv or sys.argv[1:]), "runs": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
