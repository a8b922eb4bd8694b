"""Figs 3 and 4: the drunken quadrotor, PI against iLQG.

Fig. 3 flies the planner's own model (``point_mass.fly_point_masses``: point
masses with process noise sigma_u^2, the paper's control noise) from the origin
at sigma_u^2 = 1e-3 and 1: PI as in the paper (H = 3 s, 15 Hz, N = 2000, u = 0
at the start, lambda = R sigma_u^2 with the scenario's R = 50) and iLQG's
noise-free reference (solved once from the start, ``ilqg_homotopy``) flown with
its own linear feedback. Fig. 4 flies the full simulator (``virtual_flight.fly``:
mission control, the agents, the Pelicans in wind, turbulence and noisy sensors)
at sigma_u^2 = 0.5, the control noise added to every command, for several mean
wind speeds, and reports the cost of the runs that did not crash and the share
that crashed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from groundstation.benchmarks.ilqg import (
    IlqgConfig,
    IlqgProblem,
    IlqgResult,
    SmoothDrunkenCost,
    drunken_problems,
    ilqg_homotopy,
)
from groundstation.benchmarks.point_mass import fly_point_masses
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
from groundstation.benchmarks.scenario_checks import ControlNoisePlanner
from groundstation.benchmarks.scenario_verdicts import ARRIVED_WITHIN_M, classify_route
from groundstation.planner.costs import CostParams, DrunkenQuadrotorParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios.drunken import DRUNKEN_CONTROL_COST, drunken_config

ROUTES = ("gap", "around", "stalled", "crashed")
ILQG_HORIZON_S = 45.0
"""iLQG's finite horizon [s]: longer than every flight (40 s), so that the
reference, at the target after about 7 s, holds it there with iLQG's feedback
for the rest of the flight (past the horizon nothing would)."""
ILQG_CONTROL_WEIGHT = 3.0
"""iLQG's R. The PI planner's R = 50 leaves iLQG's plan from u = 0 at the
building's face; R = 3 reaches the target through the gap, with a top speed
under the 4.5 m/s cut of the closed loops (docs/reproduction.md). iLQG needs no
effective sample size, the reason the paper set PI's R high."""


@dataclass(frozen=True)
class DrunkenSize:
    """Seeds, durations and sweeps of Figs 3 and 4."""

    fig3_seeds: int
    fig3_duration_s: float
    fig3_samples: int
    fig4_seeds: int
    fig4_winds_mps: tuple[float, ...]
    fig4_duration_s: float
    sensitivity_seeds: int
    sensitivity_control_costs: tuple[float, ...]


SIZES: dict[SizeName, DrunkenSize] = {
    "tiny": DrunkenSize(
        fig3_seeds=1,
        fig3_duration_s=4.0,
        fig3_samples=200,
        fig4_seeds=1,
        fig4_winds_mps=(2.0,),
        fig4_duration_s=3.0,
        sensitivity_seeds=1,
        sensitivity_control_costs=(50.0,),
    ),
    "full": DrunkenSize(
        fig3_seeds=20,
        fig3_duration_s=40.0,
        fig3_samples=2000,
        fig4_seeds=20,
        fig4_winds_mps=(0.0, 3.0, 6.0),
        fig4_duration_s=40.0,
        sensitivity_seeds=6,
        sensitivity_control_costs=(10.0, 50.0, 200.0),
    ),
}

FIG3_NOISE = (1e-3, 1.0)
FIG3_METHODS = ("pi", "ilqg", "ilqg_open_loop")
"""iLQG's reference flown with its feedback, and open loop (its controls alone)."""
FIG4_NOISE = 0.5


def ilqg_problems(dt_s: float) -> list[IlqgProblem]:
    """iLQG's drunken problems (broad-to-sharp homotopy) for the whole flight."""
    return drunken_problems(
        round(ILQG_HORIZON_S / dt_s), dt_s, control_weight=ILQG_CONTROL_WEIGHT
    )


def solve_reference(dt_s: float, start: np.ndarray) -> IlqgResult:
    """iLQG's noise-free plan from ``start`` (x, y, vx, vy), u = 0 initially."""
    return ilqg_homotopy(ilqg_problems(dt_s), start, config=IlqgConfig())


