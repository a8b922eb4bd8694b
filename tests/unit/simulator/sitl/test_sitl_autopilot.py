"""The simulated ArduCopter, flown in process on the simulation clock.

No sockets: the autopilot's command methods are called directly, and the loop is
the SITL server's tick without the I/O, in virtual time (a 30 s flight takes a
fraction of a second).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from simulator import PelicanSwarm
from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.config import AutopilotConfig
from simulator.sitl.estimate import BootConfig, SensorBoot, read_estimate
from simulator.sitl.modes import CopterMode
from simulator.sitl.setpoints import AttitudeTarget, VelocityTarget
from simulator.sitl.wire import MavResult
from simulator.vehicle import AttitudeCommand

DT_S = 0.02
GCS = 255
"""MAV_GCS_SYSID's default: the system id of "the" ground station."""


class Flight:
    """One vehicle, its autopilot and a manual clock."""

    def __init__(self, config: AutopilotConfig | None = None) -> None:
        self.swarm = PelicanSwarm(1, seed=4, process_noise=False)
        self.swarm.reset_vehicle(0, (0.0, 0.0, 0.0), yaw_enu_rad=math.pi / 2)
        self.ap = CopterAutopilot(
            self.swarm.params,
            config or AutopilotConfig(),
            SensorBoot(
                BootConfig(gps_detect_s=0.2, gps_fix_s=1.0, ekf_settle_s=0.5), 0.0
            ),
            0.0,
        )
        self._texts: list[str] = []
        self.command = AttitudeCommand()
        """The autopilot's last command to the model."""

    @property
    def texts(self) -> list[str]:
        """Every STATUSTEXT so far, oldest first."""
        self._texts += [t.text for t in self.ap.take_status_texts()]
        return self._texts

    @property
    def now(self) -> float:
        return self.swarm.time_s

    def run(self, seconds: float, each: Callable[[], object] | None = None) -> None:
        for _ in range(round(seconds / DT_S)):
            if each is not None:
                each()
            est = read_estimate(self.swarm, 0, (0.0, 0.0, 0.0))
            self.command = self.ap.update(est, self.now, DT_S)
            self.swarm.set_command(0, self.command)
            self.swarm.step(DT_S)

    def position(self) -> tuple[float, float, float]:
        est = self.ap.estimate
        assert est is not None
        return est.position_enu_m

    def speed(self) -> float:
        est = self.ap.estimate
        assert est is not None
        return math.hypot(*est.velocity_enu_mps)

    def ready_and_flying(self, height_m: float = 5.0) -> None:
        self.run(2.0)
        assert self.ap.set_mode(CopterMode.GUIDED, self.now) == MavResult.ACCEPTED
        assert self.ap.arm(self.now) == MavResult.ACCEPTED
        assert self.ap.takeoff(height_m, self.now) == MavResult.ACCEPTED
        self.run(5.0)

    def velocity(self, north: float, east: float = 0.0, down: float = 0.0) -> None:
        target = VelocityTarget((north, east, down), False, None, None)
        assert self.ap.velocity_target(target, self.now)


def test_arming_refused_with_a_reason_until_ready() -> None:
    f = Flight()
    f.run(0.1)
    assert f.ap.arm(f.now) == MavResult.FAILED
    assert f.texts[-1] == "PreArm: GPS 1: was not found"
    f.run(0.5)
    assert f.ap.arm(f.now) == MavResult.FAILED
    assert f.texts[-1] == "PreArm: GPS 1: Bad fix"
    f.run(0.6)
    assert f.ap.arm(f.now) == MavResult.FAILED
    assert f.texts[-1] == "PreArm: Need Position Estimate"
    f.run(0.5)
    assert f.ap.prearm_failure(f.now) is None
    assert f.ap.home_enu_m is not None
    assert f.ap.arm(f.now) == MavResult.ACCEPTED
    assert f.ap.armed


def test_force_arm_skips_the_checks() -> None:
    f = Flight()
    f.run(0.1)
    assert f.ap.arm(f.now, force=True) == MavResult.ACCEPTED


def test_guided_needs_a_position() -> None:
    f = Flight()
    f.run(0.1)
    assert f.ap.set_mode(CopterMode.GUIDED, f.now) == MavResult.FAILED
    assert "requires position" in f.texts[-1]
    assert f.ap.set_mode(CopterMode.LAND, f.now) == MavResult.ACCEPTED
    assert f.ap.set_mode(3, f.now) == MavResult.FAILED  # AUTO: not flown here


def test_arming_in_land_is_refused() -> None:
    f = Flight()
    f.run(2.0)
    assert f.ap.set_mode(CopterMode.LAND, f.now) == MavResult.ACCEPTED
    assert f.ap.arm(f.now) == MavResult.FAILED
    assert f.texts[-1] == "Arm: Mode not armable"


