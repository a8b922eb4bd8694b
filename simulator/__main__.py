"""Command line of the simulator: ``simulator bench``, ``compile`` and ``sitl`` (and
``python -m simulator``).

``bench`` flies N vehicles holding a position for a given simulated duration, stepping
the swarm the way a vehicle agent does (a command every control period), and reports
the real-time factor: simulated seconds per wall-clock second. The compile (or cache
load) of the kernels is done and timed before the measured run.

This is the only module of the package that writes to stdout.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from simulator.config import (
    BatteryConfig,
    SensorConfig,
    SimConfig,
    WindConfig,
    WorldConfig,
)
from simulator.dynamics import PelicanSwarm
from simulator.params import PelicanParams
from simulator.sitl.cli import add_subcommand as add_sitl_subcommand

_log = logging.getLogger("simulator")

REAL_TIME_TARGET = 20.0
"""Simulated seconds per CPU second the bench must reach with 100 vehicles at
200 Hz, every feature on; checked by ``bench`` (``make bench``), never in a test."""

_HOVER_HEIGHT_M = 10.0
_SPACING_M = 5.0
_KP_HEIGHT = 0.03
"""Height gain of the bench's hover loop [1/m] (the spec's reference ``Kpz``)."""
_KD_HEIGHT = 0.04
"""Climb-rate gain of the bench's hover loop [s/m] (the spec's ``Kdz``)."""
_KV = 0.15
"""Velocity gain of the bench's hover loop [rad s/m] (the spec's ``Kv``)."""
_KP_POS = 0.5
"""Position gain of the bench's hover loop [1/s]."""


def _hover_commands(
    swarm: PelicanSwarm,
    hover_throttle: float,
    reference_enu_m: npt.NDArray[np.float64],
    out: npt.NDArray[np.float64],
) -> None:
    """A vectorized position-hold loop on the sensed state, written into ``out``.

    The spec's reference velocity-height controller with a proportional position
    loop in front of it: target velocity ``_KP_POS (p_ref - p)``, clamped to
    ±1 m/s, then ``pt = Kv (u - u_target)``, ``rl = Kv (v_target - v)``.
    """
    vel = swarm.sensed_velocities_enu_mps()
    pos = swarm.sensed_positions_enu_m()
    yaw = swarm.sensed_yaws_enu_rad()
    target = np.clip(_KP_POS * (reference_enu_m[:, :2] - pos[:, :2]), -1.0, 1.0)
    cos_yaw = np.cos(yaw)
    sin_yaw = np.sin(yaw)
    # Body forward/right components of ENU vectors for an ENU yaw.
    forward = vel[:, 0] * cos_yaw + vel[:, 1] * sin_yaw
    right = vel[:, 0] * sin_yaw - vel[:, 1] * cos_yaw
    forward_target = target[:, 0] * cos_yaw + target[:, 1] * sin_yaw
    right_target = target[:, 0] * sin_yaw - target[:, 1] * cos_yaw
    out[:, 0] = np.clip(_KV * (forward - forward_target), -0.34, 0.34)
    out[:, 1] = np.clip(_KV * (right_target - right), -0.34, 0.34)
    out[:, 2] = np.clip(
        hover_throttle
        + _KP_HEIGHT * (reference_enu_m[:, 2] - pos[:, 2])
        - _KD_HEIGHT * vel[:, 2],
        0.0,
        1.0,
    )
    out[:, 3] = 0.0


