"""The MAVLink side of one vehicle: stream schedule, message contents, answers.

The endpoint is driven directly (messages in, queued frames out) over a local
socket pair; no TCP connection, no thread, no simulation loop.
"""

from __future__ import annotations

import math
import socket
from collections.abc import Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from simulator.params import PelicanParams
from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.config import AutopilotConfig
from simulator.sitl.control import NavEstimate
from simulator.sitl.endpoint import Channel, VehicleEndpoint
from simulator.sitl.estimate import BatteryReading, BootConfig, SensorBoot
from simulator.sitl.geodetic import GeodeticPoint, enu_to_geodetic
from simulator.sitl.modes import CopterMode
from simulator.sitl.telemetry import (
    STREAMS,
    StreamSchedule,
    TelemetrySource,
    VehicleSnapshot,
)

ORIGIN = GeodeticPoint(47.0, 8.0, 400.0)
SYSID = 3


def estimate(east: float, north: float, up: float) -> NavEstimate:
    return NavEstimate(
        position_enu_m=(east, north, up),
        velocity_enu_mps=(1.0, 2.0, 0.5),
        roll_rad=0.1,
        pitch_rad=-0.2,
        yaw_ned_rad=0.3,
        body_rates_radps=(0.0, 0.0, 0.0),
        on_ground=up <= 0.0,
    )


def snapshot(now_s: float) -> VehicleSnapshot:
    return VehicleSnapshot(
        now_s=now_s,
        boot_s=0.0,
        throttle=0.5,
        battery=BatteryReading(11.5, 12.0, 0.8, 900.0),
    )


class Link:
    """An endpoint with one channel, and a client-side parser for its output."""

    def __init__(
        self,
        ready: bool = True,
        start_enu_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        boot = BootConfig(gps_detect_s=0.0, gps_fix_s=0.0, ekf_settle_s=0.0)
        if not ready:
            boot = BootConfig(gps_detect_s=100.0, gps_fix_s=100.0, ekf_settle_s=0.0)
        self.ap = CopterAutopilot(
            PelicanParams(), AutopilotConfig(), SensorBoot(boot, 0.0), 0.0
        )
        # Where the estimate stands at the first update (the EKF origin when ready).
        self.ap.update(estimate(*start_enu_m), 0.0, 0.02)
        self.endpoint = VehicleEndpoint(
            SYSID,
            self.ap,
            TelemetrySource(self.ap, ORIGIN),
            "127.0.0.1",
            0,
        )
        self.ours, self.theirs = socket.socketpair()
        self.theirs.setblocking(False)
        self.channel = Channel(self.ours, SYSID, 0.0)
        self.endpoint.channels.append(self.channel)
        self.client: Any = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.client.robust_parsing = True
        self.now = 0.0

    def close(self) -> None:
        self.endpoint.close()
        self.theirs.close()

    def send(self, msg: Any) -> None:
        """The client sends ``msg``; the endpoint acts on it."""
        frame = msg.pack(self.client)
        parsed = mavlink2.MAVLink(None).parse_buffer(frame)
        assert parsed is not None
        self.endpoint.handle(self.channel, parsed, self.now)

    def received(self) -> list[Any]:
        """What the endpoint has written back since the last call."""
        self.channel.flush()
        out: list[Any] = []
        try:
            while data := self.theirs.recv(65536):
                out += self.client.parse_buffer(data) or []
        except BlockingIOError:
            pass
        return [m for m in out if m.get_type() != "BAD_DATA"]

    def command(self, command: int, *params: float, target: int = SYSID) -> Any:
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(self.client.command_long_encode(target, 1, command, 0, *p))
        acks = [m for m in self.received() if m.get_type() == "COMMAND_ACK"]
        return acks[-1] if acks else None


@pytest.fixture
def link() -> Iterator[Link]:
    link = Link()
    yield link
    link.close()


MAV = mavlink2


@pytest.mark.parametrize(
    ("command", "params", "result"),
    [
        (MAV.MAV_CMD_COMPONENT_ARM_DISARM, (2,), MAV.MAV_RESULT_UNSUPPORTED),
        (MAV.MAV_CMD_COMPONENT_ARM_DISARM, (math.nan,), MAV.MAV_RESULT_UNSUPPORTED),
        (MAV.MAV_CMD_COMPONENT_ARM_DISARM, (0,), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 5), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_DO_SET_MODE, (1, 4), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_DO_SET_MODE, (1, 99), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_DO_SET_MODE, (1, 4.5), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_DO_SET_MODE, (0, 4), MAV.MAV_RESULT_DENIED),
        (MAV.MAV_CMD_DO_SET_MODE, (math.nan, 4), MAV.MAV_RESULT_DENIED),
        (MAV.MAV_CMD_NAV_LAND, (), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (30, 100_000), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (30, -1), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (30, -7), MAV.MAV_RESULT_DENIED),
        (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (9999, 100_000), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, (253, 100_000), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_REQUEST_MESSAGE, (242,), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_REQUEST_MESSAGE, (148,), MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_REQUEST_MESSAGE, (9999,), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_REQUEST_MESSAGE, (math.inf,), MAV.MAV_RESULT_FAILED),
        (MAV.MAV_CMD_DO_FLIGHTTERMINATION, (1,), MAV.MAV_RESULT_UNSUPPORTED),
        (31999, (), MAV.MAV_RESULT_UNSUPPORTED),
    ],
)
def test_command_answers(
    link: Link, command: int, params: tuple[float, ...], result: int
) -> None:
    ack = link.command(command, *params)
    assert ack is not None
    assert ack.command == command
    assert ack.result == result
    assert ack.target_system == 255
    assert ack.target_component == 190


