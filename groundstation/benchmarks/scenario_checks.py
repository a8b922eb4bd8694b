"""The closed-loop quality checks of ``groundstation bench scenarios``.

Each check flies one of the paper's experiments, seeded, on the point masses
(``point_mass.fly_point_masses``: the planner's own model with process noise) or on
the simulated vehicles (``virtual_flight.fly``: mission control, the agents and the
Pelican simulator), scores every run with the mission report's metrics
(``metrics.ring_metrics``, ``report.scenario_metrics``) and compares the result
with what the paper (and docs/architecture.md, "What the system does") says must
happen:

- ``ring``: the holding pattern forms for M in {2, 3, 5, 10, 30, 100} (d = M
  metres beyond ten vehicles; swarm mode from 30);
- ``samples``: the state cost after convergence falls as N grows;
- ``ess``: the effective sample size rises with sigma_u^2;
- ``cat_mouse``: four cats surround the mouse with H = 2 s; with H = 1 s it
  escapes more often;
- ``drunken``: at sigma_u^2 = 1e-3 most runs take the gap, at 1 most go around.

A check returns plain data (``CheckResult``): its parameters, seeds, the raw
values of every run, the summary over seeds and whether it passed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from groundstation import metrics
from groundstation.benchmarks.point_mass import PointMassRun, fly_point_masses
from groundstation.benchmarks.scenario_verdicts import (
    ARRIVED_WITHIN_M,
    ESCAPE_DISTANCE_M,
    classify_route,
    classify_surround,
    is_ring,
)
from groundstation.mission.report import REPORT_WINDOW_S
from groundstation.planner.costs import (
    CatMouseParams,
    CostParams,
    DrunkenQuadrotorParams,
)
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig, PlanOutput
from groundstation.scenarios.cat_mouse import cat_mouse_config, cat_mouse_layout_m
from groundstation.scenarios.drunken import drunken_config
from groundstation.scenarios.holding import (
    holding_pattern_config,
    holding_pattern_params,
    takeoff_layout_m,
)

FloatArray = npt.NDArray[np.float64]
Model = Literal["point_mass", "simulated"]

SWARM_FROM_VEHICLES = 30
"""The ring check plans in swarm mode from this many vehicles (exact mode costs
O(N T M^2) and its weights collapse there; docs/planner-tuning.md)."""
PROCESS_SEED_OFFSET = 1000
"""Point-mass process noise is seeded with seed + this (the planner with seed)."""


@dataclass(frozen=True)
class Budget:
    """Durations, seeds and sizes of one bench run (``--quick`` shrinks them)."""

    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds of the point-mass ring (M <= 10), samples and ESS checks."""
    cat_mouse_seeds: tuple[int, ...] = (0, 1, 2, 3, 4, 5)
    drunken_seeds: tuple[int, ...] = tuple(range(20))
    sim_seeds: tuple[int, ...] = (0, 1, 2, 3)
    """Seeds of the simulated drunken check."""
    sim_cat_mouse_seeds: tuple[int, ...] = tuple(range(8))
    """Seeds of the simulated cat and mouse: with four, one seed was a quarter of
    the held fraction, and float32 rounding in the weights tipped one (0.75 ->
    0.50; docs/planner-tuning.md, fifth pass)."""
    sim_ring_seeds: tuple[int, ...] = (0, 1)
    ring_vehicles: tuple[int, ...] = (2, 3, 5, 10, 30, 100)
    sim_ring_vehicles: tuple[int, ...] = (2, 3, 5, 10)
    """The ring on the simulated vehicles (30 and 100 only on the point masses)."""
    hundred_ring_samples: int = 10_000
    """N of the rings of 100 or more vehicles (the paper's 10^4, at the size the
    swarm mode must keep at 15 Hz); 10^4 below (paper)."""
    large_ring_seeds: tuple[int, ...] = (0, 1)
    """Seeds of the swarm-mode rings (M >= 30) on the point masses."""
    ring_s: float = 60.0
    """Flight time of the ring, samples and ESS checks [s] (paper: one minute)."""
    large_ring_s: float = 150.0
    """Flight time of the swarm-mode rings [s]: from the take-off circle a 100 m
    ring of 100 vehicles is round within 15 s and evenly spaced after about 100 s
    (docs/planner-tuning.md, "Large swarms")."""
    samples: tuple[int, ...] = (10, 100, 1000, 10_000)
    noise_variances: tuple[float, ...] = (0.01, 0.1, 0.5, 1.0)
    ess_s: float = 30.0
    cat_mouse_s: float = 60.0
    sim_cat_mouse_s: float = 40.0
    drunken_s: float = 40.0
    sim_drunken_s: float = 40.0
    window_s: float = REPORT_WINDOW_S
    """Ring metrics, state cost and ESS are taken over the last this-many s."""
    simulated: bool = True
    """Also fly the simulated vehicles (virtual_flight.fly)."""


