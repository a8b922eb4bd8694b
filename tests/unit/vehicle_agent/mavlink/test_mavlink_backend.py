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


class _ParamLink(_Link):
    """Answers parameter reads from a table; records the commands asked of it."""

    def __init__(self, params: dict[str, float]) -> None:
        super().__init__()
        self.params = params
        self.commands: list[str] = []
        self.reads: list[str] = []
        self.config = LinkConfig("tcp:127.0.0.1:1")

    def read_param(self, name: str) -> float | None:
        self.reads.append(name)
        return self.params.get(name)

    def reading(self) -> Any:
        return autopilot_reading(0.0, mode="GUIDED")

    def command(self, command: int, params: tuple[float, ...], label: str) -> Any:
        from vehicle_agent.backends.base import CommandResult

        self.commands.append(label)
        return CommandResult(True, f"{label}: ACCEPTED")

    def expect(self, **_: Any) -> None:
        pass


UNSAFE = {"MAV_GCS_SYSID": 245.0, "FS_GCS_ENABLE": 0.0, "GUID_TIMEOUT": 3.0}


@pytest.mark.parametrize("accept", [False, True])
def test_arming_is_refused_on_unsafe_autopilot_parameters_unless_accepted(accept):
    clock = _Clock()
    backend = MavlinkBackend(
        LinkConfig("tcp:127.0.0.1:1"),
        clock=clock,
        accept_autopilot_params=accept,
    )
    link = _ParamLink(dict(UNSAFE))
    backend.link = link  # type: ignore[assignment]
    result = backend.arm()
    if accept:
        assert result.accepted
        assert link.commands == ["arm"]
    else:
        assert not result.accepted
        assert "FS_GCS_ENABLE is 0" in result.reason
        assert "--accept-autopilot-params" in result.reason
        assert link.commands == []
        link.params["FS_GCS_ENABLE"] = 5.0  # fixed on the autopilot: it arms
        assert backend.arm().accepted


def test_the_pids_own_heading_reference_is_the_quaternions_heading():
    """Given, the reference is flown as it is (integrating the PID's yaw rate on
    top of ArduCopter's own heading loop oscillated by 20 degrees there)."""
    backend, link, clock = _backend(ControlInterface.ATTITUDE)
    backend._last_reading = autopilot_reading(3.0, armed=True, yaw_enu_rad=0.3)
    steer = AttitudeCommand(
        pitch_rad=0.0,
        roll_rad=0.0,
        throttle=0.5,
        yaw_rate_rad_s=-0.6,
        heading_enu_rad=0.4,
    )
    for _ in range(20):
        clock.now_s += 0.02
        backend.send(steer)
        assert _yaw_of(list(link.sent[-1][1][4])) == pytest.approx(yaw_enu_to_ned(0.4))
    far = AttitudeCommand(
        pitch_rad=0.0,
        roll_rad=0.0,
        throttle=0.5,
        yaw_rate_rad_s=-4.0,
        heading_enu_rad=2.0,
    )
    backend.send(far)  # never more than the lead limit ahead of the vehicle
    assert _yaw_of(list(link.sent[-1][1][4])) == pytest.approx(
        yaw_enu_to_ned(0.3) - 0.5
    )


_RANGES = {"FENCE_RADIUS": (30.0, 10000.0), "FENCE_ALT_MAX": (10.0, 1000.0)}


class _FenceLink(_ParamLink):
    """PARAM_SET held as the autopilot would, within its ranges (``_RANGES``)."""

    def set_param(self, name: str, value: float) -> float | None:
        low, high = _RANGES.get(name, (-1e9, 1e9))
        if low <= value <= high:
            self.params[name] = value
        return self.params.get(name)


def test_the_autopilots_fence_is_set_read_back_and_verified():
    backend, _, _ = _backend(ControlInterface.VELOCITY)
    link = _FenceLink({"FENCE_RADIUS": 300.0})
    backend.link = link  # type: ignore[assignment]
    result = backend.set_fence(12.0, 35.0)  # under ArduCopter's 30 m minimum
    assert result.accepted, result.reason
    assert link.params == {
        "FENCE_TYPE": 3.0,
        "FENCE_RADIUS": 30.0,
        "FENCE_ALT_MAX": 35.0,
        "FENCE_ACTION": 2.0,
        "FENCE_ENABLE": 1.0,
    }
    refused = backend.set_fence(50.0, 5000.0)  # a ceiling the autopilot refuses
    assert not refused.accepted
    assert "FENCE_ALT_MAX set to 5000, read 35" in refused.reason


def test_the_older_gcs_id_name_is_not_asked_for_when_the_newer_answers():
    """An unanswered read costs its retries (3 s): a 4.7 autopilot, which answers
    MAV_GCS_SYSID, is not asked for SYSID_MYGCS."""
    backend, _, _ = _backend(ControlInterface.VELOCITY)
    link = _ParamLink({"MAV_GCS_SYSID": 245.0, "FS_GCS_ENABLE": 5.0})
    backend.link = link  # type: ignore[assignment]
    assert backend.check_configuration(245) is None
    assert "MAV_GCS_SYSID" in link.reads
    assert "SYSID_MYGCS" not in link.reads
    older = _ParamLink({"SYSID_MYGCS": 245.0, "FS_GCS_ENABLE": 5.0})
    backend.link = older  # type: ignore[assignment]
    assert backend.check_configuration(245) is None
    assert older.reads[:2] == ["MAV_GCS_SYSID", "SYSID_MYGCS"]
