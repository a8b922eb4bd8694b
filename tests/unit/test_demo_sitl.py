"""``groundstation demo --backend sitl``: options, the commands it builds, the wait."""

import sys

import numpy as np
import pytest

from groundstation.cli import main
from groundstation.demo import DemoOptions, _sitl_command, _zenoh_agent_args
from groundstation.demo_sitl import (
    DEFAULT_ORIGIN,
    EARTH_RADIUS_M,
    GCS_SYSTEM_ID,
    SitlEndpoint,
    Wgs84Point,
    mavlink_agent_command,
    parse_ready_lines,
    sitl_home,
    wait_for_sitl,
)
from groundstation.processes import spawn


def test_points_parse_and_refuse_garbage() -> None:
    p = Wgs84Point.parse(" -35.5, 149.25 ,584")
    assert p == Wgs84Point(-35.5, 149.25, 584.0)
    assert Wgs84Point.parse(p.text()) == p
    for bad, why in [
        ("1,2", "expected LAT,LON,ALT"),
        ("a,b,c", "numbers LAT,LON,ALT"),
        ("95,0,0", "latitude"),
        ("0,200,0", "longitude"),
        ("nan,0,0", "non-finite"),
        ("0,0,1e6", "altitude"),
    ]:
        with pytest.raises(ValueError, match=why):
            Wgs84Point.parse(bad)


def test_the_row_of_vehicles_is_centred_south_of_the_origin() -> None:
    origin = Wgs84Point(0.0, 10.0, 100.0)
    layout = np.array([[3.0, 0.0], [-3.0, 0.0], [0.0, 3.0]])
    home = sitl_home(origin, layout, spacing_m=5.0)
    north_m = np.radians(home.lat_deg - origin.lat_deg) * EARTH_RADIUS_M
    east_m = np.radians(home.lon_deg - origin.lon_deg) * EARTH_RADIUS_M
    assert north_m == pytest.approx(-3.0, abs=1e-3)
    assert east_m == pytest.approx(-5.0, abs=1e-3)  # vehicles at -5, 0, 5 m east
    assert home.alt_m == 100.0
    assert sitl_home(origin, np.zeros((1, 2))) == origin


def test_ready_lines_are_read_and_other_output_skipped() -> None:
    lines = [
        "2024 INFO simulator: booting",
        "vehicle 1 (system id 2) on tcp:127.0.0.1:5770",
        "vehicle 0 (system id 1) on tcp:127.0.0.1:5760",
    ]
    assert parse_ready_lines(lines) == [
        SitlEndpoint(0, 1, "tcp:127.0.0.1:5760"),
        SitlEndpoint(1, 2, "tcp:127.0.0.1:5770"),
    ]


def test_the_commands_of_a_sitl_demo() -> None:
    opts = DemoOptions(vehicles=3, backend="sitl", sitl_base_port=6000, seed=4)
    sitl = _sitl_command(opts)
    assert sitl[:4] == [sys.executable, "-m", "simulator", "sitl"]
    for flag, value in [
        ("--vehicles", "3"),
        ("--base-port", "6000"),
        ("--gcs-sysid", str(GCS_SYSTEM_ID)),
        ("--guid-options", "8"),
        ("--seed", "4"),
        ("--world", "realistic"),
    ]:
        assert sitl[sitl.index(flag) + 1] == value
    [home] = [a for a in sitl if a.startswith("--home=")]
    Wgs84Point.parse(home.removeprefix("--home="))
    zenoh = _zenoh_agent_args(opts, "tcp/127.0.0.1:7000")
    agent = mavlink_agent_command(
        "py", "uav-02", SitlEndpoint(1, 2, "tcp:127.0.0.1:6010"), DEFAULT_ORIGIN, zenoh
    )
    assert agent[:3] == ["py", "-m", "vehicle_agent"]
    for flag, value in [
        ("--id", "uav-02"),
        ("--backend", "mavlink"),
        ("--mavlink", "tcp:127.0.0.1:6010"),
        ("--mavlink-target-system", "2"),
        ("--mavlink-system-id", str(GCS_SYSTEM_ID)),
        ("--mavlink-control", "attitude"),
        ("--connect", "tcp/127.0.0.1:7000"),
    ]:
        assert agent[agent.index(flag) + 1] == value
    velocity = mavlink_agent_command(
        "py",
        "uav-02",
        SitlEndpoint(1, 2, "tcp:127.0.0.1:6010"),
        DEFAULT_ORIGIN,
        zenoh,
        control="velocity",
    )
    assert velocity[velocity.index("--mavlink-control") + 1] == "velocity"
    assert f"--origin={DEFAULT_ORIGIN.text()}" in agent
    assert "--sim-world" not in agent


def test_options_that_cannot_work_are_refused() -> None:
    with pytest.raises(ValueError, match="--backend sim"):
        DemoOptions(backend="sitl", swarm_process=True)
    with pytest.raises(ValueError, match="ports"):
        DemoOptions(vehicles=10, backend="sitl", sitl_base_port=65530)
    with pytest.raises(ValueError, match="backend"):
        DemoOptions(backend="hil")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--backend", "sitl", "--origin", "1,2"], "LAT,LON,ALT"),
        (["--backend", "sitl", "--swarm-process"], "--backend sim"),
        (["--origin", "0,0,0"], "--origin needs --backend sitl"),
        (["--backend", "hil"], "invalid choice"),
    ],
)
def test_the_cli_explains_bad_sitl_options(argv, message, capsys) -> None:
    try:
        code = main(["demo", *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_wait_for_sitl_reads_the_announced_endpoints(tmp_path) -> None:
    script = (
        "import time; time.sleep(0.3); "
        "print('vehicle 0 (system id 1) on tcp:127.0.0.1:7100', flush=True); "
        "print('vehicle 1 (system id 2) on tcp:127.0.0.1:7110', flush=True); "
        "time.sleep(30)"
    )
    child = spawn("fake-sitl", [sys.executable, "-c", script], tmp_path)
    try:
        endpoints = wait_for_sitl(child, 2, timeout_s=20.0)
    finally:
        child.process.kill()
        child.process.wait(5)
    assert [e.url for e in endpoints] == ["tcp:127.0.0.1:7100", "tcp:127.0.0.1:7110"]


def test_wait_for_sitl_reports_a_sitl_that_exits(tmp_path) -> None:
    script = "import sys; print('cannot listen: port in use'); sys.exit(1)"
    child = spawn("fake-sitl", [sys.executable, "-c", script], tmp_path)
    with pytest.raises(RuntimeError, match=r"exited with status 1(.|\n)*port in use"):
        wait_for_sitl(child, 2, timeout_s=20.0)
