"""``groundstation bench planner``: replan timings of the PI planner and its peers.

Times ``PathIntegralPlanner.plan`` at a given (M, N, T) on the holding pattern near
its ring, and in the same run, on the identical problem, the plain NumPy
implementation of Algorithm 1 (``baseline.py``) and, when the ``peers`` extra is
installed, the ``pytorch-mppi`` library on the CPU (``make_pytorch_mppi`` maps the
problem onto its conventions); prints a table with the ratios and writes JSON.
``groundstation bench planner`` calls ``main(argv)``.

The peers run in the same process on the same problem, so their ratios compare
implementations on one machine under one load. The measured tables, with their
CPUs, and what was tried and left are in docs/planner-tuning.md ("Speed").
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import importlib.metadata
import importlib.util
import json
import math
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from groundstation.benchmarks.baseline import NumpyPathIntegral
from groundstation.benchmarks.machine import cpu_model
from groundstation.planner import kernels
from groundstation.planner.costs import HoldingPatternParams
from groundstation.planner.mppi import PathIntegralPlanner, PlannerConfig
from groundstation.scenarios.holding import (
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


TORCH_MAX_WORK = 3e8
"""Skip pytorch-mppi above this many N T M^2: its (N, M(M-1)/2) pair temporaries reach
gigabytes and a replan takes seconds (M = 100, N = 10^4 is 1.5e9)."""

Tensor = Any
"""torch.Tensor where torch is installed (the ``peers`` extra); Any keeps the module
importable and type-checked without it."""


@dataclass(frozen=True)
class TorchOptions:
    """How ``bench_pytorch_mppi`` runs the library."""

    dtype: Literal["float32", "float64"] = "float32"
    """Tensor dtype (float32: about twice as fast as float64 on the CPU, and the
    precision of the numba kernels)."""
    threads: tuple[int, ...] | None = None
    """torch.set_num_threads values to time it with, the fastest reported; None: one
    thread and numba's thread count. On a loaded 2-core machine one thread was twice
    as fast as two (each of the ~600 small ops of a command is an OpenMP parallel
    region, and its second thread has to wait for a core)."""
    compile: bool = False
    """Use ``MPPI.compile()`` (torch.compile of the dynamics and the running cost)."""
    max_work: float = TORCH_MAX_WORK
    """Skip cases above this many N T M^2."""


def peers_installed() -> bool:
    """True if torch and pytorch-mppi (the ``peers`` extra) can be imported."""
    return all(importlib.util.find_spec(name) for name in ("torch", "pytorch_mppi"))


def torch_holding_problem(
    num_vehicles: int, cost: HoldingPatternParams, dt_s: float
) -> tuple[Callable[[Tensor, Tensor], Tensor], Callable[[Tensor, Tensor], Tensor]]:
    """The planner's model and r_HP as batched torch functions for pytorch-mppi.

    State (K, 4M): x_1..x_M, y_1..y_M, vx_1..vx_M, vy_1..vy_M [m, m/s]; action
    (K, 2M): ax_1..ax_M, ay_1..ay_M [m/s^2], the sampled control u + eps.

    dynamics: semi-implicit Euler as in the kernels, v' = v + a dt, p' = p + v' dt
    (with a = u + eps, eps ~ N(0, sigma^2 / dt), the velocity increment eps dt is
    the kernels' dxi ~ N(0, sigma^2 dt)).
    running_cost: r_HP(x') dt of the state after the step, the kernels' per-step
    term; the pair term over the M(M-1)/2 pairs i < j by index (triu), as
    c_hit / sqrt(max(|p_i - p_j|^2, d_min^2)), the kernels' form. Everything is
    batched over the K samples: no Python loop over samples, vehicles or pairs.
    """
    import torch  # type: ignore[import-not-found, unused-ignore]

    m = num_vehicles
    iu = torch.triu_indices(m, m, offset=1)
    first, second = iu[0].contiguous(), iu[1].contiguous()
    vmin, vmax, radius = cost.vmin_mps, cost.vmax_mps, cost.radius_m
    c_hit, dmin2 = cost.c_hit, cost.min_distance_m**2
    x0 = cost.ring_exp_up_to_m

    def ring(dist: Tensor) -> Tensor:  # HoldingPatternParams.ring_cost
        if not cost.two_sided:
            return torch.exp(dist - radius)
        off = torch.abs(dist - radius)
        return torch.exp(torch.clamp_max(off, x0)) * (1.0 + torch.relu(off - x0))

    def dynamics(state: Tensor, action: Tensor) -> Tensor:
        vel = torch.add(state[:, 2 * m :], action, alpha=dt_s)
        return torch.cat((torch.add(state[:, : 2 * m], vel, alpha=dt_s), vel), dim=1)

    def running_cost(state: Tensor, action: Tensor) -> Tensor:
        x, y = state[:, :m], state[:, m : 2 * m]
        speed = torch.hypot(state[:, 2 * m : 3 * m], state[:, 3 * m :])
        r = (
            torch.exp(speed - vmax) + torch.exp(vmin - speed) + ring(torch.hypot(x, y))
        ).sum(dim=1)
        if m > 1:
            dx = x.index_select(1, first) - x.index_select(1, second)
            dy = y.index_select(1, first) - y.index_select(1, second)
            d2 = torch.clamp_min(dx * dx + dy * dy, dmin2)
            r = r + c_hit * torch.rsqrt(d2).sum(dim=1)
        return r * dt_s

    return dynamics, running_cost


def torch_state(positions_m: FloatArray, velocities_mps: FloatArray) -> FloatArray:
    """(M, 2) positions and velocities -> the (4M,) state of torch_holding_problem."""
    return np.concatenate([positions_m.T.ravel(), velocities_mps.T.ravel()])


def torch_controls(u: FloatArray) -> FloatArray:
    """(T, M, 2) controls -> pytorch-mppi's (T, 2M) layout (ax_1..ax_M, ay_1..ay_M)."""
    return np.ascontiguousarray(u.transpose(0, 2, 1).reshape(u.shape[0], -1))


def make_pytorch_mppi(
    config: PlannerConfig,
    num_vehicles: int,
    cost: HoldingPatternParams,
    positions_m: FloatArray,
    dtype: Literal["float32", "float64"] = "float32",
) -> Any:
    """A pytorch-mppi ``MPPI`` controller on the planner's exact-mode problem.

    The mapping onto the library's conventions (pytorch-mppi samples actions
    u + eps with eps ~ N(0, Sigma) and pays lambda u' Sigma^-1 eps per step):

    - Sigma = (sigma^2 / dt) I over the 2M control dimensions, so that eps dt, the
      velocity increment, is the kernels' dxi ~ N(0, sigma^2 dt);
    - lambda_ = temperature; the library's weights exp(-(S - min S) / lambda) / sum
      and its update U + sum_k w_k eps_k are the planner's u + (1/dt) sum w dxi;
    - its action cost is replaced by the planner's: lambda Sigma^-1 = R dt with
      R = lambda / sigma^2, so gamma u'R dxi = gamma lambda u' Sigma^-1 eps (the
      library's term, weighted by gamma: 0 at the holding pattern's gamma = 0) plus
      the control cost 1/2 u'R u dt (the same for every sample);
    - no bounds, horizon T, N samples, U_init the planner's swirl prior, the tail
      filled with zeros (shift_fill "zero": the library rolls U by one step, the
      planner by replan_period / dt steps, one for the holding pattern).

    The library shifts U at the start of ``command``, the planner after ``plan``:
    call the first ``command`` with ``shift_nominal_trajectory=False`` for the
    planner's sequence of importance controls.
    """
    import torch  # type: ignore[import-not-found, unused-ignore]

    library_mppi: Any = importlib.import_module("pytorch_mppi").MPPI

    if config.mode != "exact" or config.shift_fill != "zero":
        raise ValueError("pytorch-mppi runs only exact mode with shift_fill 'zero'")
    if config.shift_steps != 1.0 or config.latency_s != 0.0:
        raise ValueError("pytorch-mppi shifts by one step and predicts no latency")
    m, dt = num_vehicles, config.dt_s
    tdtype = getattr(torch, dtype)
    gain = config.temperature * dt / config.noise_variance  # lambda Sigma^-1 = R dt
    gamma = config.gamma

    class SameProblemMPPI(library_mppi):  # type: ignore[misc]
        """MPPI with the planner's action cost (see make_pytorch_mppi).

        ``_setup_action_cost_fn`` is a private hook of pytorch-mppi 0.9.1 (the
        version the ``peers`` extra pins); the constructor offers no way to change
        the action cost. ``test_bench_peers`` checks the resulting path costs.
        """

        def _setup_action_cost_fn(self) -> None:
            def action_cost(noise: Tensor) -> Tensor:
                # the library adds sum(U * action_cost) over steps and controls
                if gamma == 0.0:
                    return (0.5 * gain) * self.U[None]
                return gain * (gamma * noise + 0.5 * self.U)

            self._compute_action_cost = action_cost

    u0 = np.zeros((config.horizon_steps, m, 2))
    kernels.swirl_control(positions_m, config.initial_swirl_mps2, u0)
    dynamics, running_cost = torch_holding_problem(m, cost, dt)
    return SameProblemMPPI(
        dynamics,
        running_cost,
        4 * m,
        torch.eye(2 * m, dtype=tdtype) * (config.noise_variance / dt),
        num_samples=config.num_samples,
        horizon=config.horizon_steps,
        device="cpu",
        lambda_=config.temperature,
        u_min=None,
        u_max=None,
        U_init=torch.tensor(torch_controls(u0), dtype=tdtype),
    )


def bench_pytorch_mppi(
    agents: int,
    samples: int,
    horizon_steps: int,
    repeat: int,
    options: TorchOptions = TorchOptions(),
) -> dict[str, Any] | None:
    """Time pytorch-mppi's ``command`` on the CPU on the same problem, if installed.

    For each thread count of ``options``: a new controller, two untimed commands
    (the first one compiles with ``options.compile``), then ``repeat`` timed ones
    from the same ring state, each including the conversion to the planner's
    velocity command v + u*_0 lead. Returns the fastest thread count's timings,
    with every count's under ``"runs"``; None if the ``peers`` extra is missing.
    """
    if not peers_installed():
        return None
    import torch  # type: ignore[import-not-found, unused-ignore]

    cfg = dataclasses.replace(
        holding_pattern_config(num_samples=samples), horizon_steps=horizon_steps
    )
    cost = holding_pattern_params(agents)
    p, v = ring_state(agents, cost.radius_m)
    lead = cfg.command_lead_s or cfg.replan_period_s
    tdtype = getattr(torch, options.dtype)
    counts = options.threads or tuple(sorted({1, kernels.scratch_slots()}))
    previous_threads = torch.get_num_threads()
    runs: list[dict[str, Any]] = []
    try:
        for threads in counts:
            torch.set_num_threads(threads)
            with torch.no_grad():
                ctrl = make_pytorch_mppi(cfg, agents, cost, p, options.dtype)
                if options.compile:
                    ctrl.compile()
                state = torch.tensor(torch_state(p, v), dtype=tdtype)

                def once(ctrl: Any = ctrl, state: Any = state) -> FloatArray:
                    u0 = ctrl.command(state)
                    u0_np = np.asarray(u0.numpy(), dtype=np.float64)
                    return v + u0_np.reshape(2, agents).T * lead

                started = time.perf_counter()
                ctrl.command(state, shift_nominal_trajectory=False)
                first_s = time.perf_counter() - started
                command = once()
                times = _time(once, repeat)
            runs.append(
                {
                    **_percentiles(times),
                    "threads": threads,
                    "first_call_s": first_s,
                    "finite": bool(np.isfinite(command).all()),
                }
            )
    finally:
        torch.set_num_threads(previous_threads)
    best = min(runs, key=lambda r: float(r["median_ms"]))
    return {
        **best,
        "repeat": repeat,
        "dtype": options.dtype,
        "compiled": options.compile,
        "runs": runs,
    }


def run_case(
    agents: int,
    samples: int,
    horizon_steps: int,
    repeat: int,
    mode: Literal["exact", "swarm"],
    baselines: bool,
    torch_options: TorchOptions | None = None,
) -> dict[str, Any]:
    """One row of the table; ``torch_options`` None leaves pytorch-mppi out."""
    row: dict[str, Any] = {
        "agents": agents,
        "samples": samples,
        "horizon_steps": horizon_steps,
        "mode": mode,
        "numba": {
            **bench_planner(agents, samples, horizon_steps, repeat, mode),
            "repeat": repeat,
        },
    }
    numba_ms = row["numba"]["median_ms"]
    work = samples * horizon_steps * agents * agents
    row["work"] = work
    if baselines and work > BASELINE_MAX_WORK:
        row["numpy_skipped"] = f"N T M^2 above {BASELINE_MAX_WORK:.0e}"
    elif baselines:
        reps = max(3, min(repeat, int(2e8 / max(work, 1))))
        row["numpy"] = {
            **bench_numpy(agents, samples, horizon_steps, reps),
            "repeat": reps,
        }
        row["numpy_over_numba"] = row["numpy"]["median_ms"] / numba_ms
    if torch_options is None:
        return row
    if mode != "exact":
        row["pytorch_mppi_skipped"] = "exact mode only (one weight per joint sample)"
    elif work > torch_options.max_work:
        row["pytorch_mppi_skipped"] = f"N T M^2 above {torch_options.max_work:.0e}"
    else:
        torch_row = bench_pytorch_mppi(
            agents, samples, horizon_steps, repeat, torch_options
        )
        if torch_row is None:
            row["pytorch_mppi_skipped"] = (
                "not installed (make bench installs torch==2.13.0, pytorch-mppi==0.9.1)"
            )
        else:
            row["pytorch_mppi"] = torch_row
            row["pytorch_mppi_over_numba"] = torch_row["median_ms"] / numba_ms
    return row


def _fmt(row: dict[str, Any]) -> str:
    nb = row["numba"]
    np_ms = row.get("numpy", {}).get("median_ms", math.nan)
    pt_ms = row.get("pytorch_mppi", {}).get("median_ms", math.nan)
    note = " *" if "numpy_skipped" in row or "pytorch_mppi_skipped" in row else ""
    return (
        f"{row['agents']:>4} {row['samples']:>7} {row['horizon_steps']:>3} "
        f"{row['mode']:>6} | {nb['median_ms']:8.2f} {nb['p10_ms']:8.2f} "
        f"{nb['p90_ms']:8.2f} {nb['samples_steps_per_s'] / 1e6:9.1f} "
        f"{nb['buffers_mb']:7.1f} {nb['ess_median']:8.1f} | {np_ms:9.2f} "
        f"{row.get('numpy_over_numba', math.nan):6.1f} | {pt_ms:9.2f} "
        f"{row.get('pytorch_mppi_over_numba', math.nan):6.1f}{note}"
    )


HEADER = (
    "   M       N   T   mode |   median      p10      p90 Msam*st/s  buf MB"
    "      ESS |  numpy ms  ratio |  torch ms  ratio"
)


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def environment() -> dict[str, Any]:
    """Versions, thread counts and CPU (for the JSON); imports no torch."""
    torch = sys.modules.get("torch")
    torch_threads = int(torch.get_num_threads()) if torch is not None else None
    return {
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "versions": {
            name: _version(name) for name in ("numpy", "numba", "torch", "pytorch-mppi")
        },
        "threads": {
            "numba": kernels.scratch_slots(),
            "torch_default": torch_threads,
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        },
    }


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
    parser.add_argument(
        "--no-baselines", action="store_true", help="leave NumPy and pytorch-mppi out"
    )
    parser.add_argument(
        "--no-peers", action="store_true", help="leave pytorch-mppi out"
    )
    parser.add_argument(
        "--torch-dtype", choices=["float32", "float64"], default="float32"
    )
    parser.add_argument(
        "--torch-threads",
        default=None,
        help="comma-separated torch thread counts to time pytorch-mppi with, the "
        "fastest reported (default: 1 and numba's count)",
    )
    parser.add_argument(
        "--torch-compile",
        action="store_true",
        help="torch.compile pytorch-mppi's dynamics and cost (MPPI.compile())",
    )
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    torch_options = (
        None
        if args.no_baselines or args.no_peers
        else TorchOptions(
            dtype=args.torch_dtype,
            threads=(
                tuple(int(t) for t in args.torch_threads.split(","))
                if args.torch_threads
                else None
            ),
            compile=args.torch_compile,
        )
    )
    cases = (
        [(m, n) for m in TABLE_AGENTS for n in TABLE_SAMPLES]
        if args.table
        else [(args.agents, args.samples)]
    )
    load_start = list(os.getloadavg())
    print(HEADER, flush=True)
    rows = []
    for m, n in cases:
        work = n * args.horizon_steps * m * m
        # the table caps the repeats of its big cases (exact mode: N T M^2 work);
        # a single case runs the repeats asked for
        capped = max(3, min(args.repeat, int(3e9 / max(work, 1))))
        repeat = capped if args.table else args.repeat
        row = run_case(
            m,
            n,
            args.horizon_steps,
            repeat,
            args.mode,
            not args.no_baselines,
            torch_options,
        )
        rows.append(row)
        print(_fmt(row), flush=True)
    for key, name in (("numpy_skipped", "NumPy"), ("pytorch_mppi_skipped", "torch")):
        for reason in sorted({r[key] for r in rows if key in r}):
            print(f"* {name} not run (nan): {reason}")
    env = environment()
    ran = [r["pytorch_mppi"] for r in rows if "pytorch_mppi" in r]
    if ran:
        threads = sorted({run["threads"] for r in ran for run in r["runs"]})
        print(
            f"torch: pytorch-mppi {env['versions']['pytorch-mppi']} on torch "
            f"{env['versions']['torch']}, {ran[0]['dtype']}, "
            f"{'compiled' if ran[0]['compiled'] else 'eager'}, the fastest of "
            f"{', '.join(map(str, threads))} threads (JSON: each)"
        )
    report = {
        "argv": list(argv if argv is not None else sys.argv[1:]),
        "machine": platform.processor() or platform.machine(),
        **env,
        "load_average_start": load_start,
        "load_average_end": list(os.getloadavg()),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "torch_options": (
            dataclasses.asdict(torch_options) if torch_options is not None else None
        ),
        "rows": rows,
    }
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
