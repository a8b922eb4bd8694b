"""The MAVLink backend's pure parts: constants, frames and the telemetry fold."""

import math
from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.frames import (
    MissionFrame,
    enu_to_ned,
    euler_to_quaternion,
    geodetic_offset_enu_m,
    ned_to_enu,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)
from vehicle_agent.backends.mavlink.telemetry import Telemetry


def msg(kind: str, **fields):
    return SimpleNamespace(get_type=lambda: kind, **fields)


def test_the_constants_are_mavlinks():
    assert ap.MAV_CMD_NAV_TAKEOFF == mav.MAV_CMD_NAV_TAKEOFF
    assert ap.MAV_CMD_DO_SET_MODE == mav.MAV_CMD_DO_SET_MODE
    assert ap.MAV_CMD_COMPONENT_ARM_DISARM == mav.MAV_CMD_COMPONENT_ARM_DISARM
    assert ap.MAV_CMD_SET_MESSAGE_INTERVAL == mav.MAV_CMD_SET_MESSAGE_INTERVAL
    assert ap.MAV_CMD_REQUEST_MESSAGE == mav.MAV_CMD_REQUEST_MESSAGE
    assert ap.MAV_MODE_FLAG_SAFETY_ARMED == mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert ap.MAV_TYPE_ONBOARD_CONTROLLER == mav.MAV_TYPE_ONBOARD_CONTROLLER
    assert ap.MAV_COMP_ID_ONBOARD_COMPUTER == mav.MAV_COMP_ID_ONBOARD_COMPUTER
    assert ap.MAV_FRAME_LOCAL_NED == mav.MAV_FRAME_LOCAL_NED
    assert ap.EKF_POS_HORIZ_ABS == mav.EKF_POS_HORIZ_ABS
    assert ap.EKF_CONST_POS_MODE == mav.EKF_CONST_POS_MODE
    assert ap.MAV_LANDED_STATE_ON_GROUND == mav.MAV_LANDED_STATE_ON_GROUND
    for name in ("ACCEPTED", "FAILED", "IN_PROGRESS", "DENIED"):
        assert ap.MavResult[name] == getattr(mav, f"MAV_RESULT_{name}")
    ids = {
        ap.MSG_LOCAL_POSITION_NED: mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        ap.MSG_EKF_STATUS_REPORT: mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
        ap.MSG_EXTENDED_SYS_STATE: mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        ap.MSG_GPS_GLOBAL_ORIGIN: mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
        ap.MSG_BATTERY_STATUS: mav.MAVLINK_MSG_ID_BATTERY_STATUS,
    }
    for ours, theirs in ids.items():
        assert ours == theirs
    # The velocity-only masks: position, acceleration ignored; all velocities used.
    ignore = mav.POSITION_TARGET_TYPEMASK_X_IGNORE
    assert ap.VELOCITY_ONLY_MASK & ignore
    vel = (
        mav.POSITION_TARGET_TYPEMASK_VX_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_VY_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    )
    assert not ap.VELOCITY_ONLY_MASK & vel
    assert not ap.VELOCITY_YAW_RATE_MASK & vel
    assert ap.VELOCITY_ONLY_MASK & mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    assert not ap.VELOCITY_YAW_RATE_MASK & mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE


def test_frames_round_trip_and_headings():
    assert ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert enu_to_ned(ned_to_enu((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    assert yaw_ned_to_enu(0.0) == pytest.approx(math.pi / 2)  # north
    assert yaw_ned_to_enu(math.pi / 2) == pytest.approx(0.0)  # east
    for yaw in (-3.0, -1.0, 0.3, 2.9):
        assert math.cos(yaw_enu_to_ned(yaw_ned_to_enu(yaw)) - yaw) == pytest.approx(1.0)


def test_the_quaternion_is_aviations():
    w, x, y, z = euler_to_quaternion(0.0, 0.0, math.pi / 2)
    assert (w, x, y, z) == pytest.approx(
        (math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4))
    )
    w, x, y, z = euler_to_quaternion(0.2, -0.1, 0.0)
    assert w * w + x * x + y * y + z * z == pytest.approx(1.0)
    assert x > 0.0  # roll right
    assert y < 0.0  # nose down


def test_geodetic_offset_matches_a_metre_scale():
    east, north = geodetic_offset_enu_m(-35.0 + 1e-4, 149.0 + 1e-4, -35.0, 149.0)
    assert north == pytest.approx(11.09, abs=0.02)  # 1e-4 deg of latitude
    assert east == pytest.approx(9.13, abs=0.02)  # times cos(35 deg)


def _healthy(t: Telemetry, now_s: float = 0.0, armed: bool = True) -> None:
    base = ap.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
    t.handle(msg("HEARTBEAT", base_mode=base | 1, custom_mode=4), now_s)
    t.handle(msg("EKF_STATUS_REPORT", flags=ap.EKF_POSITION_NEEDED | 4 | 32), now_s)
    t.handle(msg("GPS_RAW_INT", fix_type=3), now_s)
    t.handle(
        msg("LOCAL_POSITION_NED", x=1.0, y=2.0, z=-3.0, vx=0.5, vy=0.0, vz=-0.2), now_s
    )
    t.handle(msg("ATTITUDE", roll=0.0, pitch=0.0, yaw=0.0), now_s)
    t.handle(msg("BATTERY_STATUS", battery_remaining=76), now_s)
    t.handle(msg("EXTENDED_SYS_STATE", landed_state=2), now_s)


def test_a_healthy_autopilot_reads_as_valid_in_the_mission_frame():
    t = Telemetry(frame=MissionFrame((10.0, -5.0)))
    _healthy(t)
    r = t.reading(now_s=0.1, link_timeout_s=3.0)
    assert r.position_enu_m == pytest.approx((12.0, -4.0, 3.0))
    assert r.velocity_enu_mps == pytest.approx((0.0, 0.5, 0.2))
    assert r.yaw_enu_rad == pytest.approx(math.pi / 2)
    assert r.armed is True
    assert r.autopilot_mode == "GUIDED"
    assert r.position_valid
    assert r.battery_fraction == pytest.approx(0.76)
    assert not r.on_ground
    assert r.link_ok
    assert r.age_s == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("kind", "fields"),
    [
        (
            "EKF_STATUS_REPORT",
            {"flags": ap.EKF_POSITION_NEEDED | ap.EKF_CONST_POS_MODE},
        ),
        ("EKF_STATUS_REPORT", {"flags": ap.EKF_ATTITUDE}),
        ("GPS_RAW_INT", {"fix_type": 2}),
    ],
)
def test_the_ekf_or_the_gps_can_invalidate_the_position(kind, fields):
    t = Telemetry()
    _healthy(t)
    t.handle(msg(kind, **fields), 0.0)
    assert not t.reading(0.0, 3.0).position_valid


def test_a_silent_autopilot_is_a_lost_link_and_a_stale_position():
    t = Telemetry()
    _healthy(t)
    r = t.reading(now_s=5.0, link_timeout_s=3.0)
    assert not r.link_ok
    assert r.age_s == pytest.approx(5.0)


def test_with_a_mission_origin_the_frame_comes_from_the_ekf_origin():
    origin = (-35.0, 149.0)
    t = Telemetry(mission_origin_deg=origin)
    _healthy(t)
    assert not t.reading(0.0, 3.0).position_valid  # where is the EKF origin?
    assert math.isnan(t.reading(0.0, 3.0).position_enu_m[0])
    lat = round((-35.0 + 1e-4) * 1e7)
    t.handle(
        msg(
            "GPS_GLOBAL_ORIGIN", latitude=lat, longitude=round(149.0 * 1e7), altitude=0
        ),
        0.0,
    )
    r = t.reading(0.0, 3.0)
    assert r.position_valid
    assert r.position_enu_m[:2] == pytest.approx((2.0, 11.09 + 1.0), abs=0.05)


def test_home_position_places_the_ekf_origin_and_the_height_reference():
    t = Telemetry(mission_origin_deg=(-35.0, 149.0))
    _healthy(t)
    # Home 1 m north of the EKF origin, 0.5 m above it; home at the mission origin.
    t.handle(
        msg(
            "HOME_POSITION",
            latitude=-350000000,
            longitude=1490000000,
            x=1.0,
            y=0.0,
            z=-0.5,
        ),
        0.0,
    )
    r = t.reading(0.0, 3.0)
    assert r.position_enu_m == pytest.approx((2.0, 0.0, 2.5), abs=0.01)


def test_on_the_ground_comes_from_the_land_detector_then_from_the_armed_flag():
    t = Telemetry()
    _healthy(t)
    t.handle(msg("EXTENDED_SYS_STATE", landed_state=ap.MAV_LANDED_STATE_ON_GROUND), 0.0)
    assert t.reading(0.0, 3.0).on_ground
    t2 = Telemetry()
    _healthy(t2, armed=False)
    t2.landed_state = ap.MAV_LANDED_STATE_UNDEFINED
    assert t2.reading(0.0, 3.0).on_ground


def test_non_finite_telemetry_is_ignored():
    t = Telemetry()
    _healthy(t)
    t.handle(msg("LOCAL_POSITION_NED", x=math.nan, y=0.0, z=0.0, vx=0, vy=0, vz=0), 1.0)
    t.handle(msg("ATTITUDE", roll=math.inf, pitch=0.0, yaw=0.0), 1.0)
    r = t.reading(1.0, 3.0)
    assert r.position_enu_m == pytest.approx((2.0, 1.0, 3.0))
    assert r.age_s == pytest.approx(1.0)


def test_sys_status_gives_the_pre_arm_verdict_and_the_unhealthy_sensors():
    assert ap.SYS_STATUS_PREARM_CHECK == mav.MAV_SYS_STATUS_PREARM_CHECK
    assert ap.MAV_SEVERITY_NOTICE == mav.MAV_SEVERITY_NOTICE
    t = Telemetry()
    t.sensor_names = {
        int(k): v.name for k, v in mav.enums["MAV_SYS_STATUS_SENSOR"].items()
    }
    assert t.reading(0.0, 3.0).prearm_ok is None
    gps, mag = mav.MAV_SYS_STATUS_SENSOR_GPS, mav.MAV_SYS_STATUS_SENSOR_3D_MAG
    prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
    present = gps | mag | prearm
    status = {
        "battery_remaining": 80,
        "voltage_battery": 12000,
        "onboard_control_sensors_present": present,
    }
    t.handle(
        msg(
            "SYS_STATUS",
            onboard_control_sensors_enabled=gps | prearm,  # the compass not enabled
            onboard_control_sensors_health=0,
            **status,
        ),
        0.0,
    )
    reading = t.reading(0.0, 3.0)
    assert reading.prearm_ok is False
    assert reading.sensors_unhealthy == ("GPS",)
    t.handle(
        msg(
            "SYS_STATUS",
            onboard_control_sensors_enabled=present,
            onboard_control_sensors_health=present,
            **status,
        ),
        0.0,
    )
    reading = t.reading(0.0, 3.0)
    assert reading.prearm_ok is True
    assert reading.sensors_unhealthy == ()


def test_a_voltage_only_battery_is_read_at_the_autopilots_own_thresholds():
    """battery_remaining -1: the voltage, with BATT_CRT_VOLT and BATT_LOW_VOLT as
    the agent's critical and low fractions (not an unknown battery)."""
    t = Telemetry()

    def status(millivolts: int) -> None:
        t.handle(
            msg(
                "SYS_STATUS",
                battery_remaining=-1,
                voltage_battery=millivolts,
                onboard_control_sensors_present=0,
                onboard_control_sensors_enabled=0,
                onboard_control_sensors_health=0,
            ),
            0.0,
        )

    status(11000)
    assert t.reading(0.0, 3.0).battery_fraction is None  # no thresholds known
    t.voltage_scale = (10.0, 10.5, 0.12, 0.25)
    status(10500)
    assert t.reading(0.0, 3.0).battery_fraction == pytest.approx(0.25)
    status(10000)
    assert t.reading(0.0, 3.0).battery_fraction == pytest.approx(0.12)
    status(12600)  # extrapolated on the same line: a full 3S pack reads low (safe)
    assert t.reading(0.0, 3.0).battery_fraction == pytest.approx(0.12 + 2.6 * 0.26)
    status(20000)
    assert t.reading(0.0, 3.0).battery_fraction == 1.0
    status(0xFFFF)  # the voltage unknown: no level
    assert t.reading(0.0, 3.0).battery_fraction is None