QUICK = Budget(
    seeds=(0,),
    cat_mouse_seeds=(0, 1),
    drunken_seeds=(0, 1, 2, 3),
    sim_seeds=(0,),
    sim_cat_mouse_seeds=(0,),
    sim_ring_seeds=(0,),
    large_ring_seeds=(0,),
    ring_vehicles=(3, 10, 30),
    sim_ring_vehicles=(10,),
    ring_s=30.0,
    large_ring_s=90.0,  # a 30 m ring of 30 is evenly spaced after ~70 s
    samples=(10, 100, 1000),
    noise_variances=(0.01, 1.0),
    ess_s=15.0,
    cat_mouse_s=30.0,
    sim_cat_mouse_s=30.0,
    drunken_s=30.0,
    sim_drunken_s=30.0,
    window_s=10.0,
)


@dataclass
class CheckResult:
    """One check on one model: everything the JSON report and the table need."""

    name: str
    model: Model
    expectation: str
    """What must hold, in words."""
    parameters: dict[str, Any]
    seeds: list[int]
    cases: list[dict[str, Any]] = field(default_factory=list)
    """One entry per case (an M, an N, an H, a sigma^2): its parameters, ``runs``
    (raw values per seed) and ``summary``."""
    passed: bool = False
    summary: str = ""
    """One line for the table."""
    wall_s: float = 0.0

    def as_json(self) -> dict[str, Any]:
        """The result as JSON-safe data (non-finite numbers as null)."""
        data: dict[str, Any] = _finite(dataclasses.asdict(self))
        return data


def _finite(value: Any) -> Any:
    """JSON-safe: non-finite floats become None, numpy scalars Python numbers."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# -- runs ----------------------------------------------------------------------


def _point_mass_config(config: PlannerConfig) -> PlannerConfig:
    """The paper's command v + u*_0 (t' - t) for the point masses: they realise
    the planned acceleration at once, so the lead for a lagging PID would
    over-actuate them (docs/planner-tuning.md, item 4)."""
    return dataclasses.replace(config, command_lead_s=None)


def _window(run: PointMassRun, window_s: float, period_s: float) -> slice:
    return slice(max(0, run.times_s.size - max(1, round(window_s / period_s))), None)


def ring_samples(vehicles: int, budget: Budget) -> int:
    """N of the ring check: the paper's 10^4, below 100 vehicles."""
    return 10_000 if vehicles < 100 else budget.hundred_ring_samples


def _ring_run(
    m: int, seed: int, samples: int, duration_s: float, budget: Budget
) -> dict[str, Any]:
    cfg = holding_pattern_config(seed, num_samples=samples)
    if m >= SWARM_FROM_VEHICLES:
        cfg = dataclasses.replace(cfg, mode="swarm")
    cfg = _point_mass_config(cfg)
    cost = holding_pattern_params(m)
    run = fly_point_masses(
        cfg, cost, takeoff_layout_m(m), duration_s, seed=seed + PROCESS_SEED_OFFSET
    )
    return _ring_values(run, cfg, budget, cost.radius_m)


