"""The MAVLink backend: the agent flying an ArduPilot autopilot (ArduCopter 4.x).

``MavlinkBackend`` is a ``VehicleBackend`` and the vehicle's ``Autopilot``:

- it reads the vehicle from the autopilot's telemetry (``telemetry``), mapped into
  the mission frame (``frames``: the one place NED meets ENU);
- it sends the agent's command every tick, as ArduCopter's GUIDED mode takes it:
  ``velocity`` (the default) as SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED
  with the velocity-only type mask (3527, or 1479 with a yaw rate), all three axes
  set; ``attitude`` as SET_ATTITUDE_TARGET (quaternion and normalised thrust, all
  three body rates ignored: ArduCopter takes the rates all or none, and drops a
  target that gives only the yaw rate), the PID's yaw rate integrated into the
  quaternion's heading; it needs ``GUID_OPTIONS`` bit 3 so that ArduCopter reads
  the thrust as thrust (``check_configuration`` refuses to fly without it).
  Targets are sent only while the autopilot is in GUIDED; resent every tick, they
  outlast ArduCopter's 3 s guided timeout;
- its heartbeat means "this agent is healthy and in control": it goes out at 1 Hz
  from the agent's loop thread (``report_in_control``) only while the agent hears
  the autopilot and its ticks succeed, so a stalled loop, a failing tick or a
  one-way link stops it, and ArduCopter's GCS failsafe (``FS_GCS_ENABLE`` with
  ``MAV_GCS_SYSID``/``SYSID_MYGCS`` set to the agent's system id) lands the vehicle;
- the manoeuvres are COMMAND_LONGs with acks and retries (``link``): GUIDED,
  arm, MAV_CMD_NAV_TAKEOFF (param7: height above home), LAND and RTL modes, and
  the forced disarm (param2 21196) of the operator's kill.
"""

import logging
import math
import time
from collections.abc import Callable

from vehicle_agent.backends.base import Autopilot, CommandResult
from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink import audit
from vehicle_agent.backends.mavlink.frames import (
    MissionFrame,
    enu_to_ned,
    euler_to_quaternion,
    yaw_enu_to_ned,
)
from vehicle_agent.backends.mavlink.link import LinkConfig, MavlinkLink
from vehicle_agent.backends.mavlink.telemetry import Telemetry
from vehicle_agent.control import wrap_angle_rad
from vehicle_agent.vehicle import (
    AttitudeCommand,
    ControlCommand,
    ControlInterface,
    VehicleReading,
    VelocityCommand,
)

__all__ = ["LinkConfig", "MavlinkBackend"]

_log = logging.getLogger(__name__)

YAW_P_PER_S = 1.5
"""Velocity interface: yaw rate per radian of heading error [1/s]."""
MAX_YAW_RATE_RADPS = 1.0
"""Velocity interface: the yaw-rate target's clamp [rad/s]."""
HEADING_RESTART_S = 0.5
"""Attitude interface: a pause in the targets longer than this restarts the
heading target at the measured heading [s]."""
MAX_HEADING_LEAD_RAD = 0.5
"""Attitude interface: the heading target's furthest lead over the measured [rad]."""


