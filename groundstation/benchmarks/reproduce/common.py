"""What the experiments share: sizes, progress, claims, JSON-safe data."""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

SizeName = Literal["tiny", "full"]
Progress = Callable[[str], None]
"""Called with one line of progress (the runner prints it to stderr)."""

PROCESS_SEED_OFFSET = 1000
"""Point-mass process noise is seeded with seed + this (as scenario_checks)."""


def stderr_progress(prefix: str = "") -> Progress:
    """A Progress printing '[elapsed] prefix message' lines to stderr."""
    started = time.perf_counter()

    def report(message: str) -> None:
        elapsed = time.perf_counter() - started
        print(f"[{elapsed:7.1f} s] {prefix}{message}", file=sys.stderr, flush=True)

    return report


def silent(_message: str) -> None:
    """A Progress that says nothing."""


@dataclass
class Claim:
    """One statement of the paper, our number for it and whether it holds."""

    figure: str
    statement: str
    measured: str
    holds: bool

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class ExperimentResult:
    """What an experiment hands the runner: data for JSON and the figures."""

    name: str
    size: SizeName
    seed: int
    parameters: dict[str, Any]
    results: dict[str, Any]
    claims: list[Claim]
    figures: dict[str, str] = dataclasses.field(default_factory=dict)
    """figure id -> PNG file name (filled in by the runner)."""
    wall_s: float = 0.0

    def as_json(self) -> dict[str, Any]:
        data: dict[str, Any] = finite(
            {
                "experiment": self.name,
                "size": self.size,
                "seed": self.seed,
                "wall_s": self.wall_s,
                "parameters": self.parameters,
                "results": self.results,
                "claims": [c.as_json() for c in self.claims],
                "figures": self.figures,
            }
        )
        return data


def finite(value: Any) -> Any:
    """JSON-safe: non-finite floats become None, numpy values Python ones."""
    if isinstance(value, dict):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    if isinstance(value, np.ndarray):
        return finite(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """(mean, std) of the finite values; (nan, nan) if none."""
    arr = np.array([v for v in values if v is not None], dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return math.nan, math.nan
    return float(np.mean(arr)), float(np.std(arr))


def seeds_from(base: int, count: int) -> list[int]:
    """``count`` seeds from ``base`` on."""
    return list(range(base, base + count))