def _ring_values(
    run: PointMassRun, cfg: PlannerConfig, budget: Budget, radius_m: float
) -> dict[str, Any]:
    period = cfg.replan_period_s
    if run.stopped_early or not np.isfinite(run.positions_m).all():
        return {"diverged": True, "ring": False}
    window = _window(run, budget.window_s, period)
    values: dict[str, Any] = dict(metrics.ring_metrics(run.positions_m[window]))
    values["min_separation_m"] = metrics.min_separation_m(run.positions_m)
    end = run.positions_m[-1]
    values["radius_max_end_m"] = float(np.max(np.hypot(end[:, 0], end[:, 1])))
    cost = run.state_cost[window]
    values["state_cost_end"] = float(np.mean(cost))
    values["state_cost_rel_std_end"] = float(np.std(cost) / abs(np.mean(cost)))
    values["ess_median_end"] = float(np.median(run.ess[window]))
    values["replan_ms_median"] = float(np.median(run.compute_time_s) * 1e3)
    values["ring"] = is_ring(values, radius_m)
    return values


def _fractions(
    runs: Sequence[dict[str, Any]], key: str, labels: Sequence[str]
) -> dict[str, float]:
    """Share of the runs whose ``key`` is each label."""
    found = [r[key] for r in runs]
    return {label: found.count(label) / len(runs) for label in labels}


def _mean(values: Sequence[Any]) -> float:
    arr = np.array([v for v in values if v is not None], dtype=np.float64)
    return float(np.mean(arr)) if arr.size else math.nan


def check_ring(model: Model, budget: Budget) -> CheckResult:
    """The holding pattern for each M: ring metrics per seed, all must be rings."""
    from groundstation.benchmarks.virtual_flight import fly

    simulated = model == "simulated"
    vehicles = budget.sim_ring_vehicles if simulated else budget.ring_vehicles
    seeds = budget.seeds if model == "point_mass" else budget.sim_ring_seeds
    result = CheckResult(
        name="ring",
        model=model,
        expectation="every M and seed a ring: radius in [6/7, 10/7] d, radius std "
        "< d/7, gap CV < 0.35 over the last window, separation >= 1.5 m over the "
        "whole flight; d = 7 m up to ten vehicles, d = M m beyond",
        parameters={
            "vehicles": list(vehicles),
            "samples": {str(m): ring_samples(m, budget) for m in vehicles},
            "mode": {
                str(m): "swarm" if m >= SWARM_FROM_VEHICLES else "exact"
                for m in vehicles
            },
            "duration_s": {
                str(m): (
                    budget.large_ring_s if m >= SWARM_FROM_VEHICLES else budget.ring_s
                )
                for m in vehicles
            },
            "window_s": budget.window_s,
            "world": "realistic" if model == "simulated" else "point masses",
        },
        seeds=list(seeds),
    )
    cells = []
    for m in vehicles:
        large = m >= SWARM_FROM_VEHICLES
        case_seeds = seeds
        if large and model == "point_mass":
            case_seeds = budget.large_ring_seeds
        duration = budget.large_ring_s if large else budget.ring_s
        runs = []
        for seed in case_seeds:
            started = time.perf_counter()
            if model == "point_mass":
                values = _ring_run(m, seed, ring_samples(m, budget), duration, budget)
            else:
                flight = fly(
                    num_vehicles=m,
                    duration_s=duration,
                    seed=seed,
                    window_s=budget.window_s,
                )
                values = dict(flight.metrics)
                values["ess_median"] = flight.ess_median
                values["failsafe_events"] = flight.failsafe_events
                radius = holding_pattern_params(m).radius_m
                values["ring"] = is_ring(values, radius)
            values["seed"] = seed
            values["wall_s"] = time.perf_counter() - started
            runs.append(values)
        rings = sum(bool(r["ring"]) for r in runs)
        summary = {
            "rings": rings,
            "runs": len(runs),
            "radius_m": holding_pattern_params(m).radius_m,
            **{
                k: _mean([r.get(k) for r in runs])
                for k in (
                    "radius_mean_m",
                    "radius_std_m",
                    "angular_gap_cv",
                    "min_separation_m",
                )
            },
        }
        result.cases.append(
            {"vehicles": m, "seeds": list(case_seeds), "runs": runs, "summary": summary}
        )
        cells.append(f"M={m} ring {rings}/{len(runs)}")
    result.passed = all(
        c["summary"]["rings"] == c["summary"]["runs"] for c in result.cases
    )
    result.summary = ", ".join(cells)
    return result