class MavlinkBackend:
    """One ArduCopter over MAVLink; see the module docstring.

    Args:
        link_config: how to reach the autopilot.
        interface: the control interface the agent flies it with.
        mission_origin_deg: the mission's WGS84 origin (latitude, longitude); the
            EKF origin's place in the mission frame then comes from the autopilot.
            None: the EKF frame is the mission frame shifted by ``origin_enu_m``.
        origin_enu_m: the EKF origin in the mission frame [m], without a mission
            origin.
        clock: monotonic seconds.
        accept_autopilot_params: fly although the parameter audit refuses (its
            reasons are logged as warnings).
        max_height_m: the agent's ceiling, which RTL_ALT must not exceed [m].
        battery_fractions: the agent's critical and low battery fractions, which
            a voltage-only battery reading at the autopilot's BATT_CRT_VOLT and
            BATT_LOW_VOLT becomes.
    """

    def __init__(
        self,
        link_config: LinkConfig,
        interface: ControlInterface = ControlInterface.VELOCITY,
        *,
        mission_origin_deg: tuple[float, float] | None = None,
        origin_enu_m: tuple[float, float] = (0.0, 0.0),
        clock: Callable[[], float] = time.monotonic,
        accept_autopilot_params: bool = False,
        max_height_m: float = 30.0,
        battery_fractions: tuple[float, float] = (0.12, 0.25),
    ) -> None:
        self._battery_fractions = battery_fractions
        self._interface = interface
        self._accept_params = accept_autopilot_params
        self._max_height_m = max_height_m
        self._audited = False
        self._clock = clock
        self._in_control = True
        self._heading_target_ned_rad: float | None = None
        """The attitude interface's heading, the yaw rate integrated [rad]."""
        self._heading_target_s = -math.inf
        self._telemetry = Telemetry(mission_origin_deg, MissionFrame(origin_enu_m))
        self.link = MavlinkLink(link_config, self._telemetry, clock)
        self._last_reading: VehicleReading | None = None

    # ------------------------------------------------------------- lifecycle

    def start(self, wait_s: float) -> bool:
        """Start the link and wait up to ``wait_s`` for the autopilot's heartbeat."""
        self.link.start()
        return self.link.wait_for_autopilot(wait_s)

    def close(self) -> None:
        self.link.close()

    def hover_throttle(self) -> float | None:
        """The autopilot's learned hover throttle (``MOT_THST_HOVER``), for the
        attitude interface's PID, whose own default is the Pelican's; None when it
        does not answer or the value is out of (0.1, 0.9)."""
        value = self.link.read_param("MOT_THST_HOVER")
        if value is None or not 0.1 < value < 0.9:
            return None
        return float(value)

    def check_configuration(self, agent_system_id: int) -> str | None:
        """Why the autopilot's parameters do not let this agent fly, or None
        (``audit``: every reason, joined; warnings are logged). Run at start-up and
        again before the first arming; ``accept_autopilot_params`` logs the
        refusals as warnings instead."""
        values: dict[str, float | None] = {}
        for name in audit.PARAMETERS:
            if name in ap.GCS_SYSID_PARAMS[1:] and any(
                values.get(newer) is not None for newer in ap.GCS_SYSID_PARAMS
            ):
                continue  # the 4.7 name answered: the older one is not asked for
            values[name] = self.link.read_param(name)
        verdict = audit.audit(
            values,
            agent_system_id,
            self._interface is ControlInterface.ATTITUDE,
            self._max_height_m,
        )
        for warning in verdict.warnings:
            _log.warning("autopilot parameters: %s", warning)
        thresholds = audit.voltage_thresholds(values)
        if thresholds is not None:
            critical_v, low_v = thresholds
            critical, low = self._battery_fractions
            self._telemetry.voltage_scale = (critical_v, low_v, critical, low)
        if not verdict.refusals:
            self._audited = True
            return None
        reasons = "; ".join(verdict.refusals)
        if self._accept_params:
            _log.warning("autopilot parameters accepted by the operator: %s", reasons)
            self._audited = True
            return None
        return f"{reasons} (or start with --accept-autopilot-params)"

    # ---------------------------------------------------------- the backend

    @property
    def interface(self) -> ControlInterface:
        return self._interface

    @property
    def autopilot(self) -> Autopilot | None:
        return self

    def read(self) -> VehicleReading:
        reading = self.link.reading()
        self._last_reading = reading
        return reading

    def send(self, command: ControlCommand | None) -> None:
        reading = self._last_reading
        target = self.link.target_system
        if (
            command is None
            or target is None
            or reading is None
            or not reading.link_ok
            or reading.autopilot_mode != ap.CopterMode.GUIDED.name
        ):
            return
        boot_ms = self.link.boot_ms()
        if isinstance(command, VelocityCommand):
            self._send_velocity(command, reading, target, boot_ms)
        else:
            self._send_attitude(command, reading, target, boot_ms)

    def _send_velocity(
        self,
        command: VelocityCommand,
        reading: VehicleReading,
        target: int,
        boot_ms: int,
    ) -> None:
        vx, vy, vz = enu_to_ned(command.velocity_enu_mps)
        if not all(math.isfinite(v) for v in (vx, vy, vz)):
            vx = vy = vz = 0.0
        yaw_rate_ned = 0.0
        mask = ap.VELOCITY_ONLY_MASK
        if command.yaw_enu_rad is not None and math.isfinite(command.yaw_enu_rad):
            error = wrap_angle_rad(command.yaw_enu_rad - reading.yaw_enu_rad)
            rate_enu = min(
                max(YAW_P_PER_S * error, -MAX_YAW_RATE_RADPS), MAX_YAW_RATE_RADPS
            )
            yaw_rate_ned = -rate_enu
            mask = ap.VELOCITY_YAW_RATE_MASK
        self.link.send(
            lambda mav: mav.set_position_target_local_ned_encode(
                boot_ms,
                target,
                ap.MAV_COMP_ID_AUTOPILOT1,
                ap.MAV_FRAME_LOCAL_NED,
                mask,
                0.0,
                0.0,
                0.0,
                vx,
                vy,
                vz,
                0.0,
                0.0,
                0.0,
                0.0,
                yaw_rate_ned,
            )
        )

    def _send_attitude(
        self,
        command: AttitudeCommand,
        reading: VehicleReading,
        target: int,
        boot_ms: int,
    ) -> None:
        # The model's convention is aviation's: negative pitch noses down (forward),
        # positive roll right, positive yaw rate clockwise seen from above (NED).
        yaw_ned = self._heading_target(reading, command)
        q = euler_to_quaternion(command.roll_rad, command.pitch_rad, yaw_ned)
        thrust = min(max(command.throttle, 0.0), 1.0)
        self.link.send(
            lambda mav: mav.set_attitude_target_encode(
                boot_ms,
                target,
                ap.MAV_COMP_ID_AUTOPILOT1,
                ap.ATTITUDE_BODY_RATES_IGNORE,
                q,
                0.0,
                0.0,
                0.0,
                thrust,
            )
        )

    def _heading_target(
        self, reading: VehicleReading, command: AttitudeCommand
    ) -> float:
        """The quaternion's heading [rad, NED]: ArduCopter flies the quaternion's
        yaw when the body rates are ignored. The PID's own heading reference when
        it gives one (its yaw rate integrated instead, on top of ArduCopter's
        heading loop, oscillated by 20 degrees); else the yaw rate integrated from
        tick to tick, restarting at the measured heading after a pause. Never more
        than MAX_HEADING_LEAD_RAD ahead of the measured heading."""
        now_s = self._clock()
        measured = yaw_enu_to_ned(reading.yaw_enu_rad)
        heading = self._heading_target_ned_rad
        dt_s = now_s - self._heading_target_s
        if command.heading_enu_rad is not None and math.isfinite(
            command.heading_enu_rad
        ):
            heading = yaw_enu_to_ned(command.heading_enu_rad)
        elif heading is None or not 0.0 <= dt_s <= HEADING_RESTART_S:
            heading = measured
        elif math.isfinite(command.yaw_rate_rad_s):
            heading += command.yaw_rate_rad_s * dt_s
        lead = wrap_angle_rad(heading - measured)
        lead = min(max(lead, -MAX_HEADING_LEAD_RAD), MAX_HEADING_LEAD_RAD)
        heading = wrap_angle_rad(measured + lead)
        self._heading_target_ned_rad = heading
        self._heading_target_s = now_s
        return heading

    # ---------------------------------------------------------- the autopilot

    def _set_mode(self, mode: ap.CopterMode) -> CommandResult:
        result = self.link.command(
            ap.MAV_CMD_DO_SET_MODE,
            (ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(mode)),
            f"mode {mode.name}",
        )
        if result.accepted:
            self.link.expect(custom_mode=int(mode))
        return result

    def _arm_disarm(self, arm: bool, force: bool, label: str) -> CommandResult:
        params = (1.0 if arm else 0.0, ap.FORCE_ARM_DISARM if force else 0.0)
        result = self.link.command(ap.MAV_CMD_COMPONENT_ARM_DISARM, params, label)
        if result.accepted:
            self.link.expect(armed=arm)
        return result

    def guided(self) -> CommandResult:
        return self._set_mode(ap.CopterMode.GUIDED)

    def arm(self) -> CommandResult:
        if not self._audited:
            refusal = self.check_configuration(self.link.config.system_id)
            if refusal is not None:
                return CommandResult(False, f"autopilot parameters: {refusal}")
        if self.link.reading().autopilot_mode != ap.CopterMode.GUIDED.name:
            result = self.guided()
            if not result.accepted:
                return result
        return self._arm_disarm(True, False, "arm")

    def disarm(self) -> CommandResult:
        return self._arm_disarm(False, False, "disarm")

    def takeoff(self, height_m: float) -> CommandResult:
        reading = self.link.reading()
        if not reading.armed:
            result = self.arm()
            if not result.accepted:
                return result
        elif reading.autopilot_mode != ap.CopterMode.GUIDED.name:
            result = self.guided()
            if not result.accepted:
                return result
        return self.link.command(
            ap.MAV_CMD_NAV_TAKEOFF,
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, height_m),
            f"take-off to {height_m:.1f} m",
        )

    def land(self) -> CommandResult:
        return self._set_mode(ap.CopterMode.LAND)

    def return_to_launch(self) -> CommandResult:
        return self._set_mode(ap.CopterMode.RTL)

    def kill(self) -> CommandResult:
        """The forced disarm, sent at once ahead of any manoeuvre in flight."""
        params = (0.0, ap.FORCE_ARM_DISARM)
        result = self.link.command_now(
            ap.MAV_CMD_COMPONENT_ARM_DISARM, params, "forced disarm"
        )
        if result.accepted:
            self.link.expect(armed=False)
        return result

    def set_fence(self, radius_m: float, ceiling_m: float) -> CommandResult:
        """ArduCopter's own fence, a circle of ``radius_m`` around home under
        ``ceiling_m`` above it, landing on a breach: set, read back and verified
        (FENCE_ENABLE last). Raised to ArduCopter's minimums (30 m, 10 m)."""
        wanted = (
            ("FENCE_TYPE", float(ap.FENCE_TYPE_ALT_MAX_CIRCLE)),
            ("FENCE_RADIUS", max(radius_m, ap.FENCE_RADIUS_MIN_M)),
            ("FENCE_ALT_MAX", max(ceiling_m, ap.FENCE_ALT_MAX_MIN_M)),
            ("FENCE_ACTION", float(ap.FENCE_ACTION_LAND)),
            ("FENCE_ENABLE", 1.0),
        )
        for name, value in wanted:
            held = self.link.set_param(name, value)
            if held is None or abs(held - value) > max(0.01, 1e-3 * abs(value)):
                got = "no answer" if held is None else f"{held:g}"
                return CommandResult(
                    False, f"autopilot fence: {name} set to {value:g}, read {got}"
                )
        summary = ", ".join(f"{name} {value:g}" for name, value in wanted)
        _log.info("autopilot fence set and verified: %s", summary)
        return CommandResult(True, f"autopilot fence: {summary}")

    def take_status_texts(self) -> list[str]:
        return self.link.take_status_texts()

    def report_in_control(self, in_control: bool) -> None:
        """Our heartbeat at 1 Hz while the agent is in control, none otherwise: the
        autopilot's GCS failsafe (FS_GCS_ENABLE, FS_GCS_TIMEOUT) then acts."""
        if in_control != self._in_control:
            self._in_control = in_control
            if in_control:
                _log.info("in control: heartbeat to the autopilot resumed")
            else:
                _log.warning(
                    "not in control (autopilot unheard or ticks failing): heartbeat "
                    "stopped, the autopilot's GCS failsafe will act"
                )
        if in_control:
            self.link.heartbeat_if_due()
