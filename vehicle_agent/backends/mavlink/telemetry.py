"""What the autopilot's telemetry says of the vehicle, as the agent's reading.

``Telemetry`` folds the MAVLink messages of one autopilot (HEARTBEAT,
LOCAL_POSITION_NED, ATTITUDE, SYS_STATUS, BATTERY_STATUS, EKF_STATUS_REPORT,
GPS_RAW_INT, EXTENDED_SYS_STATE, GPS_GLOBAL_ORIGIN, HOME_POSITION) into the
latest values and turns them into a ``VehicleReading`` in the mission frame:

- armed from HEARTBEAT.base_mode, the mode by name from custom_mode;
- the position valid only if the EKF reports attitude, horizontal velocity and an
  absolute horizontal position without a constant-position mode or GPS glitch,
  the GPS has a 3D fix, the mission frame is known and LOCAL_POSITION_NED is
  current (``age_s``);
- on the ground from EXTENDED_SYS_STATE.landed_state when the autopilot sends it,
  else disarmed, or armed within 0.2 m of the EKF origin's height and still;
- the battery from BATTERY_STATUS (else SYS_STATUS) remaining percent; a monitor
  that reports no percentage (-1, voltage only) is read from SYS_STATUS's voltage,
  mapped so that the autopilot's own ``BATT_LOW_VOLT`` and ``BATT_CRT_VOLT`` are
  the agent's low and critical fractions (``voltage_scale``).

Heights are above home (where the vehicle armed, HOME_POSITION's local z), the
reference of ArduCopter's own take-off altitude; before home is known, above the
EKF origin. With a mission origin (WGS84) the EKF origin's place in the mission
frame comes from GPS_GLOBAL_ORIGIN, or from HOME_POSITION (its WGS84 position less
its local one); without, the EKF frame is the mission frame shifted by a fixed
offset.

Pure: message objects are read by attribute (pymavlink's, or any stand-in), time
is passed in; the link serialises calls.
"""

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.frames import (
    MissionFrame,
    geodetic_offset_enu_m,
    ned_to_enu,
    yaw_ned_to_enu,
)
from vehicle_agent.vehicle import VehicleReading

_log = logging.getLogger(__name__)

_E7 = 1.0e-7