def check_samples(budget: Budget) -> CheckResult:
    """State cost after convergence against N (M = 10, point masses)."""
    result = CheckResult(
        name="samples",
        model="point_mass",
        expectation="the state cost over the last window, averaged over seeds, "
        "falls as N grows",
        parameters={
            "vehicles": 10,
            "samples": list(budget.samples),
            "duration_s": budget.ring_s,
            "window_s": budget.window_s,
        },
        seeds=list(budget.seeds),
    )
    means = []
    for n in budget.samples:
        runs = []
        for seed in budget.seeds:
            started = time.perf_counter()
            values = _ring_run(10, seed, n, budget.ring_s, budget)
            values["seed"] = seed
            values["wall_s"] = time.perf_counter() - started
            runs.append(values)
        mean = _mean([r.get("state_cost_end", math.inf) for r in runs])
        means.append(mean)
        result.cases.append(
            {
                "samples": n,
                "runs": runs,
                "summary": {
                    "state_cost_end_mean": mean,
                    "rings": sum(bool(r["ring"]) for r in runs),
                },
            }
        )
    result.passed = bool(np.all(np.diff(means) < 0.0))
    result.summary = ", ".join(
        f"N={n} {c:.1f}" for n, c in zip(budget.samples, means, strict=True)
    )
    return result


ESS_VARIANTS = ("fixed_R", "fixed_lambda")
"""How lambda follows sigma_u^2 in the ESS check: ``fixed_R`` keeps the control
cost R = lambda / sigma_u^2 of the holding defaults (lambda = R sigma_u^2: more
noise, cheaper control, Sigma_u = lambda R^-1), the check's verdict;
``fixed_lambda`` keeps lambda (reported: with gamma = 0 the control cost does not
enter the weights, wider noise only spreads the path costs, and the ESS falls)."""


def check_ess(budget: Budget) -> CheckResult:
    """ESS against sigma_u^2 (M = 10, N = 10^4, point masses)."""
    base = holding_pattern_config(0)
    control_cost = base.temperature / base.noise_variance
    result = CheckResult(
        name="ess",
        model="point_mass",
        expectation="fixed R: the median ESS over the last window, averaged over "
        "seeds, rises with sigma_u^2",
        parameters={
            "vehicles": 10,
            "samples": base.num_samples,
            "noise_variances": list(budget.noise_variances),
            "control_cost_R": control_cost,
            "temperature_fixed_lambda": base.temperature,
            "duration_s": budget.ess_s,
            "window_s": budget.window_s,
            "process_noise": "sigma_u^2 (the planner's own model)",
        },
        seeds=list(budget.seeds),
    )
    means: dict[str, list[float]] = {v: [] for v in ESS_VARIANTS}
    for variant in ESS_VARIANTS:
        for sigma2 in budget.noise_variances:
            lam = control_cost * sigma2 if variant == "fixed_R" else base.temperature
            runs = []
            for seed in budget.seeds:
                started = time.perf_counter()
                cfg = _point_mass_config(
                    dataclasses.replace(
                        holding_pattern_config(seed),
                        noise_variance=sigma2,
                        temperature=lam,
                    )
                )
                run = fly_point_masses(
                    cfg,
                    holding_pattern_params(10),
                    takeoff_layout_m(10),
                    budget.ess_s,
                    seed=seed + PROCESS_SEED_OFFSET,
                )
                radius = holding_pattern_params(10).radius_m
                values = _ring_values(run, cfg, budget, radius)
                values["seed"] = seed
                values["wall_s"] = time.perf_counter() - started
                runs.append(values)
            mean = _mean([r.get("ess_median_end", 0.0) for r in runs])
            means[variant].append(mean)
            result.cases.append(
                {
                    "variant": variant,
                    "noise_variance": sigma2,
                    "temperature": lam,
                    "runs": runs,
                    "summary": {
                        "ess_mean": mean,
                        "rings": sum(bool(r["ring"]) for r in runs),
                    },
                }
            )
    result.passed = bool(np.all(np.diff(means["fixed_R"]) > 0.0))
    result.summary = "fixed R: " + ", ".join(
        f"s2={s:g} {e:.0f}"
        for s, e in zip(budget.noise_variances, means["fixed_R"], strict=True)
    )
    result.summary += (
        " (fixed lambda: " + ", ".join(f"{e:.0f}" for e in means["fixed_lambda"]) + ")"
    )
    return result


