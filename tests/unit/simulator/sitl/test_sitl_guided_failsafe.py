"""ArduCopter behaviours a companion computer relies on, flown in process.

The GCS failsafe keyed on ``MAV_GCS_SYSID``, SET_ATTITUDE_TARGET's thrust as
``GUID_OPTIONS`` reads it, parameters changed in flight, LAND on the ground.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from simulator.sitl.config import AutopilotConfig, GcsFailsafeAction
from simulator.sitl.modes import CopterMode
from simulator.sitl.setpoints import AttitudeTarget
from simulator.sitl.wire import MavResult
from tests.unit.simulator.sitl.test_sitl_autopilot import GCS, Flight

AGENT = 245
"""The vehicle agent's system id (MAV_TYPE_ONBOARD_CONTROLLER)."""
LEVEL = (0.0, 0.0, 0.0, None)
"""Roll, pitch, heading, no yaw rate: a level attitude facing north."""


def _armed_in_guided_on_the_ground(f: Flight) -> None:
    f.run(2.0)
    assert f.ap.set_mode(CopterMode.GUIDED, f.now) == MavResult.ACCEPTED
    assert f.ap.arm(f.now) == MavResult.ACCEPTED


def test_only_sysid_mygcs_heartbeats_count_whatever_their_type() -> None:
    f = Flight(AutopilotConfig(gcs_sysid=AGENT, gcs_timeout_s=2.0))
    # A MAV_TYPE_GCS at 255 beating all along is not "the GCS": no failsafe ever.
    f.ready_and_flying(3.0)
    f.run(4.0, each=lambda: f.ap.gcs_heartbeat(GCS, f.now))
    assert not f.ap.gcs_failsafe_active
    # The agent's heartbeats are; when they stop, 255's do not hold it off.
    f.run(1.0, each=lambda: f.ap.gcs_heartbeat(AGENT, f.now))
    silent_at = f.now
    while not f.ap.gcs_failsafe_active and f.now - silent_at < 5.0:
        f.run(0.1, each=lambda: f.ap.gcs_heartbeat(GCS, f.now))
    assert f.ap.mode == CopterMode.LAND
    assert f.now - silent_at == pytest.approx(2.0, abs=0.15)
    assert f.ap.gcs_failsafe_active
    f.ap.gcs_heartbeat(GCS, f.now)
    assert f.ap.gcs_failsafe_active  # 255 does not clear it either
    f.ap.gcs_heartbeat(AGENT, f.now)
    assert not f.ap.gcs_failsafe_active


def test_gcs_failsafe_can_return_home() -> None:
    config = AutopilotConfig(
        gcs_timeout_s=2.0, gcs_failsafe_action=GcsFailsafeAction.RTL
    )
    f = Flight(config)
    f.ap.gcs_heartbeat(GCS, f.now)
    f.ready_and_flying(3.0)
    assert f.ap.mode == CopterMode.RTL


def test_parameters_changed_in_flight_take_effect() -> None:
    f = Flight(AutopilotConfig(gcs_timeout_s=2.0))
    f.ready_and_flying(3.0)
    f.run(1.0, each=lambda: f.ap.gcs_heartbeat(GCS, f.now))
    f.ap.reconfigure(replace(f.ap.config, gcs_timeout_s=10.0))
    f.run(5.0)
    assert f.ap.mode == CopterMode.GUIDED  # 5 s of silence < the new 10 s
    f.ap.reconfigure(replace(f.ap.config, gcs_failsafe=False))
    f.run(6.0)
    assert f.ap.mode == CopterMode.GUIDED


def test_thrust_is_a_climb_rate_by_default() -> None:
    f = Flight()
    _armed_in_guided_on_the_ground(f)
    hold = AttitudeTarget(*LEVEL, thrust=0.5)  # climb rate 0: stays landed
    f.run(1.0, each=lambda: f.ap.attitude_target(hold, f.now))
    assert f.ap.landed
    assert f.command.throttle == 0.0
    climb = AttitudeTarget(*LEVEL, thrust=0.7)  # (0.7 - 0.5) * 2 * 2.5 m/s
    f.run(4.0, each=lambda: f.ap.attitude_target(climb, f.now))
    est = f.ap.estimate
    assert est is not None
    assert est.velocity_enu_mps[2] == pytest.approx(1.0, abs=0.15)


