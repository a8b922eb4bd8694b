"""The soak bench's pairing of states and setpoints, and its memory-growth figure."""

import os
import time

import numpy as np
import pytest

from groundstation.benchmarks.soak import LatencyProbe, _summary, rss_mb
from groundstation.protocol import FlightMode, Setpoint, VehicleState


def state(stamp_s: float) -> VehicleState:
    return VehicleState(
        seq=1,
        stamp_s=stamp_s,
        vehicle_id="uav-01",
        position_m=(0.0, 0.0, 5.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=True,
        mode=FlightMode.TRACKING,
    )


def test_a_setpoint_is_paired_with_the_newest_state_before_its_tick(monkeypatch):
    probe = LatencyProbe()
    now = [1000.0]
    monkeypatch.setattr(time, "time", lambda: now[0])
    for arrival, stamp in [(1000.00, 999.99), (1000.02, 1000.01), (1000.06, 1000.05)]:
        now[0] = arrival
        probe.on_state("k", state(stamp))
    # the tick began at 1000.04 (setpoint stamped at 1000.05 after a 10 ms replan)
    now[0] = 1000.07
    probe.on_setpoint(
        Setpoint(
            seq=1,
            stamp_s=1000.05,
            vehicle_id="uav-01",
            mission_id="m",
            velocity_mps=(0.0, 0.0),
            height_m=5.0,
            ttl_s=0.5,
        ),
        replan_s=0.01,
    )
    assert probe.latencies_s == [pytest.approx(0.06)]


def test_memory_growth_compares_the_last_third_with_the_first():
    samples = [
        {"t_s": 10.0 * i, "ticks": i, "deadline_misses": 0, "rss_mb": {"gs": 100 + i}}
        for i in range(1, 13)
    ]
    out = _summary(3, 120.0, "exact", samples, np.array([10.0, 20.0, 30.0]), True)
    # the first minute is warm-up: 60..120 s, thirds of 7 samples: 106.5 -> 111.5
    assert out["rss_growth_mb"]["gs"] == pytest.approx(5.0)
    assert out["latency_ms_p50"] == 20.0
    assert rss_mb(1) is None or rss_mb(1) > 0


def test_the_router_is_a_child_of_its_own_started_by_its_command(monkeypatch, tmp_path):
    """``groundstation router --listen`` in its own process (its RSS apart from
    the ground station's), returned once its log says it listens."""
    import sys

    from groundstation.benchmarks import soak
    from groundstation.processes import spawn, stop_all

    argvs = []

    def fake_spawn(name, argv, log_dir):
        argvs.append((name, argv))
        script = "import time; time.sleep(0.3); print('zenoh router listening on x', "
        script += "flush=True); time.sleep(30)"
        return spawn(name, [sys.executable, "-c", script], log_dir)

    monkeypatch.setattr(soak, "spawn", fake_spawn)
    router = soak.start_router("tcp/127.0.0.1:7999", tmp_path)
    try:
        assert router.alive
        assert router.name == "router"
        assert router.process.pid != os.getpid()
        assert rss_mb(router.process.pid) is not None
    finally:
        stop_all([router])
    assert argvs == [
        (
            "router",
            [
                sys.executable,
                "-m",
                "groundstation",
                "router",
                "--listen",
                "tcp/127.0.0.1:7999",
            ],
        )
    ]


def test_a_router_that_exits_before_listening_fails_the_soak(monkeypatch, tmp_path):
    import sys

    from groundstation.benchmarks import soak
    from groundstation.processes import spawn

    def fake_spawn(name, argv, log_dir):
        return spawn(name, [sys.executable, "-c", "print('address in use')"], log_dir)

    monkeypatch.setattr(soak, "spawn", fake_spawn)
    with pytest.raises(RuntimeError, match="address in use"):
        soak.start_router("tcp/127.0.0.1:7999", tmp_path, timeout_s=20.0)
