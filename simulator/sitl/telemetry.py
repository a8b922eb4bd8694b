"""Telemetry of one simulated ArduCopter: the messages, their rates, their contents.

:data:`STREAMS` is the table of messages a channel streams and their default
intervals (used until a ground station asks otherwise with
MAV_CMD_SET_MESSAGE_INTERVAL); :class:`StreamSchedule` keeps one channel's
intervals and due times on the simulation clock; :class:`TelemetrySource` builds
each message from the autopilot's state, converting the local ENU frame to
MAVLink's NED and to WGS84 through :mod:`simulator.sitl.geodetic`.

Position messages (LOCAL_POSITION_NED, GLOBAL_POSITION_INT) are sent only once
the EKF has a position, as ArduPilot does for the local one: a ground station
never sees a made-up position. LOCAL_POSITION_NED is relative to the EKF origin,
which GPS_GLOBAL_ORIGIN gives in WGS84 (``GCS_MAVLINK::send_gps_global_origin``);
HOME_POSITION carries home in WGS84 and, in x, y, z, relative to that origin.

pymavlink is used here and in :mod:`simulator.sitl.endpoint` only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.estimate import BatteryReading, GpsFix
from simulator.sitl.geodetic import GeodeticPoint, enu_to_geodetic
from simulator.sitl.modes import base_mode_flags

__all__ = [
    "REQUESTABLE",
    "STREAMS",
    "StreamSchedule",
    "TelemetrySource",
    "VehicleSnapshot",
]

MIN_INTERVAL_S = 0.02
"""Fastest stream: one message per control tick (50 Hz)."""

STREAMS: dict[int, float | None] = {
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: 0.2,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: 0.1,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.1,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.1,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: 0.25,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 1.0,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: None,
    mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: None,
}
"""Streamable messages and their default intervals [s]; None: only on request
(HOME_POSITION is also sent whenever home is set, GPS_GLOBAL_ORIGIN when the EKF
origin is)."""

REQUESTABLE = frozenset({*STREAMS, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION})
"""Messages MAV_CMD_REQUEST_MESSAGE can ask for."""

# MAV_SYS_STATUS_SENSOR bits ArduCopter reports.
_SENSOR_GYRO = 1
_SENSOR_ACCEL = 2
_SENSOR_MAG = 4
_SENSOR_BARO = 8
_SENSOR_GPS = 32
_SENSOR_MOTORS = 32768
_SENSOR_AHRS = 2097152
_SENSOR_BATTERY = 33554432
_SENSOR_PREARM = 268435456
_SENSOR_GEOFENCE = 1048576
"""Present, enabled while FENCE_ENABLE, unhealthy while breached (as ArduCopter)."""
_SENSORS = (
    _SENSOR_GYRO
    | _SENSOR_ACCEL
    | _SENSOR_MAG
    | _SENSOR_BARO
    | _SENSOR_GPS
    | _SENSOR_MOTORS
    | _SENSOR_AHRS
    | _SENSOR_BATTERY
    | _SENSOR_PREARM
)

# EKF_STATUS_FLAGS
_EKF_ATTITUDE = 1
_EKF_VELOCITY_HORIZ = 2
_EKF_VELOCITY_VERT = 4
_EKF_POS_HORIZ_REL = 8
_EKF_POS_HORIZ_ABS = 16
_EKF_POS_VERT_ABS = 32
_EKF_CONST_POS_MODE = 128
_EKF_PRED_POS_HORIZ_REL = 256
_EKF_PRED_POS_HORIZ_ABS = 512
_EKF_READY = (
    _EKF_ATTITUDE
    | _EKF_VELOCITY_HORIZ
    | _EKF_VELOCITY_VERT
    | _EKF_POS_HORIZ_REL
    | _EKF_POS_HORIZ_ABS
    | _EKF_POS_VERT_ABS
    | _EKF_PRED_POS_HORIZ_REL
    | _EKF_PRED_POS_HORIZ_ABS
)
_EKF_ALIGNING = (
    _EKF_ATTITUDE | _EKF_VELOCITY_VERT | _EKF_POS_VERT_ABS | _EKF_CONST_POS_MODE
)

_FIRMWARE_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | 255
"""4.5.7 official, in AUTOPILOT_VERSION's encoding."""
_CAPABILITIES = (
    mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
)