CAT_MOUSE_HORIZONS_S = (2.0, 1.0)
CAT_COUNT = 4


class ControlNoisePlanner(PathIntegralPlanner):
    """A planner whose velocity commands carry the paper's control noise.

    Each command gets ``xi ~ N(0, q T)`` per axis (T the replan period): the
    vehicle tracks the command, and the next command starts from the velocity it
    then measures, so the noise adds up to a velocity random walk of variance
    rate q, the ``d xi`` of the paper's Eq. 1 that the point masses have built in.
    The drunken quadrotor's noise level is a property of the vehicle in the paper
    ("control noise"); on the simulated vehicles only wind would otherwise move
    them, and at sigma_u^2 = 1 the planner, expecting the noise, creeps (measured:
    it stopped at the gap's mouth, 2 of 2 seeds).
    """

    def __init__(
        self,
        config: PlannerConfig,
        num_vehicles: int,
        cost: Any,
        control_noise_variance: float,
        seed: int,
    ) -> None:
        super().__init__(config, num_vehicles, cost)
        self._noise_std = math.sqrt(control_noise_variance * config.replan_period_s)
        self._noise = np.random.default_rng(seed)

    def plan(
        self,
        positions_m: npt.ArrayLike,
        velocities_mps: npt.ArrayLike,
        num_samples: int | None = None,
    ) -> PlanOutput:
        out = super().plan(positions_m, velocities_mps, num_samples)
        shape = out.velocity_command_mps.shape
        kick = self._noise_std * self._noise.standard_normal(shape)
        return dataclasses.replace(
            out, velocity_command_mps=out.velocity_command_mps + kick
        )


def _sim_planner_factory(
    config: Callable[[], PlannerConfig],
    control_noise_variance: float = 0.0,
    seed: int = 0,
) -> Callable[[PlannerConfig, int, CostParams], PathIntegralPlanner]:
    def factory(
        _config: PlannerConfig, num_vehicles: int, params: CostParams
    ) -> PathIntegralPlanner:
        planner: PathIntegralPlanner
        if control_noise_variance > 0.0:
            planner = ControlNoisePlanner(
                config(), num_vehicles, params, control_noise_variance, seed
            )
        else:
            planner = PathIntegralPlanner(config(), num_vehicles, cost=params)
        planner.warm_up()
        return planner

    return factory