def test_thrust_as_thrust_is_the_throttle_and_lifts_off() -> None:
    f = Flight(AutopilotConfig(guided_options=8))
    _armed_in_guided_on_the_ground(f)
    hover = f.swarm.params.hover_throttle
    below = AttitudeTarget(*LEVEL, thrust=hover - 0.2)
    f.run(1.0, each=lambda: f.ap.attitude_target(below, f.now))
    assert f.command.throttle == pytest.approx(hover - 0.2)
    assert f.position()[2] < 0.05  # spinning, not lifting
    lift = AttitudeTarget(*LEVEL, thrust=hover + 0.08)
    f.run(3.0, each=lambda: f.ap.attitude_target(lift, f.now))
    assert f.command.throttle == pytest.approx(hover + 0.08)
    assert not f.ap.landed
    assert f.position()[2] > 1.0
    # No more targets: within GUID_TIMEOUT the throttle stays, then ArduCopter
    # levels and holds the height on its climb-rate controller.
    f.run(2.5)
    assert f.command.throttle == pytest.approx(hover + 0.08)
    f.run(3.5)
    est = f.ap.estimate
    assert est is not None
    assert f.command.throttle != pytest.approx(hover + 0.08)
    assert abs(est.velocity_enu_mps[2]) < 0.2
    held = f.position()[2]
    f.run(3.0)
    assert f.position()[2] == pytest.approx(held, abs=0.3)
    assert f.ap.mode == CopterMode.GUIDED
    assert f.ap.armed


def test_thrust_option_is_read_per_message() -> None:
    f = Flight()
    f.ready_and_flying(3.0)
    target = AttitudeTarget(*LEVEL, thrust=0.3)
    f.ap.attitude_target(target, f.now)
    f.run(0.1)
    assert f.command.throttle != pytest.approx(0.3)  # a descent rate
    f.ap.reconfigure(replace(f.ap.config, guided_options=8))
    f.ap.attitude_target(target, f.now)
    f.run(0.1)
    assert f.command.throttle == pytest.approx(0.3)


def test_land_on_the_ground_disarms_at_once() -> None:
    f = Flight()
    _armed_in_guided_on_the_ground(f)
    f.run(1.0)
    assert f.ap.armed
    assert f.ap.set_mode(CopterMode.LAND, f.now) == MavResult.ACCEPTED
    f.run(0.1)
    assert not f.ap.armed


def test_the_gcs_failsafes_landing_holds_four_seconds_first() -> None:
    """As ArduCopter's set_mode_land_with_pause (the real SITL: 3.60 m at the
    switch, still 3.60 m 4.2 s later, then descending); an operator's LAND does not
    pause."""
    f = Flight(AutopilotConfig(gcs_sysid=AGENT, gcs_timeout_s=2.0))
    f.ready_and_flying(3.0)
    f.run(1.0, each=lambda: f.ap.gcs_heartbeat(AGENT, f.now))
    while not f.ap.gcs_failsafe_active:
        f.run(0.1)
    assert f.ap.mode == CopterMode.LAND
    switched_m = f.position()[2]
    f.run(3.8)
    assert f.position()[2] == pytest.approx(switched_m, abs=0.15)
    f.run(1.5)
    assert f.position()[2] < switched_m - 0.3

    operator = Flight()
    operator.ready_and_flying(3.0)
    assert operator.ap.set_mode(CopterMode.LAND, operator.now) == MavResult.ACCEPTED
    start_m = operator.position()[2]
    operator.run(1.5)
    assert operator.position()[2] < start_m - 0.3


def test_the_autopilots_own_fence_lands_a_vehicle_above_its_ceiling() -> None:
    """FENCE_ENABLE with FENCE_TYPE 3 and FENCE_ACTION 2: above FENCE_ALT_MAX over
    home it lands, once, and says so; off, nothing happens."""
    config = AutopilotConfig(
        fence_enabled=True, fence_type=3, fence_alt_max_m=10.0, fence_action=2
    )
    f = Flight(config)
    f.ready_and_flying(12.0)
    f.run(2.0)
    assert f.ap.fence_breached
    assert f.ap.mode == CopterMode.LAND
    f.run(25.0)
    assert f.ap.landed
    off = Flight(replace(config, fence_enabled=False))
    off.ready_and_flying(12.0)
    off.run(3.0)
    assert not off.ap.fence_breached
    assert off.ap.mode == CopterMode.GUIDED
