"""Fig. 7: cat and mouse, four cats, H = 1 s against H = 2 s.

The paper's setting (N = 10^4, sigma_u^2 = 0.5, d = 30 m, vmin = 1, vmax = 4,
the mouse fleeing at 3 m/s) on the planner's own model
(``point_mass.fly_point_masses``, process noise sigma_u^2, the mouse flown by
the scenario's flee law). The number: the fraction of the time the mouse is
inside the cats' polygon (``cat_mouse.surround_metrics``), and each run's
outcome (``scenario_verdicts.classify_surround``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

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
from groundstation.benchmarks.scenario_checks import CAT_COUNT
from groundstation.benchmarks.scenario_verdicts import classify_surround
from groundstation.planner.costs import CatMouseParams
from groundstation.scenarios.cat_mouse import cat_mouse_config, cat_mouse_layout_m

HORIZONS_S = (1.0, 2.0)
OUTCOMES = ("surrounded", "chased", "escaped")


@dataclass(frozen=True)
class CatMouseSize:
    seeds: int
    duration_s: float
    samples: int


SIZES: dict[SizeName, CatMouseSize] = {
    "tiny": CatMouseSize(seeds=1, duration_s=3.0, samples=500),
    "full": CatMouseSize(seeds=10, duration_s=60.0, samples=10_000),
}


def fig7(size: CatMouseSize, seed: int, progress: Progress) -> dict[str, Any]:
    cost = CatMouseParams()
    cases = []
    for horizon in HORIZONS_S:
        runs = []
        for s in seeds_from(seed, size.seeds):
            cfg = dataclasses.replace(
                cat_mouse_config(s, horizon_s=horizon),
                num_samples=size.samples,
                command_lead_s=None,
            )
            run = fly_point_masses(
                cfg,
                cost,
                cat_mouse_layout_m(CAT_COUNT),
                size.duration_s,
                seed=s + PROCESS_SEED_OFFSET,
                mouse_start_m=(0.0, 0.0),
            )
            assert run.mouse_m is not None
            values = classify_surround(
                run.positions_m, run.mouse_m, cfg.replan_period_s
            )
            values["seed"] = s
            if s == seed:
                values["cats_m"] = run.positions_m.round(3).tolist()
                values["mouse_m"] = run.mouse_m.round(3).tolist()
            runs.append(values)
        inside, inside_std = mean_std([r["mouse_inside_fraction"] for r in runs])
        outcomes = [r["outcome"] for r in runs]
        summary = {k: outcomes.count(k) / len(runs) for k in OUTCOMES} | {
            "inside_fraction_mean": inside,
            "inside_fraction_std": inside_std,
        }
        progress(
            f"fig7 H={horizon:g} s: surrounded {inside:.2f} of the time; "
            + ", ".join(f"{k} {summary[k]:.2f}" for k in OUTCOMES)
        )
        cases.append({"horizon_s": horizon, "runs": runs, "summary": summary})
    return {"cases": cases}


def claims(f7: dict[str, Any]) -> list[Claim]:
    short, long = (c["summary"] for c in f7["cases"])
    return [
        Claim(
            "7",
            "With H = 2 s the four cats surround the mouse and keep it; with "
            "H = 1 s the surround is not stable and the mouse escapes.",
            "mouse inside the cats' polygon: H = 2 s "
            f"{long['inside_fraction_mean']:.2f}"
            f" of the time (escaped in {long['escaped']:.2f} of runs), H = 1 s "
            f"{short['inside_fraction_mean']:.2f} (escaped in {short['escaped']:.2f})",
            long["inside_fraction_mean"] > short["inside_fraction_mean"]
            and long["inside_fraction_mean"] > 0.5
            and short["escaped"] > long["escaped"],
        )
    ]


def run(size_name: SizeName, seed: int, progress: Progress) -> ExperimentResult:
    size = SIZES[size_name]
    started = time.perf_counter()
    f7 = fig7(size, seed, progress)
    result = ExperimentResult(
        name="catmouse",
        size=size_name,
        seed=seed,
        parameters={
            "size": dataclasses.asdict(size),
            "cats": CAT_COUNT,
            "horizons_s": list(HORIZONS_S),
            "noise_variance": cat_mouse_config().noise_variance,
            "temperature": cat_mouse_config().temperature,
            "cost": dataclasses.asdict(CatMouseParams()),
            "model": "point masses, process noise sigma_u^2",
        },
        results={"fig7": f7},
        claims=claims(f7),
    )
    result.wall_s = time.perf_counter() - started
    return result
