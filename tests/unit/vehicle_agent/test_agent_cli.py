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


def test_the_mavlink_settings_come_from_flags_or_the_environment(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    s = settings_from(
        [
            "--backend",
            "mavlink",
            "--mavlink",
            "tcp:127.0.0.1:5760",
            "--mavlink-control",
            "attitude",
            "--origin=-35.36,149.16,584",
        ]
    )
    assert s.mavlink == "tcp:127.0.0.1:5760"
    assert s.mavlink_control == "attitude"
    assert s.origin == (-35.36, 149.16, 584.0)
    # The systemd unit's way: AGENT_* variables, flags override them.
    monkeypatch.setenv("AGENT_BACKEND", "mavlink")
    monkeypatch.setenv("AGENT_MAVLINK", "/dev/ttyACM0")
    monkeypatch.setenv("AGENT_MAVLINK_BAUD", "921600")
    monkeypatch.setenv("AGENT_ORIGIN", "[47.397742, 8.545594, 488.0]")
    s = settings_from(["--mavlink-baud", "57600"])
    assert s.backend == "mavlink"
    assert s.mavlink == "/dev/ttyACM0"
    assert s.mavlink_baud == 57600
    assert s.origin == (47.397742, 8.545594, 488.0)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--backend", "mavlink"], "needs --mavlink CONNECTION"),
        (
            ["--backend", "mavlink", "--mavlink", "tcp:h:1", "--swarm", "3"],
            "one agent per autopilot",
        ),
        (["--origin=95,0,0"], "not a WGS84 position"),
    ],
)
def test_bad_mavlink_settings_are_refused_clearly(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert words in capsys.readouterr().err


def test_battery_thresholds_reach_the_limits() -> None:
    limits = failsafe_limits(
        settings_from(["--battery-low-fraction", "0.3", "--battery-low-action", "land"])
    )
    assert limits.battery_low_fraction == 0.3
    assert limits.battery_low_action.value == "land"
