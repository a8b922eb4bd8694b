"""``groundstation bench planner``: replan timings of the PI planner and its baselines.

Times ``PathIntegralPlanner.plan`` at a given (M, N, T) on the holding pattern near
its ring, and in the same run, on the identical problem, the plain NumPy
implementation of Algorithm 1 (``baseline.py``) and, when importable, the
``pytorch-mppi`` library on the CPU; prints a table with the ratios and writes JSON.
The CLI owner wires ``groundstation bench planner`` to ``main(argv)``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from groundstation.planner.baseline import NumpyPathIntegral
from groundstation.planner.mppi import PathIntegralPlanner
from groundstation.planner.scenarios import (
    holding_pattern_config,
    holding_pattern_params,
)

FloatArray = npt.NDArray[np.float64]

TABLE_AGENTS = (1, 3, 10, 30, 100)
TABLE_SAMPLES = (1_000, 10_000, 100_000)
BASELINE_MAX_WORK = 3e8
"""Skip the NumPy baseline above this many N T M^2 (it would take minutes)."""


def ring_state(num_vehicles: int, radius_m: float) -> tuple[FloatArray, FloatArray]:
    """Vehicles equally spaced on a circle, flying it at 2 m/s, slightly perturbed."""
    rng = np.random.default_rng(0)
    ang = 2.0 * np.pi * np.arange(num_vehicles) / num_vehicles
    p = radius_m * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    v = 2.0 * np.stack([-np.sin(ang), np.cos(ang)], axis=1)
    return p + rng.normal(0, 0.1, p.shape), v + rng.normal(0, 0.05, v.shape)


def _percentiles(samples_s: list[float]) -> dict[str, float]:
    ms = np.array(samples_s) * 1e3
    return {
        "median_ms": float(np.median(ms)),
        "p10_ms": float(np.percentile(ms, 10)),
        "p90_ms": float(np.percentile(ms, 90)),
    }


def _time(fn: Callable[[], object], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        out.append(time.perf_counter() - started)
    return out


def bench_planner(
    agents: int,
    samples: int,
    horizon_steps: int,
    repeat: int,
    mode: Literal["exact", "swarm"] = "exact",
) -> dict[str, Any]:
    """Time the numba planner; returns timings, throughput, memory and ESS."""
    cfg = dataclasses.replace(
        holding_pattern_config(num_samples=samples),
        horizon_steps=horizon_steps,
        mode=mode,
    )
    cost = holding_pattern_params(agents)
    planner = PathIntegralPlanner(cfg, agents, cost)
    planner.warm_up()
    p, v = ring_state(agents, cost.radius_m)
    ess: list[float] = []

    def once() -> None:
        ess.append(planner.plan(p, v).ess)

    once()
    tracemalloc.start()
    once()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    times = _time(once, repeat)
    stats = _percentiles(times)
    return {
        **stats,
        "samples_steps_per_s": samples * horizon_steps / (stats["median_ms"] / 1e3),
        "buffers_mb": planner.buffer_bytes / 2**20,
        "alloc_per_plan_kb": peak / 1024,
        "ess_median": float(statistics.median(ess)),
    }


def bench_numpy(
    agents: int, samples: int, horizon_steps: int, repeat: int
) -> dict[str, Any]:
    """Time the NumPy baseline on the same problem."""
    cfg = dataclasses.replace(
        holding_pattern_config(num_samples=samples), horizon_steps=horizon_steps
    )
    cost = holding_pattern_params(agents)
    base = NumpyPathIntegral(cfg, agents, cost)
    p, v = ring_state(agents, cost.radius_m)
    base.plan(p, v)
    return _percentiles(_time(lambda: base.plan(p, v), repeat))


def bench_pytorch_mppi(
    agents: int, samples: int, horizon_steps: int, repeat: int
) -> dict[str, Any] | None:
    """Time pytorch-mppi on the CPU on the same problem, if it is installed."""
    try:
        import torch  # type: ignore[import-not-found, unused-ignore]
        from pytorch_mppi import MPPI  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        return None
    cfg = holding_pattern_config(num_samples=samples)
    cost = holding_pattern_params(agents)
    dt = cfg.dt_s
    m = agents
    iu = torch.triu_indices(m, m, offset=1)

    def dynamics(state: Any, action: Any) -> Any:
        # state (K, 4M) = positions then velocities; action (K, 2M) accelerations
        pos, vel = state[:, : 2 * m], state[:, 2 * m :]
        vel = vel + action * dt
        return torch.cat([pos + vel * dt, vel], dim=1)

    def running_cost(state: Any, action: Any) -> Any:
        pos = state[:, : 2 * m].reshape(-1, m, 2)
        vel = state[:, 2 * m :].reshape(-1, m, 2)
        speed = torch.linalg.norm(vel, dim=-1)
        dist = torch.linalg.norm(pos, dim=-1)
        r = (
            torch.exp(speed - cost.vmax_mps)
            + torch.exp(cost.vmin_mps - speed)
            + torch.exp(dist - cost.radius_m)
        ).sum(dim=1)
        if m > 1:
            d = pos[:, iu[0]] - pos[:, iu[1]]
            pair = torch.linalg.norm(d, dim=-1).clamp_min(cost.min_distance_m)
            r = r + (cost.c_hit / pair).sum(dim=1)
        return r * dt

    torch.set_num_threads(max(1, torch.get_num_threads()))
    ctrl = MPPI(
        dynamics,
        running_cost,
        4 * m,
        torch.eye(2 * m, dtype=torch.float64) * cfg.noise_variance / dt,
        num_samples=samples,
        horizon=horizon_steps,
        device="cpu",
        lambda_=cfg.temperature,
        u_min=None,
        u_max=None,
    )
    p, v = ring_state(agents, cost.radius_m)
    state = torch.tensor(np.concatenate([p.ravel(), v.ravel()]), dtype=torch.float64)
    ctrl.command(state)
    return _percentiles(_time(lambda: ctrl.command(state), repeat))


def run_case(
    agents: int,
    samples: int,
    horizon_steps: int,
    repeat: int,
    mode: Literal["exact", "swarm"],
    baselines: bool,
) -> dict[str, Any]:
    """One row of the table."""
    row: dict[str, Any] = {
        "agents": agents,
        "samples": samples,
        "horizon_steps": horizon_steps,
        "mode": mode,
        "numba": bench_planner(agents, samples, horizon_steps, repeat, mode),
    }
    work = samples * horizon_steps * agents * agents
    if baselines and work <= BASELINE_MAX_WORK:
        reps = max(3, min(repeat, int(2e8 / max(work, 1))))
        row["numpy"] = bench_numpy(agents, samples, horizon_steps, reps)
        row["numpy_over_numba"] = row["numpy"]["median_ms"] / row["numba"]["median_ms"]
        torch_row = bench_pytorch_mppi(agents, samples, horizon_steps, reps)
        if torch_row is not None:
            row["pytorch_mppi"] = torch_row
            row["pytorch_mppi_over_numba"] = (
                torch_row["median_ms"] / row["numba"]["median_ms"]
            )
    return row


def _fmt(row: dict[str, Any]) -> str:
    nb = row["numba"]
    np_ms = row.get("numpy", {}).get("median_ms", math.nan)
    pt_ms = row.get("pytorch_mppi", {}).get("median_ms", math.nan)
    return (
        f"{row['agents']:>4} {row['samples']:>7} {row['horizon_steps']:>3} "
        f"{row['mode']:>6} | {nb['median_ms']:8.2f} {nb['p10_ms']:8.2f} "
        f"{nb['p90_ms']:8.2f} {nb['samples_steps_per_s'] / 1e6:8.1f} "
        f"{nb['buffers_mb']:7.1f} {nb['ess_median']:8.1f} | {np_ms:9.2f} "
        f"{row.get('numpy_over_numba', math.nan):6.1f} | {pt_ms:9.2f} "
        f"{row.get('pytorch_mppi_over_numba', math.nan):6.1f}"
    )


HEADER = (
    "   M       N   T   mode |   median      p10      p90  Msam*st/s  buf MB"
    "      ESS |  numpy ms  ratio | torch ms  ratio"
)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``groundstation bench planner [options]``; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="groundstation bench planner", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--agents", type=int, default=10, help="M")
    parser.add_argument("--samples", type=int, default=10_000, help="N")
    parser.add_argument("--horizon-steps", type=int, default=15, help="T")
    parser.add_argument("--mode", choices=["exact", "swarm"], default="exact")
    parser.add_argument("--scenario", default="holding", choices=["holding"])
    parser.add_argument("--repeat", type=int, default=50, help="timed replans")
    parser.add_argument(
        "--table", action="store_true", help="M in 1..100 x N in 1e3..1e5"
    )
    parser.add_argument("--no-baselines", action="store_true")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    cases = (
        [(m, n) for m in TABLE_AGENTS for n in TABLE_SAMPLES]
        if args.table
        else [(args.agents, args.samples)]
    )
    print(HEADER, flush=True)
    rows = []
    for m, n in cases:
        work = n * args.horizon_steps * m * m
        repeat = max(3, min(args.repeat, int(3e9 / max(work, 1))))
        row = run_case(
            m, n, args.horizon_steps, repeat, args.mode, not args.no_baselines
        )
        rows.append(row)
        print(_fmt(row), flush=True)
    report = {
        "argv": list(argv if argv is not None else sys.argv[1:]),
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rows": rows,
    }
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