def check_cat_mouse(model: Model, budget: Budget) -> CheckResult:
    """Four cats and the mouse, H = 2 s against H = 1 s."""
    from groundstation.benchmarks.virtual_flight import fly

    point_mass = model == "point_mass"
    seeds = budget.cat_mouse_seeds if point_mass else budget.sim_cat_mouse_seeds
    duration = budget.cat_mouse_s if point_mass else budget.sim_cat_mouse_s
    cost = CatMouseParams()
    result = CheckResult(
        name="cat_mouse",
        model=model,
        expectation="H = 2 s: the cats hold the mouse on most seeds (inside their "
        f"polygon most of the time, mean distance never above {ESCAPE_DISTANCE_M:g} "
        "m); H = 1 s: the mouse escapes on more seeds than at 2 s",
        parameters={
            "cats": CAT_COUNT,
            "horizons_s": list(CAT_MOUSE_HORIZONS_S),
            "duration_s": duration,
            "cost": dataclasses.asdict(cost),
            "layout_m": cat_mouse_layout_m(CAT_COUNT).tolist(),
            "mouse_start_m": [0.0, 0.0],
        },
        seeds=list(seeds),
    )
    for horizon in CAT_MOUSE_HORIZONS_S:
        runs = []
        for seed in seeds:
            started = time.perf_counter()
            period = cat_mouse_config(seed, horizon_s=horizon).replan_period_s
            if model == "point_mass":
                cfg = _point_mass_config(cat_mouse_config(seed, horizon_s=horizon))
                run = fly_point_masses(
                    cfg,
                    cost,
                    cat_mouse_layout_m(CAT_COUNT),
                    duration,
                    seed=seed + PROCESS_SEED_OFFSET,
                    mouse_start_m=(0.0, 0.0),
                )
                assert run.mouse_m is not None
                values = classify_surround(run.positions_m, run.mouse_m, period)
                values["ess_median"] = float(np.median(run.ess))
            else:

                def config(seed: int = seed, horizon: float = horizon) -> PlannerConfig:
                    return cat_mouse_config(seed, horizon_s=horizon)

                flight = fly(
                    num_vehicles=CAT_COUNT + 1,
                    duration_s=duration,
                    seed=seed,
                    scenario="cat_mouse",
                    planner_factory=_sim_planner_factory(config),
                )
                p = flight.positions_m
                values = classify_surround(p[:, :-1], p[:, -1], period)
                values["ess_median"] = flight.ess_median
                values["failsafe_events"] = flight.failsafe_events
            values["seed"] = seed
            values["wall_s"] = time.perf_counter() - started
            runs.append(values)
        result.cases.append(
            {
                "horizon_s": horizon,
                "runs": runs,
                "summary": _fractions(
                    runs, "outcome", ("surrounded", "chased", "escaped")
                )
                | {
                    "mouse_inside_fraction_mean": _mean(
                        [r["mouse_inside_fraction"] for r in runs]
                    ),
                    "mean_cat_mouse_distance_m_mean": _mean(
                        [r["mean_cat_mouse_distance_m"] for r in runs]
                    ),
                },
            }
        )
    long, short = (c["summary"] for c in result.cases)
    result.passed = long["surrounded"] > 0.5 and short["escaped"] > long["escaped"]
    result.summary = (
        f"H=2 s: held {long['surrounded']:.2f}, escaped {long['escaped']:.2f}; "
        f"H=1 s: held {short['surrounded']:.2f}, escaped {short['escaped']:.2f}"
    )
    return result


DRUNKEN_NOISE_VARIANCES = (1e-3, 1.0)
DRUNKEN_IDEAL_BELOW = 0.01
"""On the simulated vehicles a sigma_u^2 below this is flown in the ideal world.
The paper flew its low-noise run with the sensor noise switched off ("external
noise is thus limited to aerodynamic turbulences"); ``fly`` offers the whole
realistic world or the ideal one, and in the realistic one, wind and sensor
noise moved the vehicle by more than the gap's 1.5 m (measured, seeds 0-3 at
1e-3: gap 1, around 2, crashed 1; it overshot the target by up to 20 m)."""