def run_bench(
    vehicles: int,
    rate_hz: float,
    duration_s: float,
    control_rate_hz: float = 50.0,
    seed: int = 0,
    config: SimConfig | None = None,
) -> dict[str, Any]:
    """Fly ``vehicles`` hovering vehicles for ``duration_s`` and time it.

    Args:
        vehicles: number of vehicles.
        rate_hz: internal step rate [Hz].
        duration_s: simulated duration of the timed run [s].
        control_rate_hz: rate at which the hover loop sets new commands [Hz].
        seed: simulation seed.
        config: the world; ``SimConfig()`` (every realism feature on) by default.

    Returns:
        The figures, as written to the JSON file.
    """
    params = PelicanParams()
    config = config if config is not None else SimConfig()
    t0 = time.perf_counter()
    warm = PelicanSwarm(
        num_vehicles=1, params=params, rate_hz=rate_hz, seed=seed, config=config
    )
    warm.step(0.1)
    compile_s = time.perf_counter() - t0

    swarm = PelicanSwarm(
        num_vehicles=vehicles, params=params, rate_hz=rate_hz, seed=seed, config=config
    )
    side = math.ceil(math.sqrt(vehicles))
    reference = np.array(
        [
            (_SPACING_M * (i % side), _SPACING_M * (i // side), _HOVER_HEIGHT_M)
            for i in range(vehicles)
        ]
    )
    for i in range(vehicles):
        swarm.reset_vehicle(i, position_enu_m=reference[i])
    commands = np.zeros((vehicles, 4))
    control_dt_s = 1.0 / control_rate_hz
    n_ticks = max(1, round(duration_s / control_dt_s))
    hover = params.hover_throttle
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    for _ in range(n_ticks):
        _hover_commands(swarm, hover, reference, commands)
        swarm.set_commands(commands)
        swarm.step(control_dt_s)
    wall_s = time.perf_counter() - t0
    cpu_s = time.process_time() - cpu0
    sim_s = swarm.time_s
    heights = swarm.positions_enu_m()[:, 2]
    return {
        "vehicles": vehicles,
        "rate_hz": rate_hz,
        "control_rate_hz": control_rate_hz,
        "duration_s": sim_s,
        "wall_s": wall_s,
        "real_time_factor": sim_s / wall_s,
        "cpu_s": cpu_s,
        "cpu_real_time_factor": sim_s / cpu_s if cpu_s > 0.0 else math.inf,
        "steps_per_s": swarm.step_count / wall_s,
        "vehicle_steps_per_s": swarm.step_count * vehicles / wall_s,
        "compile_or_cache_load_s": compile_s,
        "target_cpu_real_time_factor": REAL_TIME_TARGET,
        "airborne": int(np.count_nonzero(~swarm.on_ground())),
        "crashed": int(np.count_nonzero(swarm.crashed())),
        "events": len(swarm.drain_events()),
        "height_mean_m": float(np.mean(heights)),
        "height_std_m": float(np.std(heights)),
        "features": {
            "process_noise": True,
            "wind": config.wind.enabled,
            "turbulence": config.wind.enabled and config.wind.turbulence,
            "sensors": config.sensors.enabled,
            "battery": config.battery.enabled,
            "collisions": config.world.collisions,
        },
    }


def _cmd_bench(args: argparse.Namespace) -> int:
    config = SimConfig(
        wind=WindConfig(enabled=not args.no_wind),
        sensors=SensorConfig(enabled=not args.no_sensors),
        battery=BatteryConfig(enabled=not args.no_battery),
        world=WorldConfig(collisions=not args.no_collisions),
    )
    result = run_bench(
        vehicles=args.vehicles,
        rate_hz=args.rate,
        duration_s=args.duration,
        control_rate_hz=args.control_rate,
        seed=args.seed,
        config=config,
    )
    features = ", ".join(
        f"{name} {'on' if on else 'off'}" for name, on in result["features"].items()
    )
    print(
        f"{result['vehicles']} vehicles at {result['rate_hz']:g} Hz for "
        f"{result['duration_s']:.2f} s simulated in {result['wall_s']:.3f} s wall: "
        f"real-time factor {result['real_time_factor']:.1f}x "
        f"({result['cpu_real_time_factor']:.1f}x per CPU second), "
        f"{result['steps_per_s']:.0f} steps/s, "
        f"{result['vehicle_steps_per_s']:.3g} vehicle-steps/s "
        f"(compile/cache load {result['compile_or_cache_load_s']:.2f} s); "
        f"{features}; {result['crashed']} crashed"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.json}")
    if (result["vehicles"], result["rate_hz"]) == (100, 200.0):
        met = result["cpu_real_time_factor"] >= REAL_TIME_TARGET
        print(
            f"target: >= {REAL_TIME_TARGET:g}x real time per CPU second with 100 "
            f"vehicles at 200 Hz: {'met' if met else 'NOT met'}"
        )
    return 0


def _cmd_compile(args: argparse.Namespace) -> int:
    """Compile (or load) the swarm kernels: one short flight per world."""
    for name, config in (("realistic", SimConfig()), ("ideal", SimConfig.ideal())):
        t0 = time.perf_counter()
        swarm = PelicanSwarm(num_vehicles=2, rate_hz=200.0, seed=0, config=config)
        swarm.step(0.05)
        print(
            f"simulator kernels ({name} world) compiled or loaded from the cache in "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    return 0


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``simulator``."""
    parser = argparse.ArgumentParser(
        prog="simulator", description="Simulated Pelican quadrotor swarm."
    )
    parser.add_argument(
        "--log-level", default="WARNING", help="logging level (default WARNING)"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    bench = sub.add_parser(
        "bench",
        help="measure the real-time factor of N hovering vehicles",
        description="Fly N vehicles holding a hover and report the real-time factor "
        "(simulated seconds per wall second).",
    )
    bench.add_argument(
        "--vehicles", type=_positive_int, default=100, help="vehicles (default 100)"
    )
    bench.add_argument(
        "--rate",
        type=_positive_float,
        default=200.0,
        help="step rate in Hz (default 200)",
    )
    bench.add_argument(
        "--duration",
        type=_positive_float,
        default=10.0,
        help="simulated seconds to time (default 10)",
    )
    bench.add_argument(
        "--control-rate",
        type=_positive_float,
        default=50.0,
        help="rate of the hover loop's commands in Hz (default 50)",
    )
    bench.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    for feature in ("wind", "sensors", "battery", "collisions"):
        bench.add_argument(
            f"--no-{feature}",
            action="store_true",
            help=f"switch {feature} off (default on)",
        )
    bench.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="write the figures here"
    )
    bench.set_defaults(func=_cmd_bench)
    compile_ = sub.add_parser(
        "compile",
        help="compile the swarm kernels into numba's cache",
        description="Compile (or check in numba's on-disk cache) the swarm's "
        "kernels, so that the first agent or SITL after an install or an edit "
        "starts at once.",
    )
    compile_.set_defaults(func=_cmd_compile)
    add_sitl_subcommand(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``simulator`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level.upper())
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
