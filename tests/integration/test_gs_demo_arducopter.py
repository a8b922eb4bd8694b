"""``groundstation demo --backend arducopter``: the ring on three real ArduCopters.

The whole system as a user with ArduCopter runs it: the demo starts one ArduPilot
Copter SITL per vehicle (``PI_SWARM_ARDUCOPTER``, ``shared/sitl/README.md``), one
MAVLink agent each, the planner and the REST API, flies the holding pattern for
60 s on either interface and lands. The ring is judged from the mission summary
(the demo's ``--report``) with the thresholds of the imitation's run
(``test_gs_demo_sitl.py``). Without the binary the tests skip as a missing
optional piece.
"""

import json

import pytest

from tests.conftest import free_port
from tests.integration.autopilots import arducopter_binary, free_instances

pytestmark = [pytest.mark.integration, pytest.mark.slow]

VEHICLES = 3


@pytest.mark.timeout(480)
@pytest.mark.parametrize("control", ["attitude", "velocity"])
def test_three_arducopters_fly_the_ring(processes, tmp_path, control) -> None:
    binary = arducopter_binary()
    report = tmp_path / "r.json"
    demo = processes.start(
        "demo",
        "-m",
        "groundstation",
        "demo",
        "--backend",
        "arducopter",
        "--arducopter",
        str(binary),
        "--mavlink-control",
        control,
        "--vehicles",
        str(VEHICLES),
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
        str(5760 + 10 * free_instances(VEHICLES)),
        "--log-dir",
        str(tmp_path / "logs"),
        "--recordings-dir",
        str(tmp_path / "missions"),
    )
    code = demo.wait(460)
    assert code == 0, processes.log("demo")[-4000:]
    r = json.loads(report.read_text())
    print(
        f"arducopter {control}: radius {r['radius_mean_m']:.2f} ± "
        f"{r['radius_std_m']:.2f} m, gap CV {r['angular_gap_cv']:.3f}, "
        f"min separation {r['min_separation_m']:.2f} m"
    )
    assert r["backend"] == "arducopter"
    assert r["num_vehicles"] == VEHICLES
    assert r["complete"], r
    # three vehicles fly inside the 7 m ring (6.1-6.6 m measured)
    assert 5.5 <= r["radius_mean_m"] <= 10.0, r
    assert r["radius_std_m"] < 1.0, r
    assert r["deadline_miss_ratio"] < 0.01, r
    assert not [e for e in r["failsafe_events"] if e["kind"] == "failsafe_entered"], r
    assert r["min_separation_m"] >= 1.5, r
    assert r["angular_gap_cv"] < 0.35, r
    assert all(n > 100 for n in r["setpoints_received"].values()), r