def test_takeoff_only_armed_in_guided_and_in_range() -> None:
    f = Flight()
    f.run(2.0)
    assert f.ap.takeoff(5.0, f.now) == MavResult.FAILED  # disarmed, STABILIZE
    assert f.ap.arm(f.now) == MavResult.ACCEPTED
    assert f.ap.takeoff(5.0, f.now) == MavResult.FAILED  # STABILIZE
    assert f.ap.set_mode(CopterMode.GUIDED, f.now) == MavResult.ACCEPTED
    for bad in (-1.0, 0.0, math.nan, math.inf, 500.0):
        assert f.ap.takeoff(bad, f.now) == MavResult.FAILED
    assert f.ap.takeoff(5.0, f.now) == MavResult.ACCEPTED
    f.run(6.0)
    assert f.position()[2] == pytest.approx(5.0, abs=0.2)
    assert f.ap.takeoff(8.0, f.now) == MavResult.FAILED  # already flying


def test_velocity_tracking_and_guided_timeout() -> None:
    f = Flight()
    f.ready_and_flying()
    start = f.position()
    f.run(10.0, each=lambda: f.velocity(2.0))
    moved = f.position()[1] - start[1]
    # 2 m/s for 10 s, less the kinematic shaping's lag (a 0.5 s time constant
    # and the jerk-limited start: ~0.75 s at 2 m/s)
    assert moved == pytest.approx(18.5, abs=0.6)
    assert f.position()[2] == pytest.approx(5.0, abs=0.3)
    # The last target stands until the 3 s timeout ...
    f.run(2.8)
    assert f.speed() == pytest.approx(2.0, abs=0.2)
    # ... then the vehicle stops and holds where it stopped.
    f.run(3.0)
    assert f.speed() < 0.3
    held = f.position()
    f.run(3.0)
    assert math.dist(f.position(), held) < 0.3
    assert f.ap.mode == CopterMode.GUIDED


def test_a_velocity_step_is_shaped_as_arducopters() -> None:
    """ArduCopter's GUIDED velocity reference approaches a target with the time
    constant WPNAV_ACCEL / PSC_JERK_XY (2.5 / 5 = 0.5 s) and no overshoot; its
    SITL's velocity follows the planner's targets about 0.6 s late
    (docs/mavlink.md). The imitation's vehicle follows its reference."""
    f = Flight()
    f.ready_and_flying()
    f.run(3.0)
    started = f.now
    speeds: list[tuple[float, float]] = []

    def each() -> None:
        f.velocity(1.0)
        speeds.append((f.now - started, f.speed()))

    f.run(4.0, each)
    t63 = next(t for t, v in speeds if v >= 0.632)
    t95 = next(t for t, v in speeds if v >= 0.95)
    assert 0.45 <= t63 <= 0.9, speeds[::10]
    assert 0.9 <= t95 <= 2.0, speeds[::10]
    assert max(v for _, v in speeds) < 1.08
    assert speeds[-1][1] == pytest.approx(1.0, abs=0.05)


def test_body_frame_velocity_follows_the_heading() -> None:
    f = Flight()
    f.ready_and_flying()
    start = f.position()
    # Heading north: body forward is north, body right is east.
    target = VelocityTarget((0.0, 1.0, 0.0), True, None, None)
    f.run(5.0, each=lambda: f.ap.velocity_target(target, f.now))
    east, north, _ = (a - b for a, b in zip(f.position(), start, strict=True))
    assert east == pytest.approx(4.5, abs=0.8)
    assert abs(north) < 0.5


def test_yaw_target_turns_the_vehicle() -> None:
    f = Flight()
    f.ready_and_flying()
    target = VelocityTarget((0.0, 0.0, 0.0), False, math.pi / 2, None)
    f.run(4.0, each=lambda: f.ap.velocity_target(target, f.now))
    est = f.ap.estimate
    assert est is not None
    assert est.yaw_ned_rad == pytest.approx(math.pi / 2, abs=0.05)


def test_targets_outside_guided_are_ignored() -> None:
    f = Flight()
    f.ready_and_flying()
    assert f.ap.set_mode(CopterMode.LOITER, f.now) == MavResult.ACCEPTED
    target = VelocityTarget((2.0, 0.0, 0.0), False, None, None)
    assert not f.ap.velocity_target(target, f.now)
    attitude = AttitudeTarget(0.0, -0.2, 0.0, None, 0.5)
    assert not f.ap.attitude_target(attitude, f.now)
    start = f.position()
    f.run(3.0)
    assert math.dist(f.position(), start) < 0.5


