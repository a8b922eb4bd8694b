"""``groundstation bench scenarios``: the paper's experiments as closed-loop checks.

Runs the checks of ``scenario_checks`` (the ring for M in {2, 3, 5, 10, 30, 100},
state cost against N, ESS against sigma_u^2, cat and mouse at H = 2 s and 1 s, the
drunken quadrotor at sigma_u^2 = 1e-3 and 1) on the point masses and, where it
applies, the simulated vehicles; prints one row per check and model and writes
every run's raw values as JSON (``--json FILE``). Everything is seeded: the point
masses give the same numbers for the same seeds whatever the machine's load (the
replan times in the JSON aside). The defaults take about 10 minutes on two cores;
``--quick`` about 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from groundstation.benchmarks.scenario_checks import (
    CHECKS,
    QUICK,
    Budget,
    CheckResult,
    models_for,
    run_check,
)


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split(",") if x.strip())


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(x) for x in text.split(",") if x.strip())


def parser() -> argparse.ArgumentParser:
    """The command line of ``groundstation bench scenarios``."""
    p = argparse.ArgumentParser(
        prog="groundstation bench scenarios",
        description="Closed-loop checks of the paper's scenarios (holding pattern, "
        "cat and mouse, drunken quadrotor) on the point masses and the simulated "
        "vehicles, seeded; a table on stdout, every run in JSON.",
    )
    p.add_argument(
        "--checks",
        default=",".join(CHECKS),
        help=f"comma-separated, from {', '.join(CHECKS)} (default: all)",
    )
    p.add_argument("--quick", action="store_true", help="fewer seeds, shorter runs")
    p.add_argument(
        "--seeds",
        type=_ints,
        default=None,
        help="seeds of every check, e.g. 0,1,2 (default: per check)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="flight time of every run [s] (default: per check)",
    )
    p.add_argument(
        "--vehicles",
        type=_ints,
        default=None,
        help="the ring check's fleet sizes, e.g. 2,3,10",
    )
    p.add_argument(
        "--samples",
        type=_ints,
        default=None,
        help="the samples check's N values, e.g. 10,100,1000",
    )
    p.add_argument(
        "--noise",
        type=_floats,
        default=None,
        help="the ESS check's sigma_u^2 values, e.g. 0.01,0.1,0.5,1",
    )
    p.add_argument(
        "--no-sim",
        action="store_true",
        help="point masses only (skip the simulated vehicles)",
    )
    p.add_argument("--json", type=Path, default=None, help="write the results here")
    p.add_argument(
        "--strict", action="store_true", help="exit with 1 when a check fails"
    )
    return p


def budget_from(args: argparse.Namespace) -> Budget:
    """The budget the arguments ask for (``--quick`` first, then overrides)."""
    budget = QUICK if args.quick else Budget()
    changes: dict[str, Any] = {}
    if args.seeds is not None:
        for name in (
            "seeds",
            "cat_mouse_seeds",
            "drunken_seeds",
            "sim_seeds",
            "sim_cat_mouse_seeds",
            "sim_ring_seeds",
            "large_ring_seeds",
        ):
            changes[name] = args.seeds
    if args.duration is not None:
        for name in (
            "ring_s",
            "large_ring_s",
            "ess_s",
            "cat_mouse_s",
            "sim_cat_mouse_s",
            "drunken_s",
            "sim_drunken_s",
        ):
            changes[name] = args.duration
        changes["window_s"] = min(budget.window_s, args.duration / 2.0)
    if args.vehicles is not None:
        changes["ring_vehicles"] = args.vehicles
        changes["sim_ring_vehicles"] = tuple(m for m in args.vehicles if m <= 10)
    if args.samples is not None:
        changes["samples"] = args.samples
    if args.noise is not None:
        changes["noise_variances"] = args.noise
    if args.no_sim:
        changes["simulated"] = False
    return dataclasses.replace(budget, **changes)


def _row(result: CheckResult) -> str:
    verdict = "PASS" if result.passed else "FAIL"
    return (
        f"{result.name:<10} {result.model:<11} {verdict:<5} {result.wall_s:>7.1f}  "
        f"{result.summary}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the checks; 0 when they ran (with ``--strict``: and passed), 1 when
    ``--strict`` and a check failed, 2 on bad arguments."""
    args = parser().parse_args(argv)
    names = [c.strip() for c in args.checks.split(",") if c.strip()]
    unknown = sorted(set(names) - set(CHECKS))
    if unknown:
        print(
            f"groundstation bench scenarios: unknown check(s) {unknown}; "
            f"known: {', '.join(CHECKS)}",
            file=sys.stderr,
        )
        return 2
    budget = budget_from(args)
    # hundreds of missions take off and land: their lifecycle lines (and the
    # failsafes of a mouse that escapes to the geofence, counted in the JSON)
    # would bury the table
    logging.getLogger("groundstation.mission").setLevel(logging.WARNING)
    logging.getLogger("vehicle_agent").setLevel(logging.ERROR)
    started = time.perf_counter()
    print(
        f"scenario checks{' (quick)' if args.quick else ''}: {', '.join(names)}; "
        f"point masses{' and simulated vehicles' if budget.simulated else ''}"
    )
    print(f"{'check':<10} {'model':<11} {'':<5} {'wall_s':>7}  result")
    results: list[CheckResult] = []
    for name in names:
        for model in models_for(name, budget):
            result = run_check(name, model, budget)
            results.append(result)
            print(_row(result), flush=True)
    passed = all(r.passed for r in results)
    wall = time.perf_counter() - started
    print(f"{sum(r.passed for r in results)}/{len(results)} passed in {wall:.0f} s")
    if args.json is not None:
        report = {
            "argv": list(argv) if argv is not None else sys.argv[1:],
            "quick": bool(args.quick),
            "budget": dataclasses.asdict(budget),
            "passed": passed,
            "wall_s": wall,
            "checks": [r.as_json() for r in results],
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, allow_nan=False))
        print(f"wrote {args.json}")
    return 1 if args.strict and not passed else 0


if __name__ == "__main__":
    sys.exit(main())
