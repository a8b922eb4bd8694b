"""One simulated ArduCopter: flight modes, arming, take-off, guided targets, failsafes.

:class:`CopterAutopilot` is the vehicle's brain without its radio: the MAVLink
endpoint (:mod:`simulator.sitl.endpoint`) turns messages into calls of its command
methods and reads its state back for telemetry, and the SITL loop calls
:meth:`CopterAutopilot.update` once per control period to get the attitude command
for the Pelican model. Every time is the simulation's clock (seconds), passed in,
so a sped-up simulation keeps the autopilot's timeouts honest.

The behaviour follows ArduCopter 4.x where the brief asks for it:

- arming runs the pre-arm checks (GPS 3D fix, EKF position estimate, an armable
  mode) unless forced with ArduPilot's magic 21196, answers FAILED with a
  ``PreArm:``/``Arm:`` STATUSTEXT; disarming in flight needs the force too;
- MAV_CMD_NAV_TAKEOFF only armed, landed and in GUIDED, to a height above home;
- GUIDED velocity targets stop the vehicle (zero velocity, then hold) when none has
  come for ``guided_velocity_timeout_s``, attitude targets level it (zero climb
  rate) after ``guided_attitude_timeout_s``: both 3 s, ArduCopter 4.1+'s
  ``GUID_TIMEOUT`` (``ModeGuided::get_timeout_ms``);
- SET_ATTITUDE_TARGET's thrust is a climb rate (0.5 holds height) unless
  ``GUID_OPTIONS`` bit 3 makes it collective thrust, applied directly as the
  throttle; a positive climb rate or thrust takes a landed vehicle off, and after
  the timeout the vehicle levels and holds its height on the climb-rate
  controller (``ModeGuided::angle_control_run``);
- the ground-station failsafe (``FS_GCS_ENABLE``: land or RTL): once a heartbeat
  from system ``SYSID_MYGCS`` has been seen (of any MAV_TYPE; no other system
  counts, ``GCS_MAVLINK::handle_heartbeat``), ``FS_GCS_TIMEOUT`` without one while
  armed lands the vehicle or returns it (or disarms it if it is on the ground);
- LAND descends at ``LAND_SPEED`` below ``LAND_ALT_LOW`` and disarms once the land
  detector says it is down (at once if it already was, ``ModeLand::gps_run``);
  RTL climbs to ``RTL_ALT``, returns home and lands; an armed vehicle left on the
  ground disarms after ``DISARM_DELAY``.

:meth:`CopterAutopilot.reconfigure` changes the parameters at run time (PARAM_SET).

STABILIZE has no pilot here: the simulated sticks are centred (level attitude,
mid throttle, which ArduCopter maps to the hover throttle), idle on the ground.

Pure: no sockets, no pymavlink; imports the simulator and its SITL siblings only.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import replace

from simulator.params import PelicanParams
from simulator.sitl.config import AutopilotConfig, GcsFailsafeAction
from simulator.sitl.control import FlightController, NavEstimate, Vec3
from simulator.sitl.estimate import GpsFix, SensorBoot
from simulator.sitl.modes import MODE_TRAITS, CopterMode, mode_from_number
from simulator.sitl.setpoints import AttitudeTarget, VelocityTarget
from simulator.sitl.wire import MavResult, Severity, StatusText, SystemStatus
from simulator.vehicle import AttitudeCommand

__all__ = ["CopterAutopilot"]

_log = logging.getLogger(__name__)


LAND_WITH_DELAY_S = 4.0
"""ArduCopter's LAND_WITH_DELAY_MS: a failsafe's landing pauses this long first."""


class _Guidance(enum.Enum):
    """What the vehicle is doing inside its mode."""

    GROUND = "ground"
    HOLD = "hold"
    TAKEOFF = "takeoff"
    VELOCITY = "velocity"
    ATTITUDE = "attitude"
    LAND = "land"
    RTL_CLIMB = "rtl_climb"
    RTL_RETURN = "rtl_return"
    MANUAL = "manual"


class CopterAutopilot:
    """The simulated ArduCopter of one vehicle.

    Args:
        params: the airframe (for the flight controller).
        config: autopilot parameters.
        boot: GPS and EKF readiness over time.
        now_s: sim time at boot [s].
        name: how log lines name the vehicle.
    """

    def __init__(
        self,
        params: PelicanParams,
        config: AutopilotConfig,
        boot: SensorBoot,
        now_s: float,
        name: str = "vehicle",
    ) -> None:
        self._name = name
        self._params = params
        self._cfg = config
        self._boot = boot
        self._ctl = FlightController(params, config.gains, config.limits)
        self._mode = CopterMode.STABILIZE
        self._armed = False
        self._landed = True
        self._guidance = _Guidance.GROUND
        self._texts: list[StatusText] = []
        self._est: NavEstimate | None = None
        self._now_s = now_s
        self._home: Vec3 | None = None
        self._home_changes = 0
        self._ground_since_s: float | None = now_s
        self._armed_landed_since_s = now_s
        self._yaw_hold_ned_rad: float | None = None
        self._takeoff_height_m = 0.0
        self._hold_point: Vec3 = (0.0, 0.0, 0.0)
        self._velocity_target: VelocityTarget | None = None
        self._velocity_target_s = -math.inf
        self._attitude_target: AttitudeTarget | None = None
        self._attitude_target_s = -math.inf
        self._attitude_thrust = False
        self._gcs_seen = False
        self._gcs_last_s = -math.inf
        self._gcs_failsafe = False
        self._land_pause_until_s = -math.inf
        """A failsafe's LAND holds until then before descending [s]."""
        self._fence_breached = False
        self._origin: Vec3 | None = None

    # ---------------------------------------------------------------- read-outs
    @property
    def config(self) -> AutopilotConfig:
        """The parameters in force."""
        return self._cfg

    def reconfigure(self, config: AutopilotConfig) -> None:
        """Put new parameters in force (a PARAM_SET); timeouts and the failsafe
        use them from the next update. The flight controller keeps its limits
        and gains."""
        self._cfg = config

    @property
    def mode(self) -> CopterMode:
        """The flight mode."""
        return self._mode

    @property
    def armed(self) -> bool:
        """The motors are armed."""
        return self._armed

    @property
    def landed(self) -> bool:
        """The land detector says the vehicle is on the ground (``land_complete``)."""
        return self._landed

    @property
    def gcs_failsafe_active(self) -> bool:
        """The ground-station failsafe has fired and no GCS has come back since."""
        return self._gcs_failsafe

    @property
    def ekf_origin_enu_m(self) -> Vec3 | None:
        """The EKF origin in the vehicle's raw (start-point) frame [m, ENU];
        None until the EKF has a position."""
        return self._origin

    def _local(self, estimate: NavEstimate) -> NavEstimate:
        if self._origin is None:
            return estimate
        p, o = estimate.position_enu_m, self._origin
        return replace(estimate, position_enu_m=(p[0] - o[0], p[1] - o[1], p[2] - o[2]))

    @property
    def home_enu_m(self) -> Vec3 | None:
        """Home in the local frame [m, ENU], None until the EKF has a position."""
        return self._home

    @property
    def home_changes(self) -> int:
        """Counts the times home was set, so the link knows when to announce it."""
        return self._home_changes

    @property
    def estimate(self) -> NavEstimate | None:
        """The estimate of the last update, relative to the EKF origin."""
        return self._est

    @property
    def system_status(self) -> int:
        """MAV_STATE for the HEARTBEAT."""
        if self._gcs_failsafe and self._armed:
            return SystemStatus.CRITICAL
        return SystemStatus.ACTIVE if self._armed else SystemStatus.STANDBY

    def _has_fix(self) -> bool:
        return self._est is not None and self._est.position_valid

    def gps_fix(self, now_s: float) -> GpsFix:
        """GPS fix type at ``now_s``: the boot delay, and a fix delivered."""
        fix = self._boot.gps_fix(now_s)
        if fix == GpsFix.FIX_3D and not self._has_fix():
            return GpsFix.NO_FIX
        return fix

    def satellites(self, now_s: float) -> int:
        """Satellites in use at ``now_s``."""
        return self._boot.satellites(now_s)

    def ekf_ready(self, now_s: float) -> bool:
        """The EKF has an absolute position at ``now_s``."""
        return self._boot.ekf_ready(now_s) and self._has_fix()

    def prearm_failure(self, now_s: float) -> str | None:
        """The first failing pre-arm check (the STATUSTEXT's words), or None."""
        fix = self.gps_fix(now_s)
        if fix == GpsFix.NO_GPS:
            return "PreArm: GPS 1: was not found"
        if fix < GpsFix.FIX_3D:
            return "PreArm: GPS 1: Bad fix"
        if not self.ekf_ready(now_s):
            return "PreArm: Need Position Estimate"
        return None

    def take_status_texts(self) -> list[StatusText]:
        """The STATUSTEXTs queued since the last call, oldest first."""
        texts, self._texts = self._texts, []
        return texts

    def _say(self, severity: Severity, text: str) -> None:
        _log.info("%s: %s", self._name, text)
        self._texts.append(StatusText(severity, text))

    # ---------------------------------------------------------------- commands
    def arm(self, now_s: float, force: bool = False) -> MavResult:
        """MAV_CMD_COMPONENT_ARM_DISARM with param1 = 1."""
        if self._armed:
            return MavResult.ACCEPTED
        if not force:
            reason = self.prearm_failure(now_s)
            if reason is None and not MODE_TRAITS[self._mode].allows_arming:
                reason = "Arm: Mode not armable"
            if reason is not None:
                self._say(Severity.CRITICAL, reason)
                return MavResult.FAILED
        self._armed = True
        self._armed_landed_since_s = now_s
        if self._est is not None and self.ekf_ready(now_s):
            self._set_home(self._est.position_enu_m)
        self._say(Severity.INFO, "Arming motors")
        return MavResult.ACCEPTED

    def disarm(self, now_s: float, force: bool = False) -> MavResult:
        """MAV_CMD_COMPONENT_ARM_DISARM with param1 = 0."""
        del now_s
        if not self._armed:
            return MavResult.ACCEPTED
        if not force and not self._landed:
            return MavResult.FAILED
        self._disarm_now()
        return MavResult.ACCEPTED

    def _disarm_now(self) -> None:
        self._armed = False
        self._guidance = _Guidance.GROUND if self._landed else _Guidance.MANUAL
        self._say(Severity.INFO, "Disarming motors")

    def set_mode(self, number: int | float, now_s: float) -> MavResult:
        """SET_MODE or MAV_CMD_DO_SET_MODE with the custom-mode flag set."""
        mode = mode_from_number(number)
        if mode is None:
            return MavResult.FAILED
        if mode == self._mode:
            return MavResult.ACCEPTED
        if MODE_TRAITS[mode].requires_position and not self.ekf_ready(now_s):
            self._say(
                Severity.WARNING,
                f"Mode change to {mode.name} failed: requires position",
            )
            return MavResult.FAILED
        if mode == CopterMode.RTL and self._home is None:
            return MavResult.FAILED
        self._enter(mode)
        return MavResult.ACCEPTED

    def _enter(self, mode: CopterMode) -> None:
        self._mode = mode
        self._land_pause_until_s = -math.inf
        self._velocity_target = None
        self._attitude_target = None
        est = self._est
        if est is not None:
            self._ctl.reset(est, keep_velocity=not self._landed)
            self._yaw_hold_ned_rad = est.yaw_ned_rad
            self._hold_point = est.position_enu_m
        if not self._armed or self._landed:
            self._guidance = _Guidance.GROUND
        elif mode == CopterMode.LAND:
            self._guidance = _Guidance.LAND
        elif mode == CopterMode.RTL:
            self._guidance = _Guidance.RTL_CLIMB
        elif mode == CopterMode.STABILIZE:
            self._guidance = _Guidance.MANUAL
        else:
            self._guidance = _Guidance.HOLD

    def takeoff(self, height_m: float, now_s: float) -> MavResult:
        """MAV_CMD_NAV_TAKEOFF: climb to ``height_m`` above home (param7)."""
        del now_s
        traits = MODE_TRAITS[self._mode]
        est = self._est
        if (
            not traits.allows_takeoff
            or not self._armed
            or not self._landed
            or est is None
            or not math.isfinite(height_m)
        ):
            return MavResult.FAILED
        home_up = self._home[2] if self._home is not None else 0.0
        if (
            height_m <= est.position_enu_m[2] - home_up
            or height_m > self._cfg.max_altitude_m
        ):
            return MavResult.FAILED
        self._ctl.reset(est)
        self._landed = False
        self._ground_since_s = None
        self._guidance = _Guidance.TAKEOFF
        self._hold_point = est.position_enu_m
        self._takeoff_height_m = home_up + height_m
        self._yaw_hold_ned_rad = est.yaw_ned_rad
        self._say(Severity.INFO, f"Takeoff to {height_m:.1f} m")
        return MavResult.ACCEPTED

    def velocity_target(self, target: VelocityTarget, now_s: float) -> bool:
        """A decoded SET_POSITION_TARGET_LOCAL_NED; True if it was taken."""
        if not MODE_TRAITS[self._mode].accepts_targets or not self._armed:
            return False
        self._velocity_target = target
        self._velocity_target_s = now_s
        if self._landed:
            # ArduCopter's guided velocity control keeps a landed vehicle on the
            # ground: flying needs a take-off first.
            return True
        if self._guidance != _Guidance.VELOCITY and self._est is not None:
            if self._guidance == _Guidance.ATTITUDE:
                self._ctl.reset(self._est, keep_velocity=True)
            self._guidance = _Guidance.VELOCITY
            self._yaw_hold_ned_rad = self._est.yaw_ned_rad
        if target.yaw_ned_rad is not None:
            self._yaw_hold_ned_rad = target.yaw_ned_rad
        return True

    def attitude_target(self, target: AttitudeTarget, now_s: float) -> bool:
        """A decoded SET_ATTITUDE_TARGET; True if it was taken."""
        if not MODE_TRAITS[self._mode].accepts_targets or not self._armed:
            return False
        self._attitude_target = target
        self._attitude_target_s = now_s
        # ArduCopter reads GUID_OPTIONS when the message arrives.
        self._attitude_thrust = self._cfg.thrust_as_thrust
        if self._landed and not self._lifts(target):
            return True
        if self._guidance != _Guidance.ATTITUDE:
            self._guidance = _Guidance.ATTITUDE
            if self._landed and self._est is not None:
                self._ctl.reset(self._est)
            # Positive climb rate or thrust: ArduCopter clears land_complete once
            # the motors have spooled up (at once here).
            self._landed = False
            self._ground_since_s = None
        return True

    def _lifts(self, target: AttitudeTarget) -> bool:
        """The target asks a landed vehicle to take off: a positive thrust (as
        thrust) or a positive climb rate."""
        if self._attitude_thrust:
            return target.thrust > 0.0
        return self._climb_of(target) > 0.0

    def _climb_of(self, target: AttitudeTarget) -> float:
        """ArduCopter's reading of the thrust: a climb rate, 0.5 holds height."""
        lim = self._cfg.limits
        if target.thrust >= 0.5:
            return (target.thrust - 0.5) * 2.0 * lim.climb_mps
        return (target.thrust - 0.5) * 2.0 * lim.descent_mps

    def gcs_heartbeat(self, system_id: int, now_s: float) -> None:
        """A HEARTBEAT from ``system_id`` arrived (of any MAV_TYPE); it counts as
        the ground station's only when ``system_id`` is ``SYSID_MYGCS``."""
        if system_id != self._cfg.gcs_sysid:
            return
        self._gcs_seen = True
        self._gcs_last_s = now_s
        if self._gcs_failsafe:
            self._gcs_failsafe = False
            self._say(Severity.CRITICAL, "GCS Failsafe Cleared")

    # ------------------------------------------------------------------- tick
    def _set_home(self, position_enu_m: Vec3) -> None:
        self._home = position_enu_m
        self._home_changes += 1

    def _check_gcs(self, now_s: float) -> None:
        cfg = self._cfg
        if not (cfg.gcs_failsafe and self._gcs_seen and self._armed):
            return
        if self._gcs_failsafe or now_s - self._gcs_last_s <= cfg.gcs_timeout_s:
            return
        self._gcs_failsafe = True
        self._say(Severity.CRITICAL, "GCS Failsafe")
        if self._landed:
            self._disarm_now()
            return
        if (
            cfg.gcs_failsafe_action == GcsFailsafeAction.RTL
            and self.set_mode(CopterMode.RTL, now_s) == MavResult.ACCEPTED
        ):
            return
        if self._mode != CopterMode.LAND:
            self._enter(CopterMode.LAND)
            # ArduCopter's set_mode_land_with_pause: a failsafe's landing holds
            # LAND_WITH_DELAY_S before it descends (seen on the real SITL: 3.60 m
            # at the switch and still at 4.2 s)
            self._land_pause_until_s = now_s + LAND_WITH_DELAY_S

    @property
    def fence_breached(self) -> bool:
        """The autopilot's own fence is breached (SYS_STATUS's geofence bit)."""
        return self._fence_breached

    def _check_fence(self, est: NavEstimate, now_s: float) -> None:
        """ArduCopter's fence: a ceiling above home and a circle around it; a
        breach in the air lands or returns once, as FENCE_ACTION says."""
        cfg = self._cfg
        home = self._home
        if not (cfg.fence_enabled and self._armed and home is not None):
            self._fence_breached = False
            return
        east, north, up = est.position_enu_m
        above = up - home[2] > cfg.fence_alt_max_m and bool(cfg.fence_type & 1)
        out = math.hypot(east - home[0], north - home[1]) > cfg.fence_radius_m and bool(
            cfg.fence_type & 2
        )
        breached = above or out
        if breached and not self._fence_breached and not self._landed:
            what = "altitude" if above else "circle"
            self._say(Severity.CRITICAL, f"Fence Breach: {what}")
            if cfg.fence_action == 1 and (
                self.set_mode(CopterMode.RTL, now_s) == MavResult.ACCEPTED
            ):
                pass
            elif cfg.fence_action in (1, 2) and self._mode != CopterMode.LAND:
                self._enter(CopterMode.LAND)  # with its pause, as a failsafe's
                self._land_pause_until_s = now_s + LAND_WITH_DELAY_S
        self._fence_breached = breached

    def _update_land_detector(self, est: NavEstimate, now_s: float) -> None:
        if self._guidance in (_Guidance.TAKEOFF, _Guidance.ATTITUDE) and not (
            est.on_ground
        ):
            self._ground_since_s = None
            return
        on_ground = est.on_ground or (
            est.position_enu_m[2] < 0.05 and abs(est.velocity_enu_mps[2]) < 0.2
        )
        if not on_ground:
            self._ground_since_s = None
            self._landed = False
            return
        if self._ground_since_s is None:
            self._ground_since_s = now_s
        if not self._landed and now_s - self._ground_since_s >= self._cfg.land_detect_s:
            self._landed = True
            self._armed_landed_since_s = now_s
            self._guidance = _Guidance.GROUND
            if self._armed and self._mode in (CopterMode.LAND, CopterMode.RTL):
                self._disarm_now()

    def update(
        self, estimate: NavEstimate, now_s: float, dt_s: float
    ) -> AttitudeCommand:
        """Advance the autopilot to ``now_s`` and return the attitude command.

        Args:
            estimate: the vehicle's navigation state, in its start-point frame
                (the autopilot moves it to its EKF origin once it has one).
            now_s: sim time [s].
            dt_s: control period [s].
        """
        self._est = estimate
        self._now_s = now_s
        ready = self.ekf_ready(now_s)
        if ready and self._origin is None:
            # The EKF origin is where the estimate stood when it first had a
            # position, as ArduPilot's: local positions start at (about) zero and
            # the reported lat/lon carry the GPS's own error.
            self._origin = estimate.position_enu_m
            self._say(Severity.INFO, "EKF3 IMU0 is using GPS")
            local = self._local(estimate)
            self._ctl.reset(local, keep_velocity=True)
            self._hold_point = local.position_enu_m
            if self._home is None:
                self._set_home(local.position_enu_m)
        estimate = self._local(estimate)
        self._est = estimate
        if estimate.crashed and self._armed:
            self._say(Severity.CRITICAL, "Crash: Disarming")
            self._disarm_now()
        self._check_gcs(now_s)
        self._check_fence(estimate, now_s)
        self._update_land_detector(estimate, now_s)
        if self._armed and self._landed and self._mode == CopterMode.LAND:
            self._disarm_now()
        if (
            self._armed
            and self._landed
            and self._guidance == _Guidance.GROUND
            and self._cfg.disarm_delay_s > 0.0
            and now_s - self._armed_landed_since_s >= self._cfg.disarm_delay_s
        ):
            self._disarm_now()
        if not self._armed:
            self._ctl.reset(estimate)
            return AttitudeCommand()
        return self._fly(estimate, now_s, dt_s)

    def _fly(self, est: NavEstimate, now_s: float, dt_s: float) -> AttitudeCommand:
        ctl = self._ctl
        g = self._guidance
        yaw = self._yaw_hold_ned_rad
        if g == _Guidance.GROUND:
            ctl.reset(est)
            return AttitudeCommand()
        if g == _Guidance.MANUAL:
            return self._centred_sticks(est)
        if g == _Guidance.TAKEOFF:
            hx, hy, _ = self._hold_point
            target = (hx, hy, self._takeoff_height_m)
            ctl.shape_position(target, dt_s)
            if abs(ctl.reference_position_enu_m[2] - self._takeoff_height_m) < 0.01:
                self._guidance = _Guidance.HOLD
            return ctl.command(est, dt_s, yaw)
        if g == _Guidance.VELOCITY:
            return self._fly_velocity(est, now_s, dt_s)
        if g == _Guidance.ATTITUDE:
            return self._fly_attitude(est, now_s, dt_s)
        if g == _Guidance.LAND and now_s >= self._land_pause_until_s:
            return self._descend(est, dt_s)
        if g == _Guidance.RTL_CLIMB:
            return self._rtl_climb(est, dt_s)
        if g == _Guidance.RTL_RETURN:
            return self._rtl_return(est, dt_s)
        ctl.shape_velocity((0.0, 0.0, 0.0), dt_s)
        return ctl.command(est, dt_s, yaw)

    def _centred_sticks(self, est: NavEstimate) -> AttitudeCommand:
        if self._landed:
            return AttitudeCommand()
        tilt = max(0.5, math.cos(est.roll_rad) * math.cos(est.pitch_rad))
        p = self._params
        return AttitudeCommand(throttle=p.throttle_for_thrust(p.weight_n / tilt))

    def _fly_velocity(
        self, est: NavEstimate, now_s: float, dt_s: float
    ) -> AttitudeCommand:
        target = self._velocity_target
        fresh = now_s - self._velocity_target_s <= self._cfg.guided_velocity_timeout_s
        velocity: Vec3 = (0.0, 0.0, 0.0)
        yaw_rate = 0.0
        if target is not None and fresh:
            vn, ve, vd = target.velocity_ned_mps
            if target.body_frame:
                c, s = math.cos(est.yaw_ned_rad), math.sin(est.yaw_ned_rad)
                vn, ve = c * vn - s * ve, s * vn + c * ve
            velocity = (ve, vn, -vd)
            if target.yaw_rate_ned_radps is not None:
                yaw_rate = target.yaw_rate_ned_radps
                self._yaw_hold_ned_rad = None
        elif self._yaw_hold_ned_rad is None:
            self._yaw_hold_ned_rad = est.yaw_ned_rad
        self._ctl.shape_velocity_jerk_limited(velocity, dt_s)
        return self._ctl.command(est, dt_s, self._yaw_hold_ned_rad, yaw_rate)

    def _fly_attitude(
        self, est: NavEstimate, now_s: float, dt_s: float
    ) -> AttitudeCommand:
        target = self._attitude_target
        fresh = now_s - self._attitude_target_s <= self._cfg.guided_attitude_timeout_s
        if target is None or not fresh:
            # ArduCopter levels the vehicle and holds its height after the timeout,
            # on the climb-rate controller (use_thrust cleared).
            self._attitude_thrust = False
            if self._landed:
                return self._idle_on_ground(est)
            return self._ctl.attitude(
                est, dt_s, 0.0, 0.0, self._yaw_hold_ned_rad, 0.0, 0.0
            )
        if self._landed and not self._lifts(target):
            return self._idle_on_ground(est)
        if target.yaw_rate_ned_radps is not None:
            self._yaw_hold_ned_rad = None
            yaw: float | None = None
            rate = target.yaw_rate_ned_radps
        else:
            yaw = target.yaw_ned_rad
            self._yaw_hold_ned_rad = yaw
            rate = 0.0
        if self._attitude_thrust:
            return self._ctl.attitude_at_throttle(
                est, dt_s, target.roll_rad, target.pitch_rad, yaw, rate, target.thrust
            )
        return self._ctl.attitude(
            est,
            dt_s,
            target.roll_rad,
            target.pitch_rad,
            yaw,
            rate,
            self._climb_of(target),
        )

    def _idle_on_ground(self, est: NavEstimate) -> AttitudeCommand:
        """Landed, nothing lifts it: idle motors (``make_safe_ground_handling``)."""
        self._guidance = _Guidance.GROUND
        self._ctl.reset(est)
        return AttitudeCommand()

    def _descend(self, est: NavEstimate, dt_s: float) -> AttitudeCommand:
        cfg = self._cfg
        home_up = self._home[2] if self._home is not None else 0.0
        high = est.position_enu_m[2] - home_up > cfg.land_alt_low_m
        rate = cfg.land_speed_high_mps if high else cfg.land_speed_mps
        self._ctl.shape_velocity((0.0, 0.0, -rate), dt_s)
        return self._ctl.command(est, dt_s, self._yaw_hold_ned_rad)

    def _rtl_climb(self, est: NavEstimate, dt_s: float) -> AttitudeCommand:
        home = self._home if self._home is not None else est.position_enu_m
        height = max(home[2] + self._cfg.rtl_alt_m, self._hold_point[2])
        hx, hy, _ = self._hold_point
        self._ctl.shape_position((hx, hy, height), dt_s)
        if abs(self._ctl.reference_position_enu_m[2] - height) < 0.01:
            self._hold_point = (hx, hy, height)
            self._guidance = _Guidance.RTL_RETURN
        return self._ctl.command(est, dt_s, self._yaw_hold_ned_rad)

    def _rtl_return(self, est: NavEstimate, dt_s: float) -> AttitudeCommand:
        home = self._home if self._home is not None else est.position_enu_m
        target = (home[0], home[1], self._hold_point[2])
        self._ctl.shape_position(target, dt_s, self._cfg.rtl_speed_mps)
        ref = self._ctl.reference_position_enu_m
        if math.dist(ref, target) < 0.01:
            self._guidance = _Guidance.LAND
        return self._ctl.command(est, dt_s, self._yaw_hold_ned_rad)
