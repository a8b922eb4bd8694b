"""``groundstation bench soak``: the whole system for a long time, watched.

The demo's processes (a router, the ground station with its API, the simulated
agents as one swarm process) fly the holding pattern for ``--duration`` seconds.
The router is a child process of its own (``groundstation router --listen``, the
command a deployment runs), so that its memory is sampled apart from the ground
station's (which runs in the bench's own process, its API included). Every
``--sample`` seconds the bench records the planner loop's deadline misses
and replan time and every process's resident memory (``/proc/PID/status``), and
throughout it measures the **state-to-setpoint latency over Zenoh**: a probe
session sees each agent's state (stamped by the agent) and each setpoint for that
vehicle; a setpoint's latency is its arrival time minus the stamp of the newest
state of its vehicle that had arrived before the planner's tick began (setpoint
stamp minus that replan's time), so it holds the state's transport, its wait for
the tick, the replan and the setpoint's transport. One host: one clock.

At the end: a table of the samples, the memory growth per process (last third's
mean against the first third's, after a warm-up minute when the run is long
enough), the latency p50 / p99, and everything as JSON (``--json``).

    groundstation bench soak --vehicles 30 --duration 1800 --json soak.json
"""

import argparse
import bisect
import contextlib
import json
import os
import secrets
import signal
import sys
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.benchmarks.machine import cpu_model
from groundstation.bus import GroundstationBus
from groundstation.processes import Child, spawn, stop_all
from groundstation.protocol import Setpoint, VehicleState
from groundstation.protocol.transport import ZenohEndpoints