def path_cost(
    path_m: np.ndarray, period_s: float, cost: DrunkenQuadrotorParams
) -> float:
    """sum over the flight of r(p) dt, r = w * dist(p, target) (the PI planner's
    state cost, geodesic distance), up to the end of the run."""
    d = cost.distance_m(path_m)
    return float(cost.target_weight * np.sum(d) * period_s)


def _pm_config(seed: int, sigma2: float, samples: int, r: float) -> PlannerConfig:
    cfg = drunken_config(seed, noise_variance=sigma2, control_cost=r)
    # the paper's command v + u*_0 (t' - t): the point masses realise it at once
    return dataclasses.replace(cfg, num_samples=samples, command_lead_s=None)


def _fly_pm(
    cfg: PlannerConfig,
    seed: int,
    duration_s: float,
    planner: PathIntegralPlanner | None = None,
) -> dict[str, Any]:
    cost = DrunkenQuadrotorParams()
    run = fly_point_masses(
        cfg,
        cost,
        [[0.0, 0.0]],
        duration_s,
        seed=seed + PROCESS_SEED_OFFSET,
        stop_within_m=ARRIVED_WITHIN_M,
        target_m=cost.target_m,
        planner=planner,
    )
    path = run.positions_m[:, 0]
    values = classify_route(path, cost)
    values["cost"] = path_cost(path, cfg.replan_period_s, cost)
    values["flight_s"] = float(run.times_s[-1])
    values["path_m"] = path.round(3).tolist()
    ess = run.ess[np.isfinite(run.ess)]
    values["ess_median"] = float(np.median(ess)) if ess.size else math.nan
    return values


def _fractions(runs: list[dict[str, Any]]) -> dict[str, float]:
    routes = [r["route"] for r in runs]
    out = {k: routes.count(k) / len(runs) for k in ROUTES}
    out["arrived"] = sum(bool(r["arrived"]) for r in runs) / len(runs)
    return out


def fig3(size: DrunkenSize, seed: int, progress: Progress) -> dict[str, Any]:
    """Routes at low and high noise, PI and iLQG (reference + feedback)."""
    dt = drunken_config().dt_s
    reference = solve_reference(dt, np.zeros(4))
    out: dict[str, Any] = {
        "ilqg_reference_path_m": reference.states[:, :2].round(3).tolist(),
        "ilqg_reference_iterations": reference.iterations,
        "ilqg_reference_route": classify_route(
            reference.states[:, :2], DrunkenQuadrotorParams()
        )["route"],
        "cases": [],
    }
    for sigma2 in FIG3_NOISE:
        for method in FIG3_METHODS:
            runs = []
            for s in seeds_from(seed, size.fig3_seeds):
                cfg = _pm_config(s, sigma2, size.fig3_samples, DRUNKEN_CONTROL_COST)
                planner: PathIntegralPlanner | None = None
                if method != "pi":
                    planner = IlqgPlanner(
                        cfg,
                        1,
                        DrunkenQuadrotorParams(),
                        ilqg_problems(dt),
                        "reference",
                        reference=reference,
                        feedback=method == "ilqg",
                    )
                values = _fly_pm(cfg, s, size.fig3_duration_s, planner)
                values["seed"] = s
                runs.append(values)
            summary = _fractions(runs)
            progress(
                f"fig3 {method} s2={sigma2:g}: "
                + ", ".join(f"{k} {v:.2f}" for k, v in summary.items())
            )
            out["cases"].append(
                {
                    "method": method,
                    "noise_variance": sigma2,
                    "runs": runs,
                    "summary": summary,
                }
            )
    return out


