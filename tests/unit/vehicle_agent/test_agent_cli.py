"""The vehicle-agent command line: settings reach the failsafe limits."""

import pytest

from vehicle_agent.__main__ import build_parser, failsafe_limits, main
from vehicle_agent.settings import AgentSettings


def settings_from(argv: list[str]) -> AgentSettings:
    return AgentSettings(**vars(build_parser().parse_args(argv)))


def test_geofence_radius_reaches_the_failsafe_limits() -> None:
    limits = failsafe_limits(settings_from(["--geofence-radius-m", "160"]))
    assert limits.geofence_radius_m == 160.0
    assert failsafe_limits(settings_from([])).geofence_radius_m == 100.0


def test_a_bad_geofence_is_refused_with_a_clear_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--geofence-radius-m", "-5"])
    assert exc.value.code == 2
    assert "geofence_radius_m" in capsys.readouterr().err