class StreamSchedule:
    """One channel's message intervals, on the simulation clock."""

    def __init__(self, now_s: float) -> None:
        self._interval: dict[int, float | None] = dict(STREAMS)
        self._due: dict[int, float] = dict.fromkeys(STREAMS, now_s)
        self._once: list[int] = []

    def interval_s(self, msg_id: int) -> float | None:
        """The interval of ``msg_id`` [s], None when not streamed."""
        return self._interval.get(msg_id)

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """Apply MAV_CMD_SET_MESSAGE_INTERVAL's param2 to ``msg_id``.

        Args:
            msg_id: the message.
            interval_us: 0 restores the default, -1 stops the stream, a positive
                value is the interval [us] (at most one per control tick).
            now_s: sim time [s].

        Returns:
            False (nothing changed) for a message not streamable here or a
            meaningless interval.
        """
        if msg_id not in STREAMS or not math.isfinite(interval_us):
            return False
        if interval_us == 0.0:
            self._interval[msg_id] = STREAMS[msg_id]
        elif interval_us == -1.0:
            self._interval[msg_id] = None
        elif interval_us > 0.0:
            self._interval[msg_id] = max(MIN_INTERVAL_S, interval_us * 1e-6)
        else:
            return False
        self._due[msg_id] = now_s
        return True

    def request_once(self, msg_id: int) -> None:
        """Send ``msg_id`` at the next opportunity (MAV_CMD_REQUEST_MESSAGE)."""
        self._once.append(msg_id)

    def due(self, now_s: float) -> list[int]:
        """Messages to send now, advancing their due times."""
        out, self._once = self._once, []
        for msg_id, interval in self._interval.items():
            if interval is None or now_s < self._due[msg_id]:
                continue
            out.append(msg_id)
            # Keep the phase, but do not send a burst after a stall.
            self._due[msg_id] = max(
                self._due[msg_id] + interval, now_s + 0.5 * interval
            )
        return out


@dataclass(frozen=True)
class VehicleSnapshot:
    """What telemetry reads besides the autopilot, captured once per tick."""

    now_s: float
    """Sim time [s]."""
    boot_s: float
    """Sim time at boot [s]."""
    throttle: float
    """Throttle of the last command, 0..1."""
    battery: BatteryReading
    """The battery monitor."""


def _deg_e7(value_deg: float) -> int:
    return round(value_deg * 1e7)


def _clamp_int(value: float, low: int, high: int) -> int:
    if not math.isfinite(value):
        return low
    return max(low, min(high, round(value)))