def sensitivity(size: DrunkenSize, seed: int, progress: Progress) -> dict[str, Any]:
    """PI's routes against R (lambda = R sigma_u^2) at both noise levels."""
    cases = []
    for r in size.sensitivity_control_costs:
        for sigma2 in FIG3_NOISE:
            runs = []
            for s in seeds_from(seed, size.sensitivity_seeds):
                cfg = _pm_config(s, sigma2, size.fig3_samples, r)
                values = _fly_pm(cfg, s, size.fig3_duration_s)
                values.pop("path_m")
                values["seed"] = s
                runs.append(values)
            summary = _fractions(runs)
            progress(
                f"lambda sensitivity R={r:g} s2={sigma2:g}: "
                f"gap {summary['gap']:.2f} around {summary['around']:.2f}"
            )
            cases.append(
                {
                    "control_cost_R": r,
                    "temperature": r * sigma2,
                    "noise_variance": sigma2,
                    "runs": runs,
                    "summary": summary,
                }
            )
    return {"cases": cases}


def _sim_planner(
    method: str, seed: int, cache: dict[str, IlqgResult]
) -> Any:  # a PlannerFactory
    def factory(
        _config: PlannerConfig, num_vehicles: int, params: CostParams
    ) -> PathIntegralPlanner:
        cfg = drunken_config(seed, noise_variance=FIG4_NOISE)
        planner: PathIntegralPlanner
        if method == "pi":
            planner = ControlNoisePlanner(
                cfg, num_vehicles, params, FIG4_NOISE, seed + PROCESS_SEED_OFFSET
            )
            planner.warm_up()
        else:
            planner = IlqgPlanner(
                cfg,
                num_vehicles,
                params,
                ilqg_problems(cfg.dt_s),
                "reference",
                control_noise_variance=FIG4_NOISE,
                noise_seed=seed + PROCESS_SEED_OFFSET,
                reference=cache.get("reference"),
            )
        return planner

    return factory


def fig4(size: DrunkenSize, seed: int, progress: Progress) -> dict[str, Any]:
    """Cost and crashes against wind on the full simulator, sigma_u^2 = 0.5."""
    from groundstation.benchmarks.virtual_flight import fly

    cost = DrunkenQuadrotorParams()
    period = drunken_config().replan_period_s
    cases = []
    # iLQG's reference is solved from the origin at rest: the vehicles hover
    # there after take-off, and the plan is deterministic, so it is solved once.
    cache = {"reference": solve_reference(period, np.zeros(4))}
    for wind in size.fig4_winds_mps:
        for method in ("pi", "ilqg"):
            runs = []
            for s in seeds_from(seed, size.fig4_seeds):
                started = time.perf_counter()
                flight = fly(
                    num_vehicles=1,
                    duration_s=size.fig4_duration_s,
                    seed=s,
                    scenario="drunken",
                    realistic=True,
                    planner_factory=_sim_planner(method, s, cache),
                    wind_speed_mps=wind,
                )
                path = flight.positions_m[:, 0]
                values = classify_route(path, cost)
                values["cost"] = path_cost(path, period, cost)
                values["seed"] = s
                values["failsafe_events"] = flight.failsafe_events
                values["wall_s"] = time.perf_counter() - started
                if s == seed:
                    values["path_m"] = path.round(3).tolist()
                runs.append(values)
            ok = [r["cost"] for r in runs if r["route"] != "crashed"]
            c_mean, c_std = mean_std(ok)
            summary = _fractions(runs) | {"cost_mean": c_mean, "cost_std": c_std}
            progress(
                f"fig4 {method} wind={wind:g} m/s: crashed {summary['crashed']:.2f}, "
                f"cost {c_mean:.1f} +- {c_std:.1f}"
            )
            cases.append(
                {"method": method, "wind_mps": wind, "runs": runs, "summary": summary}
            )
    return {"cases": cases}


def _case(out: dict[str, Any], **match: Any) -> dict[str, Any]:
    for case in out["cases"]:
        if all(case[k] == v for k, v in match.items()):
            summary: dict[str, Any] = case["summary"]
            return summary
    raise KeyError(match)


