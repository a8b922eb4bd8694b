"""``groundstation bench flight``: closed-loop runs of the real agents on virtual time.

Prints one row per seed and the spread over seeds, and writes every row as JSON.
See ``virtual_flight`` for what is simulated.
"""

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from groundstation.benchmarks.machine import cpu_model
from groundstation.benchmarks.virtual_flight import FlightResult, fly
from groundstation.mission.planning import planner_factory_for

_COLUMNS = (
    ("seed", "{:>4d}"),
    ("radius_mean_m", "{:>8.2f}"),
    ("radius_std_m", "{:>8.3f}"),
    ("angular_gap_cv", "{:>8.3f}"),
    ("min_separation_m", "{:>8.2f}"),
    ("ess_median", "{:>8.0f}"),
    ("replan_ms_p50", "{:>8.1f}"),
    ("failsafe_events", "{:>6d}"),
    ("wall_s", "{:>7.1f}"),
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="groundstation bench flight",
        description="Fly the real agents and mission control in one process on "
        "virtual time (no network) and report the formation per seed.",
    )
    parser.add_argument("--vehicles", type=int, default=10)
    parser.add_argument("--scenario", default="holding")
    parser.add_argument(
        "--duration",
        type=float,
        default=90.0,
        help="seconds of running mission (virtual)",
    )
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated")
    parser.add_argument("--world", choices=["realistic", "ideal"], default="realistic")
    parser.add_argument(
        "--shards",
        default=None,
        help="comma-separated planner shard counts to fly side by side, with "
        "the shards' columns (0: the centralized planner; N: N shards in this "
        "process, each against the others' plans)",
    )
    parser.add_argument("--mode", choices=["exact", "swarm"], default=None)
    parser.add_argument(
        "--samples", type=int, default=None, help="N per planner (shard)"
    )
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.shards is not None:
        shard_counts = [int(s) for s in args.shards.split(",") if s.strip()]
        if any(n < 0 for n in shard_counts) or not shard_counts:
            parser.error("--shards: counts >= 0")
        return _sharded(args, shard_counts)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    print(
        f"{args.scenario}, {args.vehicles} vehicles, {args.duration:.0f} s, "
        f"{args.world} world; ring metrics over the last 20 s"
    )
    print(" ".join(f"{name[:8]:>8}" for name, _ in _COLUMNS))
    rows = []
    for seed in seeds:
        result = fly(
            num_vehicles=args.vehicles,
            duration_s=args.duration,
            seed=seed,
            realistic=args.world == "realistic",
            scenario=args.scenario,
            planner_factory=planner_factory_for(args.mode or "exact"),
            num_samples=args.samples,
        )
        row = result.summary()
        rows.append(row)
        print(" ".join(fmt.format(row[name]) for name, fmt in _COLUMNS), flush=True)
    for stat, fn in (("median", np.median), ("worst", None)):
        cells = []
        for name, _ in _COLUMNS[1:5]:
            values = np.array([r[name] for r in rows])
            if fn is not None:
                cells.append(f"{fn(values):>8.3f}")
            elif name == "min_separation_m":
                cells.append(f"{values.min():>8.3f}")
            elif name == "radius_mean_m":
                far = values[np.argmax(np.abs(values - 8.0))]
                cells.append(f"{far:>8.3f}")
            else:
                cells.append(f"{values.max():>8.3f}")
        print(f"{stat:>8} " + " ".join(cells))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"runs": rows}, indent=2))
        print(f"wrote {args.json}")
    return 0


_SHARD_COLUMNS = (
    ("shards", "{:>6d}"),
    ("seed", "{:>4d}"),
    ("radius_mean_m", "{:>8.2f}"),
    ("angular_gap_cv", "{:>8.3f}"),
    ("min_separation_m", "{:>8.2f}"),
    ("border_min_separation_m", "{:>8.2f}"),
    ("state_cost_mean", "{:>8.0f}"),
    ("crashed", "{:>6d}"),
    ("ess_median", "{:>8.0f}"),
    ("replan_ms_p50", "{:>8.1f}"),
    ("shard_replan_ms_p50_max", "{:>8.1f}"),
    ("cpu_ms_per_vehicle_tick", "{:>8.3f}"),
    ("wire_kB_per_s", "{:>8.1f}"),
    ("wall_s", "{:>7.1f}"),
)


def _sharded(args: argparse.Namespace, shard_counts: list[int]) -> int:
    """Fly the same scenario and seeds with each shard count, side by side."""
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    mode: Literal["exact", "swarm"] = args.mode or (
        "swarm" if args.vehicles > 10 else "exact"
    )
    print(
        f"{args.scenario}, {args.vehicles} vehicles, {args.duration:.0f} s, "
        f"{args.world} world, {mode} mode, N = {args.samples or 'default'} per "
        f"planner; ring metrics over the last 20 s; CPU: {cpu_model()}"
    )
    print(" ".join(f"{name[:8]:>8}" for name, _ in _SHARD_COLUMNS))
    rows = []
    for count in shard_counts:
        for seed in seeds:
            result = fly(
                num_vehicles=args.vehicles,
                duration_s=args.duration,
                seed=seed,
                realistic=args.world == "realistic",
                scenario=args.scenario,
                planner_factory=planner_factory_for(mode),
                shards=count,
                planner_mode=mode,
                num_samples=args.samples,
            )
            row = result.summary()
            row.setdefault("shards", 0)
            row.setdefault("border_min_separation_m", float("nan"))
            row.setdefault("shard_replan_ms_p50_max", row["replan_ms_p50"])
            row.setdefault("wire_bytes_per_s", 0.0)
            row["wire_kB_per_s"] = row["wire_bytes_per_s"] / 1e3
            row["cpu_ms_per_vehicle_tick"] = _cpu_ms_per_vehicle_tick(result)
            rows.append(row)
            print(
                " ".join(fmt.format(row[name]) for name, fmt in _SHARD_COLUMNS),
                flush=True,
            )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps({"cpu": cpu_model(), "mode": mode, "runs": rows}, indent=2)
        )
        print(f"wrote {args.json}")
    return 0


def _cpu_ms_per_vehicle_tick(result: FlightResult) -> float:
    """CPU time per vehicle per tick [ms]: a tick's median CPU time (mission
    control and the planner, or every shard and the wire, all threads) over the
    vehicles."""
    return result.tick_cpu_ms_p50 / result.num_vehicles


if __name__ == "__main__":
    sys.exit(main())
