"""The SITL's command line: options, configuration, the ``simulator sitl`` hook."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from simulator.sitl import cli
from simulator.sitl.config import DEFAULT_HOME, SitlConfig
from simulator.sitl.geodetic import GeodeticPoint


def test_defaults_are_arducopter_sitls() -> None:
    config = cli.config_from_args(cli.build_parser().parse_args([]))
    assert config.base_port == 5760
    assert config.port(2) == 5780
    assert config.vehicles == 1
    assert config.home == DEFAULT_HOME
    assert config.speed == 1.0
    assert config.realistic
    assert config.autopilot.gcs_failsafe
    assert config.autopilot.gcs_timeout_s == 5.0
    assert config.autopilot.guided_velocity_timeout_s == 3.0
    assert config.autopilot.gcs_sysid == 255
    assert config.autopilot.guided_options == 0
    assert not config.autopilot.thrust_as_thrust
    assert config.battery_initial == 1.0
    assert config.world().battery.initial_fraction == 1.0


def test_options() -> None:
    args = cli.build_parser().parse_args(
        [
            "--vehicles",
            "3",
            "--base-port",
            "6000",
            "--home",
            "47.1,8.5,410",
            "--world",
            "ideal",
            "--no-gcs-failsafe",
            "--gcs-timeout",
            "2.5",
            "--guided-timeout",
            "1.5",
            "--speed",
            "4",
            "--gps-fix",
            "0",
            "--gcs-sysid",
            "245",
            "--guid-options",
            "8",
            "--battery-initial",
            "0.25",
        ]
    )
    config = cli.config_from_args(args)
    assert [config.port(i) for i in range(3)] == [6000, 6010, 6020]
    assert config.home == GeodeticPoint(47.1, 8.5, 410.0)
    assert not config.realistic
    assert not config.autopilot.gcs_failsafe
    assert config.autopilot.gcs_timeout_s == 2.5
    assert config.autopilot.guided_velocity_timeout_s == 1.5
    assert config.autopilot.guided_attitude_timeout_s == 1.5
    assert config.speed == 4.0
    assert config.boot.gps_fix_s == 0.0
    assert config.autopilot.gcs_sysid == 245
    assert config.autopilot.thrust_as_thrust
    assert config.battery_initial == 0.25


def test_the_initial_charge_reaches_the_world() -> None:
    realistic = SitlConfig(battery_initial=0.25).world()
    assert realistic.battery.enabled
    assert realistic.battery.initial_fraction == 0.25
    assert realistic.wind.enabled
    ideal_low = SitlConfig(realistic=False, battery_initial=0.25).world()
    assert ideal_low.battery.enabled  # a low pack needs the battery model
    assert ideal_low.battery.initial_fraction == 0.25
    assert not ideal_low.wind.enabled
    assert not ideal_low.sensors.enabled
    assert not SitlConfig(realistic=False).world().battery.enabled


@pytest.mark.parametrize(
    "argv",
    [
        ["--vehicles", "0"],
        ["--base-port", "70000"],
        ["--home", "somewhere"],
        ["--speed", "0"],
        ["--speed", "nan"],
        ["--world", "moon"],
        ["--gcs-sysid", "0"],
        ["--gcs-sysid", "256"],
        ["--guid-options", "-1"],
        ["--battery-initial", "1.5"],
        ["--battery-initial", "nan"],
    ],
)
def test_bad_options_exit(argv: list[str]) -> None:
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(argv)


def test_ports_must_fit() -> None:
    with pytest.raises(ValueError, match="ports"):
        SitlConfig(vehicles=2, base_port=65530)


def test_subcommand_hook() -> None:
    parser = argparse.ArgumentParser(prog="simulator")
    sub = parser.add_subparsers(dest="command", required=True)
    cli.add_subcommand(sub)
    args = parser.parse_args(["sitl", "--vehicles", "2", "--base-port", "7000"])
    assert args.func is cli.run
    assert cli.config_from_args(args).port(1) == 7010


def test_the_command_line_loads_no_pymavlink() -> None:
    code = (
        "import sys, simulator.sitl.cli, simulator.sitl.config; "
        "assert 'pymavlink' not in sys.modules, 'pymavlink loaded'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
