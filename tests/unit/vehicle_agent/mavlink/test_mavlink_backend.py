"""What the MAVLink backend puts on the link: ArduCopter's attitude target rule and
the heartbeat that says the agent is in control (a fake link records the calls)."""

import math
from typing import Any

import pytest

from tests.unit.vehicle_agent.agent_fakes import autopilot_reading
from vehicle_agent.backends.mavlink import MavlinkBackend
from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.frames import yaw_enu_to_ned
from vehicle_agent.backends.mavlink.link import LinkConfig
from vehicle_agent.vehicle import AttitudeCommand, ControlInterface


class _Mav:
    """Stands in for pymavlink's ``mav``: each ``*_encode`` returns its name and
    arguments."""

    def __getattr__(self, name: str) -> Any:
        return lambda *args: (name, args)


class _Link:
    target_system = 1

    def __init__(self) -> None:
        self.sent: list[tuple[str, tuple[Any, ...]]] = []
        self.heartbeats = 0

    def send(self, build: Any) -> bool:
        self.sent.append(build(_Mav()))
        return True

    def boot_ms(self) -> int:
        return 0

    def heartbeat_if_due(self) -> None:
        self.heartbeats += 1


class _Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def _backend(interface: ControlInterface) -> tuple[MavlinkBackend, _Link, _Clock]:
    clock = _Clock()
    backend = MavlinkBackend(LinkConfig("tcp:127.0.0.1:1"), interface, clock=clock)
    link = _Link()
    backend.link = link  # type: ignore[assignment]
    return backend, link, clock


def _yaw_of(q: list[float]) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def test_attitude_targets_ignore_all_three_body_rates_and_carry_the_heading():
    backend, link, clock = _backend(ControlInterface.ATTITUDE)
    reading = autopilot_reading(3.0, armed=True, yaw_enu_rad=0.3)
    backend._last_reading = reading
    turn = AttitudeCommand(
        pitch_rad=-0.1, roll_rad=0.0, throttle=0.5, yaw_rate_rad_s=0.4
    )
    backend.send(turn)
    name, args = link.sent[-1]
    assert name == "set_attitude_target_encode"
    assert args[3] == ap.ATTITUDE_BODY_RATES_IGNORE == 7  # ArduCopter drops 3
    assert args[5:8] == (0.0, 0.0, 0.0)
    start = yaw_enu_to_ned(0.3)
    assert _yaw_of(list(args[4])) == pytest.approx(start)
    # the yaw rate is integrated into the heading from tick to tick
    for _ in range(10):
        clock.now_s += 0.02
        backend.send(turn)
    assert _yaw_of(list(link.sent[-1][1][4])) == pytest.approx(start + 0.4 * 0.2)
    # a heading the vehicle does not follow is not wound up past the lead limit
    for _ in range(200):
        clock.now_s += 0.02
        backend.send(turn)
    lead = _yaw_of(list(link.sent[-1][1][4])) - start
    assert lead == pytest.approx(0.5)
    # after a pause the heading starts again at the measured one
    clock.now_s += 2.0
    backend.send(turn)
    assert _yaw_of(list(link.sent[-1][1][4])) == pytest.approx(start)


def test_the_heartbeat_goes_out_only_while_the_agent_is_in_control():
    backend, link, _ = _backend(ControlInterface.VELOCITY)
    backend.report_in_control(True)
    backend.report_in_control(True)
    assert link.heartbeats == 2  # the link sends one a second of these
    backend.report_in_control(False)
    assert link.heartbeats == 2
    backend.send(None)  # commands no longer carry a heartbeat
    assert link.heartbeats == 2
    backend.report_in_control(True)
    assert link.heartbeats == 3
