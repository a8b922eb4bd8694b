"""``groundstation bench flight``: closed-loop runs of the real agents on virtual time.

Prints one row per seed and the spread over seeds, and writes every row as JSON.
See ``virtual_flight`` for what is simulated.
"""

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from groundstation.benchmarks.virtual_flight import fly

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
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
