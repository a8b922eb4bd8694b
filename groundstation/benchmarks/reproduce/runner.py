"""Run the experiments, write their JSON and figures, print the summary table."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from groundstation.benchmarks.machine import cpu_model
from groundstation.benchmarks.reproduce import catmouse, drunken, holding
from groundstation.benchmarks.reproduce.common import (
    ExperimentResult,
    Progress,
    SizeName,
    finite,
    stderr_progress,
)

EXPERIMENTS: dict[str, Callable[[SizeName, int, Progress], ExperimentResult]] = {
    "drunken": drunken.run,
    "holding": holding.run,
    "catmouse": catmouse.run,
}
"""Each experiment, in the order ``all`` runs them."""
SUMMARY_FILE = "reproduce.json"


def summary_table(results: Sequence[ExperimentResult]) -> str:
    """One row per claim: figure, holds, our number."""
    rows = [("figure", "holds", "measured")]
    for result in results:
        for claim in result.claims:
            rows.append((claim.figure, "yes" if claim.holds else "NO", claim.measured))
    width = [max(len(r[i]) for r in rows) for i in range(2)]
    lines = [f"{r[0]:<{width[0]}}  {r[1]:<{width[1]}}  {r[2]}" for r in rows]
    lines.insert(1, "-" * max(len(line) for line in lines))
    total = sum(r.wall_s for r in results)
    lines.append(f"({len(results)} experiments, {total:.0f} s)")
    return "\n".join(lines)


def run(
    names: Sequence[str],
    out_dir: Path,
    size: SizeName = "full",
    seed: int = 0,
    figures: bool = True,
    progress: Progress | None = None,
) -> list[ExperimentResult]:
    """Run ``names`` (see EXPERIMENTS), writing <name>.json, the PNGs and
    reproduce.json (every claim, wall times, the CPU) into out_dir."""
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; known: {list(EXPERIMENTS)}")
    if figures:
        from groundstation.benchmarks.reproduce import figures as drawing

        drawing._pyplot()  # fail before hours of work, not after
    out_dir.mkdir(parents=True, exist_ok=True)
    report = progress or stderr_progress()
    started = time.perf_counter()
    results = []
    for name in names:
        report(f"{name}: starting ({size} size)")
        result = EXPERIMENTS[name](size, seed, _prefixed(report, f"{name}: "))
        if figures:
            result.figures = drawing.draw(result, out_dir)
        path = out_dir / f"{name}.json"
        path.write_text(json.dumps(result.as_json(), indent=1))
        report(f"{name}: done in {result.wall_s:.1f} s -> {path}")
        results.append(result)
    summary: dict[str, Any] = {
        "size": size,
        "seed": seed,
        "experiments": list(names),
        "wall_s": time.perf_counter() - started,
        "cpu": cpu_model(),
        "claims": [
            c.as_json() | {"experiment": r.name} for r in results for c in r.claims
        ],
        "figures": {k: v for r in results for k, v in r.figures.items()},
        "experiment_wall_s": {r.name: r.wall_s for r in results},
    }
    (out_dir / SUMMARY_FILE).write_text(json.dumps(finite(summary), indent=1))
    return results


def _prefixed(progress: Progress, prefix: str) -> Progress:
    def report(message: str) -> None:
        progress(prefix + message)

    return report
