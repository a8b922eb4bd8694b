"""``groundstation demo --backend sitl``: the ring over MAVLink, and the SITL it runs.

The SITL is our imitation of ArduCopter (``simulator sitl``), so nothing here is
optional: a SITL or an agent that cannot start fails the test.
"""

import json
from functools import cache

import pytest

from groundstation.demo import DemoOptions, _sitl_command
from groundstation.demo_sitl import wait_for_sitl
from groundstation.processes import spawn, stop_all
from tests.conftest import free_port

pytestmark = [pytest.mark.integration]


@cache
@pytest.mark.timeout(120)
def test_the_demo_starts_the_sitl_and_reads_its_ports(tmp_path) -> None:
    base = free_port()
    opts = DemoOptions(vehicles=2, backend="sitl", sitl_base_port=base)
    sitl = spawn("sitl", _sitl_command(opts), tmp_path)
    try:
        endpoints = wait_for_sitl(sitl, 2, timeout_s=60.0)
    finally:
        stop_all([sitl])
    assert [(e.system_id, e.url) for e in endpoints] == [
        (1, f"tcp:127.0.0.1:{base}"),
        (2, f"tcp:127.0.0.1:{base + 10}"),
    ]


@pytest.mark.slow
@pytest.mark.timeout(420)
@pytest.mark.parametrize("control", ["attitude", "velocity"])
def test_the_sitl_demo_forms_the_ring(processes, tmp_path, control) -> None:
    report = tmp_path / "r.json"
    demo = processes.start(
        "demo",
        "-m",
        "groundstation",
        "demo",
        "--backend",
        "sitl",
        "--mavlink-control",
        control,
        "--vehicles",
        "3",
        "--scenario",
        "holding",
        "--duration",
        "60",
        "--headless",
        "--report",
        str(report),
        "--router-port",
        str(free_port()),
        "--api-port",
        str(free_port()),
        "--web-port",
        str(free_port()),
        "--sitl-base-port",
        str(free_port()),
        "--log-dir",
        str(tmp_path / "logs"),
        "--recordings-dir",
        str(tmp_path / "missions"),
    )
    code = demo.wait(400)
    assert code == 0, processes.log("demo")
    r = json.loads(report.read_text())
    assert r["backend"] == "sitl"
    assert r["num_vehicles"] == 3
    # The simulated demo's thresholds (tests/unit/benchmarks/test_virtual_flight.py),
    # the same as real ArduCopter's (test_gs_demo_arducopter.py), on both
    # interfaces; three vehicles fly inside the 7 m ring (6.1-6.6 m measured).
    print(
        f"imitation {control}: radius {r['radius_mean_m']:.2f} ± "
        f"{r['radius_std_m']:.2f} m, gap CV {r['angular_gap_cv']:.3f}, "
        f"min separation {r['min_separation_m']:.2f} m"
    )
    assert r["complete"], r
    assert 5.5 <= r["radius_mean_m"] <= 10.0, r
    assert r["radius_std_m"] < 1.0, r
    assert r["deadline_miss_ratio"] < 0.01, r
    assert not [e for e in r["failsafe_events"] if e["kind"] == "failsafe_entered"], r
    assert r["min_separation_m"] >= 1.5, r
    assert r["angular_gap_cv"] < 0.35, r
    assert all(n > 100 for n in r["setpoints_received"].values()), r
