"""Fig. 5a-d: the holding pattern on the planner's own model.

Every run flies point masses with process noise sigma_u^2
(``point_mass.fly_point_masses``) from the scenario's take-off circle, and is
scored by the PI planner's exact state cost r_HP of the states it planned from.

- 5a: r_HP over time, M = 10, N in {10, 10^2, 10^3}, ten realisations;
- 5b: r_HP averaged over the 20 ticks after one minute against M (d = M metres,
  the paper's scaling run), for several N; swarm mode from 30 vehicles, to 100;
- 5c: iLQG's over PI's mean r_HP after convergence against sigma_u^2, both MPC
  with H = 2 s at 15 Hz (iLQG: ``ilqg_mpc_step`` on ``SmoothHoldingCost``,
  certainty equivalent, so the same plan at every noise level);
- 5d: PI's effective sample size against sigma_u^2 (the same runs).

lambda follows sigma_u^2 at the holding pattern's R = lambda / sigma_u^2 = 2
(its tuned lambda = 0.2 at sigma_u^2 = 0.1), so that only the noise changes.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from groundstation import metrics
from groundstation.benchmarks.ilqg import IlqgProblem, SmoothHoldingCost
from groundstation.benchmarks.point_mass import PointMassRun, fly_point_masses
from groundstation.benchmarks.reproduce.common import (
    PROCESS_SEED_OFFSET,
    Claim,
    ExperimentResult,
    Progress,
    SizeName,
    mean_std,
    seeds_from,
)
from groundstation.benchmarks.reproduce.ilqg_planner import IlqgPlanner
from groundstation.benchmarks.scenario_checks import SWARM_FROM_VEHICLES
from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios.holding import (
    holding_pattern_config,
    holding_pattern_params,
    takeoff_layout_m,
)

PAPER_VEHICLES = 10
AFTER_ONE_MINUTE_TICKS = 20
"""Fig. 5b: the mean of r over this many ticks after one minute (paper)."""


@dataclass(frozen=True)
class HoldingSize:
    fig5a_samples: tuple[int, ...]
    fig5a_seeds: int
    fig5a_duration_s: float
    fig5b_vehicles: tuple[int, ...]
    fig5b_samples: tuple[int, ...]
    fig5b_seeds: int
    fig5b_large_seeds: int
    """Seeds of M >= 50."""
    fig5b_duration_s: float
    fig5c_noise: tuple[float, ...]
    fig5c_seeds: int
    fig5c_duration_s: float
    fig5c_window_s: float
    fig5c_samples: int
    sensitivity_factors: tuple[float, ...]
    """lambda times these at sigma_u^2 = 0.1 (Fig. 5c's PI runs are factor 1)."""


SIZES: dict[SizeName, HoldingSize] = {
    "tiny": HoldingSize(
        fig5a_samples=(10, 100),
        fig5a_seeds=2,
        fig5a_duration_s=3.0,
        fig5b_vehicles=(3, 30),
        fig5b_samples=(100,),
        fig5b_seeds=1,
        fig5b_large_seeds=1,
        fig5b_duration_s=2.0,
        fig5c_noise=(0.1, 1.0),
        fig5c_seeds=1,
        fig5c_duration_s=3.0,
        fig5c_window_s=1.0,
        fig5c_samples=200,
        sensitivity_factors=(2.0,),
    ),
    "full": HoldingSize(
        fig5a_samples=(10, 100, 1000),
        fig5a_seeds=10,
        fig5a_duration_s=60.0,
        fig5b_vehicles=(2, 3, 5, 10, 20, 50, 100),
        fig5b_samples=(10, 100, 1000, 10_000),
        fig5b_seeds=3,
        fig5b_large_seeds=1,
        fig5b_duration_s=60.0,
        fig5c_noise=(0.01, 0.1, 0.5, 1.0),
        fig5c_seeds=2,
        fig5c_duration_s=40.0,
        fig5c_window_s=15.0,
        fig5c_samples=10_000,
        sensitivity_factors=(0.5, 2.0),
    ),
}

CONTROL_COST = (
    holding_pattern_config().temperature / holding_pattern_config().noise_variance
)
"""R of the holding pattern (lambda = R sigma_u^2)."""


def _config(
    seed: int, samples: int, vehicles: int = PAPER_VEHICLES, **changes: Any
) -> PlannerConfig:
    cfg = holding_pattern_config(seed, num_samples=samples)
    if vehicles >= SWARM_FROM_VEHICLES:
        cfg = dataclasses.replace(cfg, mode="swarm")
    return dataclasses.replace(cfg, command_lead_s=None, **changes)


def scaling_cost(vehicles: int) -> HoldingPatternParams:
    """The paper's scaling run: d = M metres (beyond ten, the scenario's own
    large-swarm cost, which has d = M)."""
    if vehicles > PAPER_VEHICLES:
        return holding_pattern_params(vehicles)
    return dataclasses.replace(
        holding_pattern_params(vehicles), radius_m=float(vehicles)
    )


def _fly(
    cfg: PlannerConfig,
    cost: HoldingPatternParams,
    vehicles: int,
    seed: int,
    duration_s: float,
    planner: PathIntegralPlanner | None = None,
) -> PointMassRun:
    return fly_point_masses(
        cfg,
        cost,
        takeoff_layout_m(vehicles),
        duration_s,
        seed=seed + PROCESS_SEED_OFFSET,
        planner=planner,
    )


def fig5a(size: HoldingSize, seed: int, progress: Progress) -> dict[str, Any]:
    cases = []
    cost = holding_pattern_params(PAPER_VEHICLES)
    for n in size.fig5a_samples:
        series = []
        for s in seeds_from(seed, size.fig5a_seeds):
            run = _fly(_config(s, n), cost, PAPER_VEHICLES, s, size.fig5a_duration_s)
            series.append(run.state_cost)
        length = min(len(c) for c in series)
        arr = np.array([c[:length] for c in series])
        period = holding_pattern_config().replan_period_s
        tail = arr[:, -AFTER_ONE_MINUTE_TICKS:]
        cases.append(
            {
                "samples": n,
                "times_s": (np.arange(length) * period).round(4).tolist(),
                "state_cost_mean": np.mean(arr, axis=0).tolist(),
                "state_cost_std": np.std(arr, axis=0).tolist(),
                "start_cost_mean": float(np.mean(arr[:, 0])),
                "end_cost_mean": float(np.mean(tail)),
                "end_cost_std_between_runs": float(np.std(np.mean(tail, axis=1))),
                "end_cost_std_within_runs": float(np.mean(np.std(tail, axis=1))),
            }
        )
        progress(
            f"fig5a N={n}: start {cases[-1]['start_cost_mean']:.1f}, end "
            f"{cases[-1]['end_cost_mean']:.1f} +- "
            f"{cases[-1]['end_cost_std_between_runs']:.1f}"
        )
    return {"cases": cases}


def fig5b(size: HoldingSize, seed: int, progress: Progress) -> dict[str, Any]:
    cases = []
    period = holding_pattern_config().replan_period_s
    duration = size.fig5b_duration_s + AFTER_ONE_MINUTE_TICKS * period
    for m in size.fig5b_vehicles:
        cost = scaling_cost(m)
        count = size.fig5b_large_seeds if m >= 50 else size.fig5b_seeds
        for n in size.fig5b_samples:
            runs = []
            for s in seeds_from(seed, count):
                started = time.perf_counter()
                run = _fly(_config(s, n, m), cost, m, s, duration)
                tail = run.state_cost[-AFTER_ONE_MINUTE_TICKS:]
                window = run.positions_m[-AFTER_ONE_MINUTE_TICKS:]
                ring = metrics.ring_metrics(window)
                runs.append(
                    {
                        "seed": s,
                        "cost": float(np.mean(tail)),
                        "cost_std_over_ticks": float(np.std(tail)),
                        "radius_mean_m": float(ring["radius_mean_m"]),
                        "min_separation_m": metrics.min_separation_m(run.positions_m),
                        "diverged": bool(run.stopped_early),
                        "wall_s": time.perf_counter() - started,
                    }
                )
            c_mean, c_std = mean_std([r["cost"] for r in runs])
            cases.append(
                {
                    "vehicles": m,
                    "radius_m": cost.radius_m,
                    "samples": n,
                    "mode": "swarm" if m >= SWARM_FROM_VEHICLES else "exact",
                    "runs": runs,
                    "summary": {
                        "cost_mean": c_mean,
                        "cost_std": c_std,
                        "cost_per_vehicle": c_mean / m,
                    },
                }
            )
            progress(f"fig5b M={m} N={n}: cost {c_mean:.1f} +- {c_std:.1f}")
    return {"cases": cases}


def _ilqg_planner(cfg: PlannerConfig, cost: HoldingPatternParams) -> IlqgPlanner:
    smooth = SmoothHoldingCost(
        PAPER_VEHICLES,
        vmin_mps=cost.vmin_mps,
        vmax_mps=cost.vmax_mps,
        radius_m=cost.radius_m,
        c_hit=cost.c_hit,
        eps_m=cost.min_distance_m,
    )
    problem = IlqgProblem(
        PAPER_VEHICLES,
        smooth,
        cfg.horizon_steps,
        dt_s=cfg.dt_s,
        control_weight=CONTROL_COST,
    )
    return IlqgPlanner(
        cfg,
        PAPER_VEHICLES,
        cost,
        [problem],
        "mpc",
        initial_swirl_mps2=cfg.initial_swirl_mps2,
    )


def _window_values(run: PointMassRun, window_s: float, period: float) -> dict[str, Any]:
    k = max(1, round(window_s / period))
    cost = run.state_cost[-k:]
    ess = run.ess[-k:]
    return {
        "cost": float(np.mean(cost)) if not run.stopped_early else math.inf,
        "ess_median": float(np.median(ess)) if np.isfinite(ess).any() else math.nan,
        "min_separation_m": metrics.min_separation_m(run.positions_m),
        "replan_ms_median": float(np.median(run.compute_time_s) * 1e3),
        "diverged": bool(run.stopped_early),
    }


def fig5cd(size: HoldingSize, seed: int, progress: Progress) -> dict[str, Any]:
    """iLQG / PI after convergence and PI's ESS, against sigma_u^2 (H = 2 s)."""
    cost = holding_pattern_params(PAPER_VEHICLES)
    horizon = round(2.0 / holding_pattern_config().dt_s)
    period = holding_pattern_config().replan_period_s
    cases = []
    for sigma2 in size.fig5c_noise:
        per_method: dict[str, list[dict[str, Any]]] = {"pi": [], "ilqg": []}
        for s in seeds_from(seed, size.fig5c_seeds):
            cfg = _config(
                s,
                size.fig5c_samples,
                horizon_steps=horizon,
                noise_variance=sigma2,
                temperature=CONTROL_COST * sigma2,
            )
            for method in ("pi", "ilqg"):
                planner = _ilqg_planner(cfg, cost) if method == "ilqg" else None
                run = _fly(cfg, cost, PAPER_VEHICLES, s, size.fig5c_duration_s, planner)
                values = _window_values(run, size.fig5c_window_s, period)
                values["seed"] = s
                per_method[method].append(values)
        pi_cost, _ = mean_std([r["cost"] for r in per_method["pi"]])
        il_cost, _ = mean_std([r["cost"] for r in per_method["ilqg"]])
        ratios = [
            i["cost"] / p["cost"]
            for i, p in zip(per_method["ilqg"], per_method["pi"], strict=True)
        ]
        r_mean, r_std = mean_std(ratios)
        ess_mean, ess_std = mean_std([r["ess_median"] for r in per_method["pi"]])
        cases.append(
            {
                "noise_variance": sigma2,
                "temperature": CONTROL_COST * sigma2,
                "runs": per_method,
                "summary": {
                    "pi_cost": pi_cost,
                    "ilqg_cost": il_cost,
                    "ratio_mean": r_mean,
                    "ratio_std": r_std,
                    "ess_mean": ess_mean,
                    "ess_std": ess_std,
                    "pi_min_separation_m": min(
                        r["min_separation_m"] for r in per_method["pi"]
                    ),
                    "ilqg_min_separation_m": min(
                        r["min_separation_m"] for r in per_method["ilqg"]
                    ),
                },
            }
        )
        progress(
            f"fig5c s2={sigma2:g}: PI {pi_cost:.1f}, iLQG {il_cost:.1f}, "
            f"ratio {r_mean:.2f} +- {r_std:.2f}; ESS {ess_mean:.0f}"
        )
    return {"cases": cases, "horizon_steps": horizon}


def sensitivity(
    size: HoldingSize, seed: int, progress: Progress, cd: dict[str, Any]
) -> dict[str, Any]:
    """PI's cost after convergence (Fig. 5c's setting, sigma_u^2 = 0.1) against
    lambda, as a factor of R sigma_u^2; factor 1 is Fig. 5c's own run."""
    cost = holding_pattern_params(PAPER_VEHICLES)
    horizon = round(2.0 / holding_pattern_config().dt_s)
    period = holding_pattern_config().replan_period_s
    sigma2 = 0.1
    cases = [
        {
            "temperature_factor": 1.0,
            "temperature": CONTROL_COST * sigma2,
            "noise_variance": sigma2,
            "summary": {
                "cost_mean": c["summary"]["pi_cost"],
                "ess_mean": c["summary"]["ess_mean"],
            },
        }
        for c in cd["cases"]
        if c["noise_variance"] == sigma2
    ]
    for factor in size.sensitivity_factors:
        runs = []
        for s in seeds_from(seed, size.fig5c_seeds):
            cfg = _config(
                s,
                size.fig5c_samples,
                horizon_steps=horizon,
                noise_variance=sigma2,
                temperature=factor * CONTROL_COST * sigma2,
            )
            run = _fly(cfg, cost, PAPER_VEHICLES, s, size.fig5c_duration_s)
            values = _window_values(run, size.fig5c_window_s, period)
            values["seed"] = s
            runs.append(values)
        c_mean, c_std = mean_std([r["cost"] for r in runs])
        e_mean, _ = mean_std([r["ess_median"] for r in runs])
        cases.append(
            {
                "temperature_factor": factor,
                "temperature": factor * CONTROL_COST * sigma2,
                "noise_variance": sigma2,
                "runs": runs,
                "summary": {"cost_mean": c_mean, "cost_std": c_std, "ess_mean": e_mean},
            }
        )
        progress(
            f"lambda x{factor:g}: cost {c_mean:.1f} +- {c_std:.1f}, ESS {e_mean:.0f}"
        )
    return {"cases": cases}


def claims(
    a: dict[str, Any], b: dict[str, Any], cd: dict[str, Any], size: HoldingSize
) -> list[Claim]:
    ends = [c["end_cost_mean"] for c in a["cases"]]
    spreads = [c["end_cost_std_between_runs"] for c in a["cases"]]
    falls = all(c["end_cost_mean"] < c["start_cost_mean"] for c in a["cases"])
    out = [
        Claim(
            "5a",
            "The state cost falls from the start until the formation is reached; "
            "larger N gives a smaller cost at convergence and a smaller variance.",
            "end cost by N "
            + "/".join(str(n) for n in size.fig5a_samples)
            + ": "
            + "/".join(f"{e:.1f}" for e in ends)
            + " (std over runs "
            + "/".join(f"{s:.1f}" for s in spreads)
            + f"); falls from the start for every N: {falls}",
            falls and all(np.diff(ends) < 0.0) and spreads[-1] <= spreads[0],
        )
    ]
    by_m: dict[int, dict[int, float]] = {}
    for case in b["cases"]:
        by_m.setdefault(case["vehicles"], {})[case["samples"]] = case["summary"][
            "cost_mean"
        ]
    ordered = [
        all(np.diff([costs[n] for n in sorted(costs)]) <= 0.0)
        for costs in by_m.values()
    ]
    gains = {
        m: 1.0 - costs[max(costs)] / costs[min(costs)] for m, costs in by_m.items()
    }
    out.append(
        Claim(
            "5b",
            "For every M, larger N leads to a smaller state cost after one minute "
            "(d = M metres); extended here to M = 100 in swarm mode.",
            f"largest N below smallest N for {sum(g > 0 for g in gains.values())} of "
            f"{len(gains)} M, by "
            + "/".join(f"{100 * g:.2g}" for g in gains.values())
            + f" % (M = {', '.join(str(m) for m in by_m)}); monotone in N for "
            f"{sum(ordered)} of {len(ordered)}",
            all(g > 0.0 for g in gains.values()),
        )
    )
    ratios = [c["summary"]["ratio_mean"] for c in cd["cases"]]
    out.append(
        Claim(
            "5c",
            "After convergence iLQG's cost over PI's is above 1 at every noise "
            "level (MPC, H = 2 s, 15 Hz).",
            "iLQG/PI by sigma_u^2 "
            + "/".join(f"{s:g}" for s in size.fig5c_noise)
            + ": "
            + "/".join(f"{r:.2f}" for r in ratios),
            all(r > 1.0 for r in ratios),
        )
    )
    ess = [c["summary"]["ess_mean"] for c in cd["cases"]]
    out.append(
        Claim(
            "5d",
            "The ESS rises with the noise level (lambda = R sigma_u^2, R fixed).",
            "median ESS by sigma_u^2: " + "/".join(f"{e:.0f}" for e in ess),
            all(np.diff(ess) > 0.0),
        )
    )
    return out


def run(size_name: SizeName, seed: int, progress: Progress) -> ExperimentResult:
    size = SIZES[size_name]
    started = time.perf_counter()
    a = fig5a(size, seed, progress)
    b = fig5b(size, seed, progress)
    cd = fig5cd(size, seed, progress)
    sens = sensitivity(size, seed, progress, cd)
    base = holding_pattern_config()
    result = ExperimentResult(
        name="holding",
        size=size_name,
        seed=seed,
        parameters={
            "size": dataclasses.asdict(size),
            "model": "point masses, process noise sigma_u^2",
            "noise_variance": base.noise_variance,
            "temperature": base.temperature,
            "control_cost_R": CONTROL_COST,
            "horizon_s_5ab": base.horizon_s,
            "horizon_s_5cd": 2.0,
            "cost_5a_5c": dataclasses.asdict(holding_pattern_params(PAPER_VEHICLES)),
            "ilqg": "MPC: ilqg_mpc_step (MPC_CONFIG) on SmoothHoldingCost, "
            "R = lambda / sigma_u^2, first warm start the PI planner's swirl prior",
        },
        results={"fig5a": a, "fig5b": b, "fig5cd": cd, "lambda_sensitivity": sens},
        claims=claims(a, b, cd, size),
    )
    result.wall_s = time.perf_counter() - started
    return result
