"""``groundstation demo --backend arducopter``: the build, the instance directories and
commands, the wait for the instances' ports. The flight itself is in
``tests/integration/test_gs_demo_arducopter.py``."""

import socket
import stat
import sys
from pathlib import Path

import pytest

from groundstation.cli import main
from groundstation.demo import DemoOptions
from groundstation.demo_arducopter import (
    ARDUCOPTER_ENV,
    ArducopterBuild,
    arducopter_command,
    autopilot_params,
    endpoints,
    first_instance_of,
    prepare_directory,
    vehicle_homes,
    wait_listening,
)
from groundstation.demo_sitl import SITL_SPACING_M, Wgs84Point
from groundstation.processes import spawn


def _fake_build(directory: Path, parm: bool = True) -> Path:
    binary = directory / "arducopter"
    binary.write_text("#!/bin/sh\nexit 0\n")
    binary.chmod(binary.stat().st_mode | stat.S_IXUSR)
    if parm:
        (directory / "copter.parm").write_text("FRAME_CLASS 1\nSIM_SPEEDUP 1\n")
    return binary


def test_the_build_is_found_by_flag_or_variable(tmp_path, monkeypatch) -> None:
    binary = _fake_build(tmp_path)
    monkeypatch.delenv(ARDUCOPTER_ENV, raising=False)
    assert ArducopterBuild.find(binary).defaults == (tmp_path / "copter.parm")
    with pytest.raises(ValueError, match=f"--arducopter PATH or {ARDUCOPTER_ENV}"):
        ArducopterBuild.find(None)
    monkeypatch.setenv(ARDUCOPTER_ENV, str(binary))
    assert ArducopterBuild.find(None).binary == binary.resolve()


def test_a_build_that_cannot_run_is_refused_with_the_reason(tmp_path) -> None:
    with pytest.raises(ValueError, match="is not an executable"):
        ArducopterBuild.find(tmp_path / "missing")
    plain = tmp_path / "plain"
    plain.write_text("")
    with pytest.raises(ValueError, match="is not an executable"):
        ArducopterBuild.find(plain)
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    with pytest.raises(ValueError, match=r"no copter\.parm"):
        ArducopterBuild.find(_fake_build(lonely, parm=False))


def test_the_parameters_follow_the_interface() -> None:
    attitude = autopilot_params("attitude")
    velocity = autopilot_params("velocity")
    assert attitude == {"MAV_GCS_SYSID": 245, "FS_GCS_ENABLE": 5, "GUID_OPTIONS": 8}
    assert velocity == {"MAV_GCS_SYSID": 245, "FS_GCS_ENABLE": 5}


def test_each_vehicle_gets_a_fresh_directory_with_its_parameters(tmp_path) -> None:
    build = ArducopterBuild.find(_fake_build(tmp_path))
    workdir = tmp_path / "run" / "arducopter-1"
    prepare_directory(workdir, build, autopilot_params("attitude"))
    lines = (workdir / "copter.parm").read_text().splitlines()
    assert lines[:2] == ["FRAME_CLASS 1", "SIM_SPEEDUP 1"]
    assert lines[-3:] == ["MAV_GCS_SYSID 245", "FS_GCS_ENABLE 5", "GUID_OPTIONS 8"]
    with pytest.raises(FileExistsError):
        prepare_directory(workdir, build, {})


def test_instances_ports_and_homes_of_a_row() -> None:
    assert first_instance_of(5760, 3) == 0
    assert first_instance_of(6760, 3) == 100
    for port, why in [(5765, "no ArduCopter SITL port"), (5750, "no ArduCopter")]:
        with pytest.raises(ValueError, match=why):
            first_instance_of(port, 1)
    with pytest.raises(ValueError, match="exceed"):
        first_instance_of(5760 + 10 * 198, 3)
    assert [e.url for e in endpoints(100, 3)] == [
        "tcp:127.0.0.1:6760",
        "tcp:127.0.0.1:6770",
        "tcp:127.0.0.1:6780",
    ]
    assert [e.system_id for e in endpoints(100, 3)] == [1, 2, 3]
    start = Wgs84Point(-35.0, 149.0, 584.0)
    homes = vehicle_homes(start, 3)
    assert homes[0] == start
    assert homes[2] == start.offset(2 * SITL_SPACING_M, 0.0)


def test_the_command_of_one_instance(tmp_path) -> None:
    build = ArducopterBuild.find(_fake_build(tmp_path))
    home = Wgs84Point(-35.36326, 149.16523, 584.0)
    argv = arducopter_command(build, 101, 2, home)
    assert argv[0] == str(build.binary)
    assert argv[argv.index("-I") + 1] == "101"
    assert argv[argv.index("--sysid") + 1] == "2"
    assert argv[argv.index("--defaults") + 1] == "copter.parm"
    assert argv[argv.index("--speedup") + 1] == "1"
    assert f"--home={home.text()},0" in argv


def test_the_options_refuse_an_arducopter_demo_that_cannot_start(tmp_path) -> None:
    build = ArducopterBuild.find(_fake_build(tmp_path))
    with pytest.raises(ValueError, match="needs the ArduCopter build"):
        DemoOptions(backend="arducopter")
    with pytest.raises(ValueError, match="no ArduCopter SITL port"):
        DemoOptions(backend="arducopter", arducopter=build, sitl_base_port=5761)
    with pytest.raises(ValueError, match="--backend sim"):
        DemoOptions(backend="arducopter", arducopter=build, swarm_process=True)
    assert DemoOptions(backend="arducopter", arducopter=build).over_mavlink


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--backend", "arducopter", "--arducopter", "/nonexistent"], "executable"),
        (["--arducopter", "/nonexistent"], "--arducopter needs --backend arducopter"),
    ],
)
def test_the_cli_explains_bad_arducopter_options(
    argv, message, capsys, monkeypatch
) -> None:
    monkeypatch.delenv(ARDUCOPTER_ENV, raising=False)
    assert main(["demo", *argv]) == 2
    assert message in capsys.readouterr().err


def test_the_wait_ends_when_every_instance_listens(tmp_path) -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    script = (
        "import socket, time; time.sleep(0.3); s = socket.socket(); "
        f"s.bind(('127.0.0.1', {port})); s.listen(); time.sleep(30)"
    )
    child = spawn("fake-arducopter", [sys.executable, "-c", script], tmp_path)
    try:
        wait_listening([child], [port], timeout_s=20.0)
    finally:
        child.process.kill()
        child.process.wait(5)


def test_the_wait_reports_an_instance_that_exits(tmp_path) -> None:
    script = "import sys; print('bind port 5760 failed'); sys.exit(3)"
    child = spawn("fake-arducopter", [sys.executable, "-c", script], tmp_path)
    with pytest.raises(RuntimeError, match=r"status 3(.|\n)*bind port 5760 failed"):
        wait_listening([child], [1], timeout_s=20.0)