def claims(
    f3: dict[str, Any], f4: dict[str, Any], winds: tuple[float, ...]
) -> list[Claim]:
    lo_pi, lo_il = (_case(f3, method=m, noise_variance=1e-3) for m in ("pi", "ilqg"))
    hi_pi, hi_il, hi_ol = (
        _case(f3, method=m, noise_variance=1.0) for m in FIG3_METHODS
    )
    out = [
        Claim(
            "3 (left)",
            "At sigma_u^2 = 1e-3 both PI and iLQG take the gap.",
            f"gap: PI {lo_pi['gap']:.2f}, iLQG {lo_il['gap']:.2f} of runs "
            f"(crashed: PI {lo_pi['crashed']:.2f}, iLQG {lo_il['crashed']:.2f})",
            lo_pi["gap"] > 0.5 and lo_il["gap"] > 0.5,
        ),
        Claim(
            "3 (right)",
            "At sigma_u^2 = 1 PI goes around the building; iLQG's reference does "
            "not change and collides when flown noisily.",
            f"PI around {hi_pi['around']:.2f} (crashed {hi_pi['crashed']:.2f}); "
            f"iLQG reference route {f3['ilqg_reference_route']}; flown with its "
            f"feedback: gap {hi_il['gap']:.2f}, crashed {hi_il['crashed']:.2f}; "
            f"open loop: crashed {hi_ol['crashed']:.2f}",
            hi_pi["around"] > 0.5
            and f3["ilqg_reference_route"] == "gap"
            and hi_il["crashed"] > hi_pi["crashed"],
        ),
    ]
    pi_crash = [_case(f4, method="pi", wind_mps=w)["crashed"] for w in winds]
    il_crash = [_case(f4, method="ilqg", wind_mps=w)["crashed"] for w in winds]
    pi_cost = [_case(f4, method="pi", wind_mps=w)["cost_mean"] for w in winds]
    out.append(
        Claim(
            "4 (right)",
            "In wind (sigma_u^2 = 0.5) iLQG crashes often, PI only occasionally.",
            "crashed, by wind "
            + ", ".join(f"{w:g} m/s" for w in winds)
            + ": PI "
            + "/".join(f"{c:.2f}" for c in pi_crash)
            + ", iLQG "
            + "/".join(f"{c:.2f}" for c in il_crash),
            all(i > p for i, p in zip(il_crash, pi_crash, strict=True))
            and max(pi_crash) <= 0.25,
        )
    )
    finite_cost = [c for c in pi_cost if math.isfinite(c)]
    out.append(
        Claim(
            "4 (left)",
            "Stronger wind raises the cost of PI's solutions.",
            "PI cost (not crashed), by wind: " + "/".join(f"{c:.1f}" for c in pi_cost),
            len(finite_cost) >= 2 and finite_cost[-1] > finite_cost[0],
        )
    )
    return out


def run(size_name: SizeName, seed: int, progress: Progress) -> ExperimentResult:
    size = SIZES[size_name]
    started = time.perf_counter()
    f3 = fig3(size, seed, progress)
    sens = sensitivity(size, seed, progress)
    f4 = fig4(size, seed, progress)
    cfg = drunken_config()
    result = ExperimentResult(
        name="drunken",
        size=size_name,
        seed=seed,
        parameters={
            "size": dataclasses.asdict(size),
            "pi": {
                "samples": size.fig3_samples,
                "horizon_s": cfg.horizon_s,
                "replan_hz": 1.0 / cfg.replan_period_s,
                "control_cost_R": DRUNKEN_CONTROL_COST,
                "temperature": "R * sigma_u^2",
                "initial_control": "u = 0",
            },
            "ilqg": {
                "horizon_s": ILQG_HORIZON_S,
                "control_weight_R": ILQG_CONTROL_WEIGHT,
                "cost": dataclasses.asdict(SmoothDrunkenCost()),
                "homotopy_rho_kappa_m": [[1.0, 1.0], [0.15, 0.1]],
                "initial_control": "u = 0",
                "flown": "noise-free reference + its linear feedback",
            },
            "fig3_model": "point masses, process noise sigma_u^2",
            "fig4_model": "full simulator (realistic world), sigma_u^2 = 0.5 "
            "added to the commands",
            "fig4_noise_variance": FIG4_NOISE,
        },
        results={"fig3": f3, "fig4": f4, "lambda_sensitivity": sens},
        claims=claims(f3, f4, size.fig4_winds_mps),
    )
    result.wall_s = time.perf_counter() - started
    return result