def test_commands_for_others_get_silence(link: Link) -> None:
    assert link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=SYSID + 1) is None
    assert not link.ap.armed
    link.send(link.client.command_long_encode(SYSID, 50, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert link.received() == []


def test_broadcast_commands_are_answered(link: Link) -> None:
    ack = link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=0)
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    assert link.ap.armed


def test_set_mode_message_is_acked_as_do_set_mode(link: Link) -> None:
    link.send(link.client.set_mode_encode(SYSID, 1, 4))
    acks = [m for m in link.received() if m.get_type() == "COMMAND_ACK"]
    assert [(a.command, a.result) for a in acks] == [
        (MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_RESULT_ACCEPTED)
    ]
    assert link.ap.mode == CopterMode.GUIDED
    link.send(link.client.set_mode_encode(SYSID, 0, 5))
    acks = [m for m in link.received() if m.get_type() == "COMMAND_ACK"]
    assert acks[-1].result == MAV.MAV_RESULT_DENIED


def test_command_int_is_served_like_command_long(link: Link) -> None:
    link.send(
        link.client.command_int_encode(
            SYSID, 1, 0, MAV.MAV_CMD_DO_SET_MODE, 0, 0, 1, 5, 0, 0, 0, 0, 0
        )
    )
    acks = [m for m in link.received() if m.get_type() == "COMMAND_ACK"]
    assert acks[-1].result == MAV.MAV_RESULT_ACCEPTED
    assert link.ap.mode == CopterMode.LOITER


def test_arming_refusal_comes_with_a_prearm_text() -> None:
    link = Link(ready=False)
    try:
        ack = link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == MAV.MAV_RESULT_FAILED
        link.endpoint.send_telemetry(snapshot(0.0))
        texts = [m.text for m in link.received() if m.get_type() == "STATUSTEXT"]
        assert texts == ["PreArm: GPS 1: was not found"]
    finally:
        link.close()


def test_velocity_targets_only_in_guided_and_armed(link: Link) -> None:
    mask = 0x0DC7
    target = link.client.set_position_target_local_ned_encode(
        0, SYSID, 1, MAV.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0
    )
    link.send(target)
    assert link.ap._velocity_target is None
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    link.send(target)
    assert link.ap._velocity_target is not None
    assert link.received() == []  # targets are never answered


def test_garbage_and_unknown_frames_are_dropped(link: Link) -> None:
    link.theirs.send(bytes(range(256)) * 8)
    unknown = bytes([0xFD, 3, 0, 0, 0, 255, 190, 0xDE, 0xBC, 0x0A, 1, 2, 3, 0, 0])
    link.theirs.send(unknown)
    msgs = link.channel.receive()
    assert msgs is not None
    link.endpoint.handle(link.channel, msgs, 0.0)
    assert link.received() == []
    ack = link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == MAV.MAV_RESULT_ACCEPTED


def test_a_closed_client_is_reported(link: Link) -> None:
    link.theirs.close()
    assert link.channel.receive() is None


def test_schedule_defaults_and_requests() -> None:
    schedule = StreamSchedule(0.0)
    attitude = MAV.MAVLINK_MSG_ID_ATTITUDE
    assert schedule.interval_s(attitude) == STREAMS[attitude] == 0.1
    assert MAV.MAVLINK_MSG_ID_HOME_POSITION not in schedule.due(0.0)
    sent = sum(attitude in schedule.due(0.02 * k) for k in range(1, 101))
    assert sent == pytest.approx(20, abs=1)
    assert schedule.set_interval(attitude, 500_000, 2.0)
    sent = sum(attitude in schedule.due(2.0 + 0.02 * k) for k in range(1, 101))
    assert sent == pytest.approx(4, abs=1)
    assert schedule.set_interval(attitude, -1, 4.0)
    assert not any(attitude in schedule.due(4.0 + 0.02 * k) for k in range(100))
    assert schedule.set_interval(attitude, 0, 6.0)
    assert schedule.interval_s(attitude) == 0.1
    assert schedule.set_interval(attitude, 1, 6.0)  # 1 us: capped at the tick
    assert schedule.interval_s(attitude) == pytest.approx(0.02)
    assert not schedule.set_interval(9999, 0, 6.0)
    assert not schedule.set_interval(attitude, math.nan, 6.0)
    schedule.request_once(MAV.MAVLINK_MSG_ID_HOME_POSITION)
    assert MAV.MAVLINK_MSG_ID_HOME_POSITION in schedule.due(6.0)
    assert MAV.MAVLINK_MSG_ID_HOME_POSITION not in schedule.due(6.02)


def test_telemetry_contents(link: Link) -> None:
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    # The EKF origin was set at the first update, at the start point (0, 0, 0).
    link.ap.update(estimate(3.0, 4.0, 2.0), 1.0, 0.02)
    link.received()
    link.endpoint.send_telemetry(snapshot(1.0))
    msgs = {m.get_type(): m for m in link.received()}
    hb = msgs["HEARTBEAT"]
    assert (hb.type, hb.autopilot) == (
        MAV.MAV_TYPE_QUADROTOR,
        MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
    )
    assert hb.custom_mode == 4
    assert hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.get_srcSystem() == SYSID
    assert hb.get_srcComponent() == 1
    lp = msgs["LOCAL_POSITION_NED"]
    assert (lp.x, lp.y, lp.z) == pytest.approx((4.0, 3.0, -2.0))
    assert (lp.vx, lp.vy, lp.vz) == pytest.approx((2.0, 1.0, -0.5))
    gp = msgs["GLOBAL_POSITION_INT"]
    expected = enu_to_geodetic(ORIGIN, 3.0, 4.0, 2.0)
    assert gp.lat == round(expected.lat_deg * 1e7)
    assert gp.lon == round(expected.lon_deg * 1e7)
    assert gp.alt == 402_000
    assert gp.relative_alt == 2000
    assert (gp.vx, gp.vy, gp.vz) == (200, 100, -50)
    assert gp.hdg == round(math.degrees(0.3) * 100)
    att = msgs["ATTITUDE"]
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((0.1, -0.2, 0.3))
    assert msgs["GPS_RAW_INT"].fix_type == 3
    assert msgs["GPS_RAW_INT"].satellites_visible >= 10
    assert msgs["EKF_STATUS_REPORT"].flags & 16
    sys_status = msgs["SYS_STATUS"]
    assert sys_status.voltage_battery == 11_500
    assert sys_status.current_battery == 1200
    assert sys_status.battery_remaining == 80
    battery = msgs["BATTERY_STATUS"]
    assert battery.voltages[0] == 11_500
    assert battery.current_consumed == 900
    assert battery.battery_remaining == 80
    home = msgs["HOME_POSITION"]  # announced when set (at arming)
    assert home.latitude == round(ORIGIN.lat_deg * 1e7)


def test_no_position_before_the_ekf_has_one() -> None:
    link = Link(ready=False)
    try:
        link.endpoint.send_telemetry(snapshot(0.0))
        kinds = {m.get_type() for m in link.received()}
        assert "HEARTBEAT" in kinds
        assert "ATTITUDE" in kinds
        assert not kinds & {
            "LOCAL_POSITION_NED",
            "GLOBAL_POSITION_INT",
            "HOME_POSITION",
        }
    finally:
        link.close()


def test_autopilot_version_on_request(link: Link) -> None:
    link.command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    link.endpoint.send_telemetry(snapshot(0.5))
    versions = [m for m in link.received() if m.get_type() == "AUTOPILOT_VERSION"]
    assert len(versions) == 1
    assert versions[0].capabilities & MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def _params(link: Link) -> dict[str, Any]:
    return {m.param_id: m for m in link.received() if m.get_type() == "PARAM_VALUE"}


def test_parameter_list(link: Link) -> None:
    link.send(link.client.param_request_list_encode(SYSID, 1))
    params = _params(link)
    assert params["MAV_SYSID"].param_value == SYSID
    assert params["FS_GCS_TIMEOUT"].param_value == pytest.approx(5.0)
    assert params["FS_GCS_ENABLE"].param_value == 5  # land
    assert params["GUID_TIMEOUT"].param_value == pytest.approx(3.0)
    counts = {m.param_count for m in params.values()}
    assert counts == {len(params)}
    assert sorted(m.param_index for m in params.values()) == list(range(len(params)))


def test_parameter_read_and_read_only_set(link: Link) -> None:
    link.send(link.client.param_request_read_encode(SYSID, 1, b"RTL_ALT", -1))
    assert _params(link)["RTL_ALT"].param_value == 1500
    link.send(link.client.param_request_read_encode(SYSID, 1, b"", 0))
    assert len(_params(link)) == 1
    link.send(link.client.param_request_read_encode(SYSID, 1, b"NO_SUCH_PARAM", -1))
    assert link.received() == []
    link.send(link.client.param_set_encode(SYSID, 1, b"RTL_ALT", 3000.0, 6))
    assert _params(link)["RTL_ALT"].param_value == 1500  # read-only here
    assert link.ap.config.rtl_alt_m == 15.0
    link.send(link.client.param_set_encode(SYSID, 1, b"NO_SUCH_PARAM", 1.0, 9))
    assert link.received() == []


def test_mission_list_is_empty(link: Link) -> None:
    link.send(link.client.mission_request_list_encode(SYSID, 1, 0))
    counts = [m for m in link.received() if m.get_type() == "MISSION_COUNT"]
    assert [(c.count, c.target_system) for c in counts] == [(0, 255)]


EXTREMES = [math.nan, math.inf, -math.inf, 1e38, -1e38, -1.0, 0.5, 3e9]


@pytest.mark.parametrize(
    "command",
    [
        MAV.MAV_CMD_COMPONENT_ARM_DISARM,
        MAV.MAV_CMD_NAV_TAKEOFF,
        MAV.MAV_CMD_DO_SET_MODE,
        MAV.MAV_CMD_NAV_LAND,
        MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
        MAV.MAV_CMD_REQUEST_MESSAGE,
        MAV.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    ],
)
def test_extreme_parameters_are_answered_never_raised(
    link: Link, command: int, caplog: pytest.LogCaptureFixture
) -> None:
    for value in EXTREMES:
        ack = link.command(command, *[value] * 7)
        assert ack is not None
        assert ack.result in {
            MAV.MAV_RESULT_ACCEPTED,
            MAV.MAV_RESULT_DENIED,
            MAV.MAV_RESULT_UNSUPPORTED,
            MAV.MAV_RESULT_FAILED,
        }
    link.endpoint.send_telemetry(snapshot(1.0))
    link.received()
    assert not [r for r in caplog.records if r.levelname == "ERROR"]


def test_extreme_targets_are_dropped(
    link: Link, caplog: pytest.LogCaptureFixture
) -> None:
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    for value in EXTREMES:
        link.send(
            link.client.set_position_target_local_ned_encode(
                0,
                SYSID,
                1,
                1,
                0x0DC7,
                0,
                0,
                0,
                value,
                value,
                value,
                0,
                0,
                0,
                value,
                value,
            )
        )
        link.send(
            link.client.set_attitude_target_encode(
                0, SYSID, 1, 0, [value, 0, 0, 0], 0, 0, value, value
            )
        )
    for mask in range(0, 4096, 7):
        link.send(
            link.client.set_position_target_local_ned_encode(
                0, SYSID, 1, mask % 22, mask, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0
            )
        )
    link.ap.update(estimate(0.0, 0.0, 0.0), 0.04, 0.02)
    assert link.received() == []
    assert not [r for r in caplog.records if r.levelname == "ERROR"]


def test_writable_parameters_change_the_autopilot_and_tell_every_client(
    link: Link,
) -> None:
    ours, theirs = socket.socketpair()
    theirs.setblocking(False)
    other = Channel(ours, SYSID, 0.0)
    link.endpoint.channels.append(other)
    try:
        link.send(link.client.param_set_encode(SYSID, 1, b"GUID_TIMEOUT", 1.5, 9))
        answer = _params(link)["GUID_TIMEOUT"]
        assert answer.param_value == pytest.approx(1.5)
        assert answer.param_index == 65535  # ArduPilot's -1
        assert link.ap.config.guided_velocity_timeout_s == pytest.approx(1.5)
        assert link.ap.config.guided_attitude_timeout_s == pytest.approx(1.5)
        other.flush()
        seen = link.client.parse_buffer(theirs.recv(65536)) or []
        assert [(m.param_id, m.param_value) for m in seen] == [("GUID_TIMEOUT", 1.5)]
        for name, value in (
            (b"MAV_GCS_SYSID", 245.0),
            (b"FS_GCS_TIMEOUT", 2.0),
            (b"GUID_OPTIONS", 8.0),
            (b"FS_GCS_ENABLE", 1.0),
        ):
            link.send(link.client.param_set_encode(SYSID, 1, name, value, 6))
            assert _params(link)[name.decode()].param_value == value
        config = link.ap.config
        assert config.gcs_sysid == 245
        assert config.gcs_timeout_s == 2.0
        assert config.thrust_as_thrust
        assert config.gcs_failsafe_action == 1
        # What a later read or list returns is the new value.
        link.send(link.client.param_request_read_encode(SYSID, 1, b"MAV_GCS_SYSID", -1))
        assert _params(link)["MAV_GCS_SYSID"].param_value == 245
    finally:
        other.close()
        theirs.close()


@pytest.mark.parametrize(
    ("name", "value"),
    [
        (b"GUID_TIMEOUT", 10.0),
        (b"GUID_TIMEOUT", math.nan),
        (b"FS_GCS_TIMEOUT", 1.0),
        (b"FS_GCS_TIMEOUT", math.inf),
        (b"MAV_GCS_SYSID", 0.0),
        (b"MAV_GCS_SYSID", 256.0),
        (b"FS_GCS_ENABLE", 3.0),  # SmartRTL: not flown here
        (b"GUID_OPTIONS", -1.0),
        (b"GUID_OPTIONS", 1e9),
    ],
)
def test_bad_parameter_values_are_answered_unchanged(
    link: Link, name: bytes, value: float
) -> None:
    before = link.ap.config
    link.send(link.client.param_request_read_encode(SYSID, 1, name, -1))
    unchanged = _params(link)[name.decode()].param_value
    link.send(link.client.param_set_encode(SYSID, 1, name, value, 9))
    assert _params(link)[name.decode()].param_value == unchanged
    assert link.ap.config == before


def test_heartbeats_count_by_system_id_not_type(link: Link) -> None:
    agent: Any = mavlink2.MAVLink(None, srcSystem=245, srcComponent=191)
    link.send(link.client.param_set_encode(SYSID, 1, b"MAV_GCS_SYSID", 245, 6))
    link.send(link.client.param_set_encode(SYSID, 1, b"FS_GCS_TIMEOUT", 2, 9))
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def beat(mav: Any, mav_type: int, now: float) -> None:
        link.now = now
        frame = mav.heartbeat_encode(mav_type, 8, 0, 0, 0).pack(mav)
        msgs = mavlink2.MAVLink(None).parse_buffer(frame)
        assert msgs is not None
        link.endpoint.handle(link.channel, msgs, now)

    beat(link.client, MAV.MAV_TYPE_GCS, 0.0)  # 255: not MAV_GCS_SYSID
    link.ap.update(estimate(0.0, 0.0, 0.0), 3.0, 0.02)
    assert link.ap.armed  # no GCS seen yet: no failsafe
    beat(agent, MAV.MAV_TYPE_ONBOARD_CONTROLLER, 3.0)
    beat(link.client, MAV.MAV_TYPE_GCS, 4.0)
    beat(link.client, MAV.MAV_TYPE_GCS, 5.0)
    link.ap.update(estimate(0.0, 0.0, 0.0), 4.9, 0.02)
    assert link.ap.armed
    link.ap.update(estimate(0.0, 0.0, 0.0), 5.1, 0.02)
    assert not link.ap.armed  # on the ground, the failsafe disarms
    assert "GCS Failsafe" in [t.text for t in link.ap.take_status_texts()]


def test_force_values_for_arming_and_disarming() -> None:
    link = Link(ready=False)
    try:
        arm = MAV.MAV_CMD_COMPONENT_ARM_DISARM
        assert link.command(arm, 1, 0).result == MAV.MAV_RESULT_FAILED
        assert link.command(arm, 1, 2989).result == MAV.MAV_RESULT_ACCEPTED
        assert link.command(arm, 0, 21196).result == MAV.MAV_RESULT_ACCEPTED
        assert link.command(arm, 1, 21196).result == MAV.MAV_RESULT_ACCEPTED
    finally:
        link.close()


def test_forced_disarm_in_flight_needs_21196(link: Link) -> None:
    arm = MAV.MAV_CMD_COMPONENT_ARM_DISARM
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(arm, 1)
    takeoff = link.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
    assert takeoff.result == MAV.MAV_RESULT_ACCEPTED
    assert link.command(arm, 0).result == MAV.MAV_RESULT_FAILED
    assert link.command(arm, 0, 2989).result == MAV.MAV_RESULT_FAILED
    assert link.ap.armed
    assert link.command(arm, 0, 21196).result == MAV.MAV_RESULT_ACCEPTED
    assert not link.ap.armed


def test_gps_global_origin_and_home_are_where_the_ekf_put_them() -> None:
    # The EKF's origin is where the estimate first stood with a position, 3 m
    # east and 4 m north of the start point; home is set at arming, 2 m east and
    # 4 m north of that.
    link = Link(start_enu_m=(3.0, 4.0, 0.0))
    try:
        link.endpoint.send_telemetry(snapshot(0.0))
        msgs = link.received()
        origins = [m for m in msgs if m.get_type() == "GPS_GLOBAL_ORIGIN"]
        assert len(origins) == 1  # announced once the origin is set
        expected = enu_to_geodetic(ORIGIN, 3.0, 4.0, 0.0)
        assert origins[0].latitude == round(expected.lat_deg * 1e7)
        assert origins[0].longitude == round(expected.lon_deg * 1e7)
        assert origins[0].altitude == round(expected.alt_m * 1000.0)
        lp = next(m for m in msgs if m.get_type() == "LOCAL_POSITION_NED")
        assert (lp.x, lp.y, lp.z) == pytest.approx((0.0, 0.0, 0.0))
        link.endpoint.send_telemetry(snapshot(0.5))
        assert "GPS_GLOBAL_ORIGIN" not in {m.get_type() for m in link.received()}
        ack = link.command(
            MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
        )
        assert ack.result == MAV.MAV_RESULT_ACCEPTED
        link.endpoint.send_telemetry(snapshot(0.6))
        again = [m for m in link.received() if m.get_type() == "GPS_GLOBAL_ORIGIN"]
        assert [m.latitude for m in again] == [origins[0].latitude]

        link.ap.update(estimate(5.0, 8.0, 0.0), 1.0, 0.02)
        link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        link.endpoint.send_telemetry(snapshot(1.0))
        latest = {m.get_type(): m for m in link.received()}
        home = latest["HOME_POSITION"]
        assert (home.x, home.y, home.z) == pytest.approx((4.0, 2.0, 0.0))
        at_home = enu_to_geodetic(ORIGIN, 5.0, 8.0, 0.0)
        assert home.latitude == round(at_home.lat_deg * 1e7)
        assert home.longitude == round(at_home.lon_deg * 1e7)
        lp = latest["LOCAL_POSITION_NED"]
        assert (lp.x, lp.y, lp.z) == pytest.approx((home.x, home.y, home.z))
    finally:
        link.close()


def test_no_origin_before_the_ekf_has_one() -> None:
    link = Link(ready=False)
    try:
        link.command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
        link.endpoint.send_telemetry(snapshot(0.0))
        assert "GPS_GLOBAL_ORIGIN" not in {m.get_type() for m in link.received()}
    finally:
        link.close()


def test_battery_messages_follow_the_reading(link: Link) -> None:
    low = VehicleSnapshot(
        now_s=0.0,
        boot_s=0.0,
        throttle=0.5,
        battery=BatteryReading(10.74, 0.5, 0.25, 1650.0),
    )
    link.endpoint.send_telemetry(low)
    msgs = {m.get_type(): m for m in link.received()}
    assert msgs["SYS_STATUS"].battery_remaining == 25
    assert msgs["SYS_STATUS"].voltage_battery == 10_740
    assert msgs["BATTERY_STATUS"].battery_remaining == 25
    assert msgs["BATTERY_STATUS"].voltages[0] == 10_740


def test_extended_sys_state_reports_the_land_detector(link: Link) -> None:
    ack = link.command(
        MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1e5
    )
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    link.endpoint.send_telemetry(snapshot(0.2))
    states = [m for m in link.received() if m.get_type() == "EXTENDED_SYS_STATE"]
    assert states
    assert states[-1].landed_state == MAV.MAV_LANDED_STATE_ON_GROUND
    link.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4)
    link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    link.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
    assert not link.ap.landed
    link.endpoint.send_telemetry(snapshot(0.4))
    states = [m for m in link.received() if m.get_type() == "EXTENDED_SYS_STATE"]
    assert states[-1].landed_state == MAV.MAV_LANDED_STATE_IN_AIR