def check_drunken(model: Model, budget: Budget) -> CheckResult:
    """The drunken quadrotor at low and high noise: route fractions and crashes."""
    from groundstation.benchmarks.virtual_flight import fly

    seeds = budget.drunken_seeds if model == "point_mass" else budget.sim_seeds
    duration = budget.drunken_s if model == "point_mass" else budget.sim_drunken_s
    cost = DrunkenQuadrotorParams()
    result = CheckResult(
        name="drunken",
        model=model,
        expectation="sigma_u^2 = 1e-3: most runs take the gap; sigma_u^2 = 1: most "
        "go around the building",
        parameters={
            "noise_variances": list(DRUNKEN_NOISE_VARIANCES),
            "samples": drunken_config().num_samples,
            "horizon_s": drunken_config().horizon_s,
            "temperature": {
                str(s): drunken_config(noise_variance=s).temperature
                for s in DRUNKEN_NOISE_VARIANCES
            },
            "duration_s": duration,
            "target_distance": cost.target_distance,
            "process_noise": "sigma_u^2"
            if model == "point_mass"
            else "sigma_u^2 added to the commands (ControlNoisePlanner)",
            "world": "point masses"
            if model == "point_mass"
            else {
                str(s): "realistic" if s >= DRUNKEN_IDEAL_BELOW else "ideal"
                for s in DRUNKEN_NOISE_VARIANCES
            },
        },
        seeds=list(seeds),
    )
    for sigma2 in DRUNKEN_NOISE_VARIANCES:
        runs = []
        for seed in seeds:
            started = time.perf_counter()
            if model == "point_mass":
                cfg = _point_mass_config(drunken_config(seed, noise_variance=sigma2))
                run = fly_point_masses(
                    cfg,
                    cost,
                    [[0.0, 0.0]],
                    duration,
                    seed=seed + PROCESS_SEED_OFFSET,
                    stop_within_m=ARRIVED_WITHIN_M,
                    target_m=cost.target_m,
                )
                values = classify_route(run.positions_m[:, 0], cost)
                values["flight_s"] = float(run.times_s[-1])
                values["ess_median"] = float(np.median(run.ess))
            else:

                def config(seed: int = seed, sigma2: float = sigma2) -> PlannerConfig:
                    return drunken_config(seed, noise_variance=sigma2)

                flight = fly(
                    num_vehicles=1,
                    duration_s=duration,
                    seed=seed,
                    scenario="drunken",
                    realistic=sigma2 >= DRUNKEN_IDEAL_BELOW,
                    planner_factory=_sim_planner_factory(
                        config, sigma2, seed + PROCESS_SEED_OFFSET
                    ),
                )
                values = classify_route(flight.positions_m[:, 0], cost)
                values["ess_median"] = flight.ess_median
                values["failsafe_events"] = flight.failsafe_events
            values["seed"] = seed
            values["wall_s"] = time.perf_counter() - started
            runs.append(values)
        result.cases.append(
            {
                "noise_variance": sigma2,
                "runs": runs,
                "summary": _fractions(
                    runs, "route", ("gap", "around", "stalled", "crashed")
                )
                | {"arrived": sum(bool(r["arrived"]) for r in runs) / len(runs)},
            }
        )
    low, high = (c["summary"] for c in result.cases)
    result.passed = low["gap"] > 0.5 and high["around"] > 0.5
    result.summary = "; ".join(
        f"s2={s:g}: gap {c['gap']:.2f} around {c['around']:.2f} "
        f"stalled {c['stalled']:.2f} crashed {c['crashed']:.2f}"
        for s, c in zip(DRUNKEN_NOISE_VARIANCES, (low, high), strict=True)
    )
    return result


CHECKS = ("ring", "samples", "ess", "cat_mouse", "drunken")
"""Every check, in the order they run."""


def run_check(name: str, model: Model, budget: Budget) -> CheckResult:
    """Run one check on one model (``samples`` and ``ess``: point masses only)."""
    started = time.perf_counter()
    if name == "ring":
        result = check_ring(model, budget)
    elif name == "samples":
        result = check_samples(budget)
    elif name == "ess":
        result = check_ess(budget)
    elif name == "cat_mouse":
        result = check_cat_mouse(model, budget)
    elif name == "drunken":
        result = check_drunken(model, budget)
    else:
        raise ValueError(f"unknown check {name!r}; known: {', '.join(CHECKS)}")
    result.wall_s = time.perf_counter() - started
    return result


def models_for(name: str, budget: Budget) -> list[Model]:
    """The models a check runs on under this budget."""
    if name in ("samples", "ess") or not budget.simulated:
        return ["point_mass"]
    return ["point_mass", "simulated"]