class TelemetrySource:
    """Builds the telemetry messages of one vehicle.

    Args:
        autopilot: the vehicle's autopilot.
        origin: WGS84 point of the vehicle's start point (the frame its
            estimate comes in; its EKF origin is an offset from it).
    """

    def __init__(self, autopilot: CopterAutopilot, origin: GeodeticPoint) -> None:
        self._ap = autopilot
        self._origin = origin
        self._builders: dict[int, Callable[[Any, VehicleSnapshot], Any | None]] = {
            mavlink2.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mavlink2.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw_int,
            mavlink2.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position,
            mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mavlink2.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT: self._ekf_status,
            mavlink2.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self.gps_global_origin,
            mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
        }

    def build(self, msg_id: int, mav: Any, snap: VehicleSnapshot) -> Any | None:
        """The message ``msg_id`` now, or None when there is nothing to say."""
        builder = self._builders.get(msg_id)
        return None if builder is None else builder(mav, snap)

    @staticmethod
    def _boot_ms(snap: VehicleSnapshot) -> int:
        return max(0, int((snap.now_s - snap.boot_s) * 1000.0)) & 0xFFFFFFFF

    def heartbeat(self, mav: Any, snap: VehicleSnapshot) -> Any:
        """HEARTBEAT: quadrotor, ArduPilot, the mode and the armed flag."""
        del snap
        ap = self._ap
        return mav.heartbeat_encode(
            mavlink2.MAV_TYPE_QUADROTOR,
            mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode_flags(ap.mode, ap.armed),
            int(ap.mode),
            int(ap.system_status),
            3,
        )

    def _sys_status(self, mav: Any, snap: VehicleSnapshot) -> Any:
        ap = self._ap
        health = _SENSORS
        if ap.gps_fix(snap.now_s) < GpsFix.FIX_3D:
            health &= ~_SENSOR_GPS
        if not ap.ekf_ready(snap.now_s):
            health &= ~_SENSOR_AHRS
        if ap.prearm_failure(snap.now_s) is not None:
            health &= ~_SENSOR_PREARM
        present = enabled = _SENSORS | _SENSOR_GEOFENCE
        if not ap.config.fence_enabled:
            enabled &= ~_SENSOR_GEOFENCE
        if not ap.fence_breached:
            health |= _SENSOR_GEOFENCE
        bat = snap.battery
        current_ca = (
            -1
            if math.isnan(bat.current_a)
            else _clamp_int(bat.current_a * 100.0, 0, 32767)
        )
        return mav.sys_status_encode(
            present,
            enabled,
            health,
            100,
            _clamp_int(bat.voltage_v * 1000.0, 0, 65535),
            current_ca,
            _clamp_int(bat.remaining * 100.0, 0, 100),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _geodetic(self, east: float, north: float, up: float) -> GeodeticPoint:
        """WGS84 of a point in the EKF's local frame."""
        o = self._ap.ekf_origin_enu_m or (0.0, 0.0, 0.0)
        return enu_to_geodetic(self._origin, o[0] + east, o[1] + north, o[2] + up)

    def _gps_raw_int(self, mav: Any, snap: VehicleSnapshot) -> Any:
        ap = self._ap
        fix = ap.gps_fix(snap.now_s)
        est = ap.estimate
        time_us = max(0, int((snap.now_s - snap.boot_s) * 1e6))
        if fix < GpsFix.FIX_3D or est is None:
            return mav.gps_raw_int_encode(
                time_us, int(fix), 0, 0, 0, 65535, 65535, 0, 65535, 0
            )
        e, n, u = est.position_enu_m
        geo = self._geodetic(e, n, u)
        ve, vn, _ = est.velocity_enu_mps
        speed = math.hypot(ve, vn)
        cog = math.degrees(math.atan2(ve, vn)) % 360.0
        return mav.gps_raw_int_encode(
            time_us,
            int(fix),
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            round(geo.alt_m * 1000.0),
            121,
            200,
            _clamp_int(speed * 100.0, 0, 65534),
            _clamp_int(cog * 100.0, 0, 35999),
            ap.satellites(snap.now_s),
            round(geo.alt_m * 1000.0),
            300,
            500,
            100,
            0,
            0,
        )

    def _attitude(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        est = self._ap.estimate
        if est is None:
            return None
        p, q, r = est.body_rates_radps
        return mav.attitude_encode(
            self._boot_ms(snap), est.roll_rad, est.pitch_rad, est.yaw_ned_rad, p, q, r
        )

    def _local_position(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        est = self._ap.estimate
        if est is None or not self._ap.ekf_ready(snap.now_s):
            return None
        e, n, u = est.position_enu_m
        ve, vn, vu = est.velocity_enu_mps
        return mav.local_position_ned_encode(self._boot_ms(snap), n, e, -u, vn, ve, -vu)

    def _global_position(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        ap = self._ap
        est = ap.estimate
        if est is None or not ap.ekf_ready(snap.now_s):
            return None
        e, n, u = est.position_enu_m
        geo = self._geodetic(e, n, u)
        home_up = ap.home_enu_m[2] if ap.home_enu_m is not None else 0.0
        ve, vn, vu = est.velocity_enu_mps
        heading = math.degrees(est.yaw_ned_rad) % 360.0
        return mav.global_position_int_encode(
            self._boot_ms(snap),
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            round(geo.alt_m * 1000.0),
            round((u - home_up) * 1000.0),
            _clamp_int(vn * 100.0, -32768, 32767),
            _clamp_int(ve * 100.0, -32768, 32767),
            _clamp_int(-vu * 100.0, -32768, 32767),
            _clamp_int(heading * 100.0, 0, 35999),
        )

    def _extended_sys_state(self, mav: Any, snap: VehicleSnapshot) -> Any:
        """EXTENDED_SYS_STATE: ArduCopter's land detector as MAV_LANDED_STATE
        (ON_GROUND while ``land_complete``, else IN_AIR; no VTOL state)."""
        del snap
        landed = (
            mavlink2.MAV_LANDED_STATE_ON_GROUND
            if self._ap.landed
            else mavlink2.MAV_LANDED_STATE_IN_AIR
        )
        return mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED, landed)

    def _vfr_hud(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        est = self._ap.estimate
        if est is None:
            return None
        ve, vn, vu = est.velocity_enu_mps
        speed = math.hypot(ve, vn)
        heading = round(math.degrees(est.yaw_ned_rad)) % 360
        alt = self._geodetic(*est.position_enu_m).alt_m
        return mav.vfr_hud_encode(
            speed, speed, heading, _clamp_int(snap.throttle * 100.0, 0, 100), alt, vu
        )

    def _battery_status(self, mav: Any, snap: VehicleSnapshot) -> Any:
        bat = snap.battery
        voltages = [_clamp_int(bat.voltage_v * 1000.0, 0, 65534)] + [65535] * 9
        current_ca = (
            -1
            if math.isnan(bat.current_a)
            else _clamp_int(bat.current_a * 100.0, 0, 32767)
        )
        consumed = (
            -1
            if math.isnan(bat.consumed_mah)
            else _clamp_int(bat.consumed_mah, 0, 2**31 - 1)
        )
        return mav.battery_status_encode(
            0,
            mavlink2.MAV_BATTERY_FUNCTION_ALL,
            mavlink2.MAV_BATTERY_TYPE_LIPO,
            32767,
            voltages,
            current_ca,
            consumed,
            -1,
            _clamp_int(bat.remaining * 100.0, 0, 100),
        )

    def _ekf_status(self, mav: Any, snap: VehicleSnapshot) -> Any:
        ready = self._ap.ekf_ready(snap.now_s)
        flags = _EKF_READY if ready else _EKF_ALIGNING
        variance = 0.05 if ready else 1.0
        return mav.ekf_status_report_encode(
            flags, variance, variance, variance, 0.02, 0.0, 0.0
        )

    def home_position(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        """HOME_POSITION, or None while home is not set."""
        home = self._ap.home_enu_m
        if home is None:
            return None
        e, n, u = home
        geo = self._geodetic(e, n, u)
        return mav.home_position_encode(
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            round(geo.alt_m * 1000.0),
            n,
            e,
            -u,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            max(0, int((snap.now_s - snap.boot_s) * 1e6)),
        )

    def gps_global_origin(self, mav: Any, snap: VehicleSnapshot) -> Any | None:
        """GPS_GLOBAL_ORIGIN: the EKF origin (LOCAL_POSITION_NED's zero) in WGS84,
        altitude AMSL [mm]; None while the EKF has no origin."""
        if self._ap.ekf_origin_enu_m is None:
            return None
        geo = self._geodetic(0.0, 0.0, 0.0)
        return mav.gps_global_origin_encode(
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            round(geo.alt_m * 1000.0),
            max(0, int((snap.now_s - snap.boot_s) * 1e6)),
        )

    def _autopilot_version(self, mav: Any, snap: VehicleSnapshot) -> Any:
        del snap
        return mav.autopilot_version_encode(
            _CAPABILITIES,
            _FIRMWARE_VERSION,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            mav.srcSystem,
        )