def test_attitude_target_tilts_then_levels_after_its_timeout() -> None:
    f = Flight()
    f.ready_and_flying()
    start = f.position()
    nose_down = AttitudeTarget(0.0, -0.1, 0.0, None, 0.5)
    f.run(3.0, each=lambda: f.ap.attitude_target(nose_down, f.now))
    est = f.ap.estimate
    assert est is not None
    assert est.pitch_rad == pytest.approx(-0.1, abs=0.02)
    assert f.position()[1] - start[1] > 2.0  # forward is north
    assert f.position()[2] == pytest.approx(start[2], abs=0.5)
    f.run(2.5)
    est = f.ap.estimate
    assert est is not None
    assert est.pitch_rad == pytest.approx(-0.1, abs=0.02)  # within GUID_TIMEOUT
    f.run(1.5)
    est = f.ap.estimate
    assert est is not None
    assert abs(est.pitch_rad) < 0.02


def test_disarm_in_flight_needs_force() -> None:
    f = Flight()
    f.ready_and_flying()
    assert f.ap.disarm(f.now) == MavResult.FAILED
    assert f.ap.armed
    assert f.ap.disarm(f.now, force=True) == MavResult.ACCEPTED
    assert not f.ap.armed


def test_land_descends_and_disarms() -> None:
    f = Flight()
    f.ready_and_flying(3.0)
    assert f.ap.set_mode(CopterMode.LAND, f.now) == MavResult.ACCEPTED
    f.run(4.0)
    assert f.ap.armed
    assert f.position()[2] == pytest.approx(1.0, abs=0.4)  # 0.5 m/s
    f.run(4.0)
    assert f.ap.landed
    assert not f.ap.armed
    assert "Disarming motors" in f.texts


def test_armed_on_the_ground_disarms_after_the_delay() -> None:
    f = Flight(AutopilotConfig(disarm_delay_s=3.0))
    f.run(2.0)
    assert f.ap.arm(f.now) == MavResult.ACCEPTED
    f.run(2.5)
    assert f.ap.armed
    f.run(1.0)
    assert not f.ap.armed


def test_gcs_failsafe_lands_after_silence() -> None:
    f = Flight(AutopilotConfig(gcs_timeout_s=2.0))
    f.ap.gcs_heartbeat(GCS, f.now)
    f.ready_and_flying(3.0)
    assert f.ap.mode == CopterMode.LAND  # no heartbeat for 7 s: it has fired
    assert "GCS Failsafe" in f.texts
    f.ap.gcs_heartbeat(GCS, f.now)
    assert not f.ap.gcs_failsafe_active
    assert f.ap.mode == CopterMode.LAND  # the mode stays


def test_gcs_failsafe_waits_for_a_first_gcs_and_holds_while_it_beats() -> None:
    f = Flight(AutopilotConfig(gcs_timeout_s=2.0))
    f.ready_and_flying(3.0)
    assert f.ap.mode == CopterMode.GUIDED  # no GCS ever: no failsafe
    f.run(5.0, each=lambda: f.ap.gcs_heartbeat(GCS, f.now))
    assert f.ap.mode == CopterMode.GUIDED
    f.run(2.5)
    assert f.ap.mode == CopterMode.LAND


def test_gcs_failsafe_can_be_switched_off() -> None:
    f = Flight(AutopilotConfig(gcs_failsafe=False, gcs_timeout_s=1.0))
    f.ap.gcs_heartbeat(GCS, f.now)
    f.ready_and_flying(3.0)
    assert f.ap.mode == CopterMode.GUIDED


def test_rtl_climbs_returns_and_lands_at_home() -> None:
    f = Flight(AutopilotConfig(rtl_alt_m=8.0, land_speed_mps=1.0))
    f.ready_and_flying()
    f.run(5.0, each=lambda: f.velocity(2.0, 1.0))
    assert f.ap.set_mode(CopterMode.RTL, f.now) == MavResult.ACCEPTED
    peak = 0.0
    for _ in range(30):
        f.run(1.0)
        peak = max(peak, f.position()[2])
        if not f.ap.armed:
            break
    assert peak == pytest.approx(8.0, abs=0.5)
    assert not f.ap.armed
    home = f.ap.home_enu_m
    assert home is not None
    assert math.dist(f.position()[:2], home[:2]) < 1.0


def test_gcs_failsafe_on_the_ground_disarms() -> None:
    f = Flight(AutopilotConfig(gcs_timeout_s=2.0, disarm_delay_s=0.0))
    f.run(2.0)
    f.ap.gcs_heartbeat(GCS, f.now)
    assert f.ap.set_mode(CopterMode.GUIDED, f.now) == MavResult.ACCEPTED
    assert f.ap.arm(f.now) == MavResult.ACCEPTED
    f.run(2.5)
    assert not f.ap.armed
    assert f.ap.mode == CopterMode.GUIDED
    assert "GCS Failsafe" in f.texts