def rss_mb(pid: int) -> float | None:
    """Resident memory of ``pid`` [MB], None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError, ValueError):
        return None
    return None


@dataclass
class LatencyProbe:
    """States and setpoints as seen by a third session, paired per vehicle."""

    states: dict[str, list[tuple[float, float]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    """vehicle → [(arrival wall time, agent stamp)], in arrival order."""
    latencies_s: list[float] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_state(self, key: str, state: VehicleState) -> None:
        with self.lock:
            self.states[state.vehicle_id].append((time.time(), state.stamp_s))

    def on_setpoint(self, setpoint: Setpoint, replan_s: float) -> None:
        arrived_s = time.time()
        tick_s = setpoint.stamp_s - replan_s
        with self.lock:
            seen = self.states.get(setpoint.vehicle_id)
            if not seen:
                return
            arrivals = [a for a, _ in seen]
            i = bisect.bisect_right(arrivals, tick_s) - 1
            if i < 0:
                return
            self.latencies_s.append(arrived_s - seen[i][1])
            del seen[: max(0, i - 200)]  # keep memory flat on long runs


def start_router(locator: str, log_dir: Path, timeout_s: float = 30.0) -> Child:
    """``groundstation router --listen LOCATOR`` as a child process, once it says
    it listens.

    Raises:
        RuntimeError: it exited, or did not listen within ``timeout_s``.
    """
    argv = [sys.executable, "-m", "groundstation", "router", "--listen", locator]
    router = spawn("router", argv, log_dir)
    deadline = time.monotonic() + timeout_s
    while "listening on" not in router.log_path.read_text(errors="replace"):
        if not router.alive or time.monotonic() > deadline:
            stop_all([router])
            log = router.log_path.read_text(errors="replace")
            raise RuntimeError(f"the router did not start listening:\n{log}")
        time.sleep(0.1)
    return router


def probe_main(locator: str, out: Path) -> int:
    """The latency probe, in a process of its own (so that its decoding of every
    state and setpoint takes nothing from the ground station's): until SIGTERM,
    then the latencies [s] as a JSON list in ``out``."""
    from groundstation.protocol import PlannerStats
    from groundstation.protocol.codec import DecodeError, decode

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    probe = LatencyProbe()
    bus = GroundstationBus(ZenohEndpoints(mode="peer", connect=(locator,)))
    bus.add_state_listener(probe.on_state)
    replan_s = [0.0]

    def on_stats(sample: Any) -> None:
        with contextlib.suppress(DecodeError):
            replan_s[0] = (
                decode(sample.payload.to_bytes(), PlannerStats).replan_ms / 1e3
            )

    def on_setpoint(sample: Any) -> None:
        with contextlib.suppress(DecodeError):
            probe.on_setpoint(decode(sample.payload.to_bytes(), Setpoint), replan_s[0])

    bus.subscribe(bus.keys.planner_stats, on_stats)
    bus.subscribe(bus.keys.all_setpoints, on_setpoint)
    try:
        stop.wait()
    finally:
        bus.close()
        with probe.lock:
            out.write_text(json.dumps(probe.latencies_s))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="groundstation bench soak",
        description="Fly the whole system for a long time; sample deadline misses, "
        "replan time, every process's memory and the state-to-setpoint latency.",
    )
    parser.add_argument("--vehicles", type=int, default=30)
    parser.add_argument("--duration", type=float, default=1800.0, help="seconds")
    parser.add_argument("--sample", type=float, default=10.0, help="seconds")
    parser.add_argument("--mode", choices=["exact", "swarm"], default=None)
    parser.add_argument(
        "--shards",
        type=int,
        default=0,
        help="plan in this many planner-shard processes (0: in the ground station)",
    )
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--router-port", type=int, default=7457)
    parser.add_argument("--api-port", type=int, default=8010)
    parser.add_argument("--probe", metavar="LOCATOR", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.probe is not None:
        return probe_main(args.probe, args.json)
    if args.vehicles < 1 or args.duration <= 0 or args.sample <= 0 or args.shards < 0:
        print(
            "soak: --vehicles >= 1, --shards >= 0, --duration and --sample > 0",
            file=sys.stderr,
        )
        return 2
    result = soak(
        args.vehicles,
        args.duration,
        args.sample,
        args.mode or ("swarm" if args.vehicles > 30 else "exact"),
        args.router_port,
        args.api_port,
        args.shards,
    )
    _print(result)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
        print(f"written to {args.json}")
    return 0 if result["completed"] else 1


def soak(
    vehicles: int,
    duration_s: float,
    sample_s: float,
    mode: str,
    router_port: int,
    api_port: int,
    shards: int = 0,
) -> dict[str, Any]:
    from groundstation.api.app import create_app
    from groundstation.demo import DemoOptions, _ApiServer, agent_commands
    from groundstation.protocol import MissionPhase
    from groundstation.settings import GroundstationSettings

    log_dir = Path(tempfile.mkdtemp(prefix="pi-swarm-soak-"))
    locator = f"tcp/127.0.0.1:{router_port}"
    opts = DemoOptions(
        vehicles=vehicles,
        router_port=router_port,
        api_port=api_port,
        swarm_process=True,
        headless=True,
        planner_mode=mode,  # type: ignore[arg-type]
    )
    router = start_router(locator, log_dir)
    children: list[Child] = []
    api: Any = None
    app: Any = None
    samples: list[dict[str, Any]] = []
    samples_used: Any = []
    completed = False
    try:
        for name, argv in agent_commands(opts, locator):
            children.append(spawn(name, argv, log_dir))
        for k in range(shards):
            argv = [sys.executable, "-m", "groundstation", "planner-shard"]
            argv += ["--shard", f"s{k}", "--connect", locator]
            children.append(spawn(f"shard-s{k}", argv, log_dir))
        settings = GroundstationSettings(
            mode="peer",
            connect=[locator],
            api_port=api_port,
            api_token=secrets.token_urlsafe(16),
            planner_mode=mode,  # type: ignore[arg-type]
            record_missions=False,
            planner_shards=shards > 0,
        )
        app = create_app(settings)
        api = _ApiServer(app, "127.0.0.1", api_port)
        api.start(timeout_s=300.0)
        service = app.state.service
        probe_out = log_dir / "latency.json"
        children.append(
            spawn(
                "probe",
                [
                    sys.executable,
                    "-m",
                    "groundstation.benchmarks.soak",
                    "--probe",
                    locator,
                    "--json",
                    str(probe_out),
                ],
                log_dir,
            )
        )
        deadline = time.monotonic() + 120.0
        while len(service.bus.alive_vehicles()) < vehicles or (
            len(service.planner_shards() or []) < shards
        ):
            if time.monotonic() > deadline:
                raise RuntimeError("the agents or the planner shards did not come up")
            time.sleep(0.2)
        time.sleep(1.0)
        service.control.start("holding", {}, None, time.monotonic())
        while (m := service.control.current()) is None or m.phase != (
            MissionPhase.RUNNING
        ):
            if m is None or time.monotonic() > deadline + 120.0:
                raise RuntimeError("the mission did not start running")
            time.sleep(0.2)
        pids = {"groundstation": os.getpid(), "router": router.process.pid} | {
            c.name: c.process.pid for c in children if c.name != "probe"
        }
        started = time.monotonic()
        at_start = service.loop.stats()
        next_sample = started + sample_s

        def take_sample() -> None:
            stats = service.loop.stats()
            samples.append(
                {
                    "t_s": round(time.monotonic() - started, 1),
                    "ticks": stats.ticks - at_start.ticks,
                    "deadline_misses": stats.deadline_misses - at_start.deadline_misses,
                    "replan_ms_p50": stats.replan_ms_p50,
                    "replan_ms_p99": stats.replan_ms_p99,
                    "rss_mb": {n: rss_mb(p) for n, p in pids.items()},
                    "phase": str(service.control.current().phase)
                    if service.control.current()
                    else "ended",
                }
            )

        while time.monotonic() - started < duration_s:
            if time.monotonic() >= next_sample:
                next_sample += sample_s
                take_sample()
                if service.control.current() is None:
                    break
            time.sleep(0.02)
        # the run's end as its last sample: the totals cover the whole duration
        if service.control.current() is not None and (
            not samples or samples[-1]["t_s"] < duration_s - 0.5
        ):
            take_sample()
        completed = (
            service.control.current() is not None
            and service.control.current().phase == MissionPhase.RUNNING
        )
        # the N of the soak's own ticks: the recorder's last ones
        ticks = samples[-1]["ticks"] if samples else 0
        samples_used = service.control.recorder.snapshot().replan_samples[-ticks:]
        probe = next(c for c in children if c.name == "probe")
        probe.process.terminate()  # it writes its latencies and exits
        probe.process.wait(timeout=30.0)
        latencies = np.array(json.loads(probe_out.read_text())) * 1e3
    finally:
        if api is not None:
            _land(app.state.service)
            api.stop()
        stop_all(children)
        stop_all([router])  # last: the others leave cleanly through it
    result = _summary(vehicles, duration_s, mode, samples, latencies, completed)
    result["shards"] = shards
    result["num_samples_median"] = (
        float(np.median(samples_used)) if len(samples_used) else None
    )
    return result


def _land(service: Any, timeout_s: float = 40.0) -> None:
    """Land the swarm while its agents still run (then nothing waits for them)."""
    if service is None or service.control.current() is None:
        return
    try:
        service.control.stop(time.monotonic(), "soak finished")
    except Exception:  # ended meanwhile
        return
    deadline = time.monotonic() + timeout_s
    while service.control.current() is not None and time.monotonic() < deadline:
        time.sleep(0.2)


def _summary(
    vehicles: int,
    duration_s: float,
    mode: str,
    samples: list[dict[str, Any]],
    latencies_ms: Any,
    completed: bool,
) -> dict[str, Any]:
    growth: dict[str, float | None] = {}
    long_run = [s for s in samples if s["t_s"] >= 60.0]
    series = long_run if len(long_run) >= 6 else samples
    third = max(1, len(series) // 3)
    for name in series[0]["rss_mb"] if series else []:
        first = [s["rss_mb"][name] for s in series[:third] if s["rss_mb"][name]]
        last = [s["rss_mb"][name] for s in series[-third:] if s["rss_mb"][name]]
        growth[name] = float(np.mean(last) - np.mean(first)) if first and last else None
    final: dict[str, Any] = samples[-1] if samples else {}
    return {
        "vehicles": vehicles,
        "duration_s": duration_s,
        "planner_mode": mode,
        "completed": completed,
        "cpu": cpu_model(),
        "deadline_misses": final.get("deadline_misses"),
        "ticks": final.get("ticks"),
        "latency_ms_p50": float(np.percentile(latencies_ms, 50))
        if len(latencies_ms)
        else None,
        "latency_ms_p99": float(np.percentile(latencies_ms, 99))
        if len(latencies_ms)
        else None,
        "latency_count": len(latencies_ms),
        "rss_growth_mb": growth,
        "samples": samples,
    }


def _print(result: dict[str, Any]) -> None:
    print(
        f"soak: {result['vehicles']} vehicles, {result['planner_mode']} mode, "
        f"{result.get('shards') or 'no'} planner shards, "
        f"{result['duration_s']:.0f} s on {result['cpu']}; median N "
        f"{result.get('num_samples_median')}"
    )
    print(
        f"{'t [s]':>7} {'ticks':>7} {'misses':>7} {'p50 ms':>7} {'p99 ms':>7}  RSS MB"
    )
    for s in result["samples"]:
        rss = " ".join(f"{n}={v:.0f}" for n, v in s["rss_mb"].items() if v is not None)
        print(
            f"{s['t_s']:7.1f} {s['ticks']:7d} {s['deadline_misses']:7d} "
            f"{s['replan_ms_p50']:7.2f} {s['replan_ms_p99']:7.2f}  {rss}"
        )
    print(
        f"state-to-setpoint latency: p50 {result['latency_ms_p50']} ms, "
        f"p99 {result['latency_ms_p99']} ms over {result['latency_count']} setpoints"
    )
    print(
        "memory growth (last third - first third) [MB]: "
        + ", ".join(
            f"{n} {g:+.1f}" for n, g in result["rss_growth_mb"].items() if g is not None
        )
    )
    print("completed" if result["completed"] else "the mission did not last the run")


if __name__ == "__main__":
    sys.exit(main())