@dataclass
class Telemetry:
    """The latest of one autopilot's telemetry.

    Args:
        mission_origin_deg: the mission origin (latitude, longitude) [deg]; None
            to use ``frame`` as given.
        frame: the EKF origin's place in the mission frame when no mission origin
            is given.
    """

    mission_origin_deg: tuple[float, float] | None = None
    frame: MissionFrame | None = field(default_factory=MissionFrame)
    heartbeat_s: float | None = None
    armed: bool = False
    custom_mode: int | None = None
    position_ned_m: tuple[float, float, float] | None = None
    velocity_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    position_s: float | None = None
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_ned_rad: float = 0.0
    battery_fraction: float | None = None
    battery_from_status: bool = False
    voltage_scale: tuple[float, float, float, float] | None = None
    """(critical V, low V, critical fraction, low fraction): how a voltage-only
    battery reading becomes a fraction; None: it stays unknown."""
    voltage_v: float | None = None
    ekf_flags: int = 0
    gps_fix: int = 0
    landed_state: int = ap.MAV_LANDED_STATE_UNDEFINED
    sensors: tuple[int, int, int] | None = None
    """SYS_STATUS: present, enabled and healthy bits."""
    sensor_names: dict[int, str] = field(default_factory=dict)
    """SYS_STATUS bit -> name (MAV_SYS_STATUS_SENSOR, from the link's dialect)."""
    home_up_m: float = 0.0
    """Home's height above the EKF origin [m] (HOME_POSITION's -z)."""
    origin_from_gps: bool = False
    """The frame came from GPS_GLOBAL_ORIGIN (HOME_POSITION no longer moves it)."""

    def __post_init__(self) -> None:
        if self.mission_origin_deg is not None:
            self.frame = None  # unknown until the autopilot tells its EKF origin

    def handle(self, msg: Any, now_s: float) -> None:
        """Fold one message from the autopilot in (others are ignored)."""
        kind = msg.get_type()
        handler = _HANDLERS.get(kind)
        if handler is not None:
            handler(self, msg, now_s)

    def _heartbeat(self, msg: Any, now_s: float) -> None:
        self.heartbeat_s = now_s
        self.armed = bool(int(msg.base_mode) & ap.MAV_MODE_FLAG_SAFETY_ARMED)
        self.custom_mode = int(msg.custom_mode)

    def _local_position(self, msg: Any, now_s: float) -> None:
        position = (float(msg.x), float(msg.y), float(msg.z))
        velocity = (float(msg.vx), float(msg.vy), float(msg.vz))
        if all(math.isfinite(v) for v in (*position, *velocity)):
            self.position_ned_m = position
            self.velocity_ned_mps = velocity
            self.position_s = now_s

    def _attitude(self, msg: Any, now_s: float) -> None:
        del now_s
        values = (float(msg.roll), float(msg.pitch), float(msg.yaw))
        if all(math.isfinite(v) for v in values):
            self.roll_rad, self.pitch_rad, self.yaw_ned_rad = values

    def _battery(self, percent: int) -> float | None:
        if percent >= 0:
            return min(percent, 100) / 100.0
        return self._battery_from_voltage()

    def _battery_from_voltage(self) -> float | None:
        scale, volts = self.voltage_scale, self.voltage_v
        if scale is None or volts is None:
            return None
        critical_v, low_v, critical, low = scale
        slope = (low - critical) / (low_v - critical_v)
        return min(max(critical + (volts - critical_v) * slope, 0.0), 1.0)

    def _battery_status(self, msg: Any, now_s: float) -> None:
        del now_s
        self.battery_fraction = self._battery(int(msg.battery_remaining))
        self.battery_from_status = True

    def _sys_status(self, msg: Any, now_s: float) -> None:
        del now_s
        self.sensors = (
            int(msg.onboard_control_sensors_present),
            int(msg.onboard_control_sensors_enabled),
            int(msg.onboard_control_sensors_health),
        )
        millivolts = int(msg.voltage_battery)
        self.voltage_v = None if millivolts in (0, 0xFFFF) else millivolts / 1000.0
        if not self.battery_from_status or self.battery_fraction is None:
            self.battery_fraction = self._battery(int(msg.battery_remaining))

    def _ekf(self, msg: Any, now_s: float) -> None:
        del now_s
        self.ekf_flags = int(msg.flags)

    def _gps(self, msg: Any, now_s: float) -> None:
        del now_s
        self.gps_fix = int(msg.fix_type)

    def _extended(self, msg: Any, now_s: float) -> None:
        del now_s
        self.landed_state = int(msg.landed_state)

    def _set_origin(self, lat_deg: float, lon_deg: float, source: str) -> None:
        if self.mission_origin_deg is None:
            return
        offset = geodetic_offset_enu_m(lat_deg, lon_deg, *self.mission_origin_deg)
        frame = MissionFrame(offset)
        if frame != self.frame:
            _log.info(
                "EKF origin (%s) at (%.2f, %.2f) m in the mission frame",
                source,
                *offset,
            )
        self.frame = frame

    def _gps_origin(self, msg: Any, now_s: float) -> None:
        del now_s
        self._set_origin(msg.latitude * _E7, msg.longitude * _E7, "GPS_GLOBAL_ORIGIN")
        self.origin_from_gps = self.mission_origin_deg is not None

    def _home(self, msg: Any, now_s: float) -> None:
        del now_s
        if math.isfinite(float(msg.z)):
            self.home_up_m = -float(msg.z)
        if self.mission_origin_deg is None or self.origin_from_gps:
            return
        home_e, home_n = geodetic_offset_enu_m(
            msg.latitude * _E7, msg.longitude * _E7, *self.mission_origin_deg
        )
        # Home's WGS84 place less its place in the EKF frame: the EKF origin.
        local_e, local_n, _ = ned_to_enu((float(msg.x), float(msg.y), float(msg.z)))
        frame = MissionFrame((home_e - local_e, home_n - local_n))
        if self.frame is None:
            _log.info(
                "EKF origin (HOME_POSITION) at (%.2f, %.2f) m", *frame.origin_enu_m
            )
        self.frame = frame

    # ------------------------------------------------------------ the reading

    def link_ok(self, now_s: float, timeout_s: float) -> bool:
        """The autopilot's heartbeat is current."""
        return self.heartbeat_s is not None and now_s - self.heartbeat_s <= timeout_s

    @property
    def mode_name(self) -> str | None:
        return None if self.custom_mode is None else ap.mode_name(self.custom_mode)

    def _ekf_position_ok(self) -> bool:
        flags = self.ekf_flags
        return (
            flags & ap.EKF_POSITION_NEEDED == ap.EKF_POSITION_NEEDED
            and not flags & ap.EKF_POSITION_BAD
        )

    def _prearm_ok(self) -> bool | None:
        if self.sensors is None or not self.sensors[0] & ap.SYS_STATUS_PREARM_CHECK:
            return None
        return bool(self.sensors[2] & ap.SYS_STATUS_PREARM_CHECK)

    def _unhealthy(self) -> tuple[str, ...]:
        """Enabled, present, not healthy (the pre-arm bit apart)."""
        if self.sensors is None:
            return ()
        present, enabled, health = self.sensors
        bad = present & enabled & ~health & ~ap.SYS_STATUS_PREARM_CHECK
        names = []
        for bit in range(32):
            if bad >> bit & 1:
                name = self.sensor_names.get(1 << bit, f"BIT_{bit}")
                names.append(
                    name.removeprefix("MAV_SYS_STATUS_SENSOR_").removeprefix(
                        "MAV_SYS_STATUS_"
                    )
                )
        return tuple(names)

    def reading(self, now_s: float, link_timeout_s: float) -> VehicleReading:
        """The agent's reading now (mission frame, ENU)."""
        frame = self.frame
        position_ned = self.position_ned_m
        if position_ned is None or frame is None:
            position_enu = (math.nan, math.nan, math.nan)
            height_m = 0.0
            if position_ned is not None:
                height_m = -position_ned[2] - self.home_up_m
                position_enu = (math.nan, math.nan, height_m)
        else:
            east, north, up = frame.position_enu_m(position_ned)
            height_m = up - self.home_up_m
            position_enu = (east, north, height_m)
        age_s = math.inf if self.position_s is None else now_s - self.position_s
        velocity_enu = ned_to_enu(self.velocity_ned_mps)
        if self.landed_state != ap.MAV_LANDED_STATE_UNDEFINED:
            on_ground = self.landed_state == ap.MAV_LANDED_STATE_ON_GROUND
        else:
            on_ground = not self.armed or (
                abs(height_m) < 0.2 and abs(velocity_enu[2]) < 0.2
            )
        valid = (
            frame is not None
            and position_ned is not None
            and self._ekf_position_ok()
            and self.gps_fix >= ap.GPS_FIX_TYPE_3D
        )
        return VehicleReading(
            position_enu_m=position_enu,
            velocity_enu_mps=velocity_enu,
            yaw_enu_rad=yaw_ned_to_enu(self.yaw_ned_rad),
            roll_rad=self.roll_rad,
            pitch_rad=self.pitch_rad,
            on_ground=on_ground,
            battery_fraction=self.battery_fraction,
            position_valid=valid,
            armed=self.armed if self.heartbeat_s is not None else None,
            autopilot_mode=self.mode_name,
            link_ok=self.link_ok(now_s, link_timeout_s),
            age_s=age_s,
            prearm_ok=self._prearm_ok(),
            sensors_unhealthy=self._unhealthy(),
        )


_HANDLERS = {
    "HEARTBEAT": Telemetry._heartbeat,
    "LOCAL_POSITION_NED": Telemetry._local_position,
    "ATTITUDE": Telemetry._attitude,
    "SYS_STATUS": Telemetry._sys_status,
    "BATTERY_STATUS": Telemetry._battery_status,
    "EKF_STATUS_REPORT": Telemetry._ekf,
    "GPS_RAW_INT": Telemetry._gps,
    "EXTENDED_SYS_STATE": Telemetry._extended,
    "GPS_GLOBAL_ORIGIN": Telemetry._gps_origin,
    "HOME_POSITION": Telemetry._home,
}
