"""Pelican model checks against pelican-model.md: hover, thrust, rates, signs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import AttitudeCommand, PelicanParams, PelicanSwarm, SimConfig

PARAMS = PelicanParams()


def quiet_swarm(n: int = 1, **kwargs: object) -> PelicanSwarm:
    return PelicanSwarm(
        num_vehicles=n,
        process_noise=False,
        seed=0,
        config=SimConfig.ideal(),
        **kwargs,  # type: ignore[arg-type]
    )


def test_hover_throttle_is_about_0_59() -> None:
    assert PARAMS.hover_throttle == pytest.approx(0.59, abs=0.002)
    assert PARAMS.thrust_n(PARAMS.hover_throttle) == pytest.approx(PARAMS.weight_n)


def test_hover_equilibrium_holds_height() -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(1.0, 2.0, 10.0), yaw_enu_rad=0.3)
    swarm.set_command(0, AttitudeCommand(throttle=PARAMS.hover_throttle))
    swarm.step(10.0)
    truth = swarm.truth(0)
    np.testing.assert_allclose(truth.position_enu_m, (1.0, 2.0, 10.0), atol=1e-6)
    np.testing.assert_allclose(truth.velocity_enu_mps, 0.0, atol=1e-6)
    assert truth.thrust_n == pytest.approx(PARAMS.weight_n)
    assert not truth.on_ground


def test_hover_with_process_noise_stays_near() -> None:
    swarm = PelicanSwarm(
        num_vehicles=1, seed=3, process_noise=True, config=SimConfig.ideal()
    )
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 10.0))
    swarm.step(2.0)
    truth = swarm.truth(0)
    assert abs(truth.height_m - 10.0) < 0.5
    assert truth.speed_mps < 1.0
    assert truth.speed_mps > 0.0


def test_thrust_slews_at_tau1_above_300_counts() -> None:
    swarm = quiet_swarm()
    swarm.set_command(0, AttitudeCommand(throttle=1.0))
    swarm.step(0.1)
    assert swarm.truth(0).thrust_n == pytest.approx(PARAMS.tau1 * 0.1, rel=1e-9)
    # Still on the ground until the thrust exceeds the weight.
    assert swarm.truth(0).on_ground


def test_thrust_is_capped_by_the_battery_at_12_v() -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0))
    swarm.set_command(0, AttitudeCommand(throttle=1.0))
    swarm.step(1.0)
    cap = PARAMS.cvb0 + PARAMS.cvb1 * 12.0
    assert cap == pytest.approx(32.8, abs=0.05)
    assert PARAMS.thrust_n(1.0) > cap
    assert swarm.truth(0).thrust_n == pytest.approx(cap)


def test_thrust_relaxes_with_tau0_below_300_counts() -> None:
    throttle = 0.05  # 205 raw counts
    target = PARAMS.thrust_n(throttle)
    swarm = quiet_swarm()
    swarm.set_command(0, AttitudeCommand(throttle=throttle))
    swarm.step(0.5)
    expected = target * (1.0 - math.exp(-PARAMS.tau0 * 0.5))
    assert swarm.truth(0).thrust_n == pytest.approx(expected, rel=1e-9)


def test_thrust_step_response_slew_then_hold() -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 20.0))
    swarm.set_command(0, AttitudeCommand(throttle=0.8))
    target = PARAMS.thrust_n(0.8)
    samples = []
    for _ in range(40):
        swarm.step(0.01)
        samples.append(swarm.truth(0).thrust_n)
    rates = np.diff(samples) / 0.01
    assert np.max(rates) <= PARAMS.tau1 + 1e-6
    assert rates[0] == pytest.approx(PARAMS.tau1)
    assert samples[-1] == pytest.approx(target)


def test_roll_settles_at_identified_gain() -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0))
    swarm.set_command(0, AttitudeCommand(roll_rad=0.2, throttle=PARAMS.hover_throttle))
    swarm.step(1.0)
    gain = -PARAMS.kp0 / PARAMS.angle_rad_per_count
    assert swarm.truth(0).roll_rad == pytest.approx(gain * 0.2, rel=1e-3)


def _peak_roll_rate(params: PelicanParams) -> float:
    swarm = PelicanSwarm(
        num_vehicles=1, params=params, process_noise=False, config=SimConfig.ideal()
    )
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0))
    swarm.set_command(0, AttitudeCommand(roll_rad=0.9, throttle=PARAMS.hover_throttle))
    peak = 0.0
    for _ in range(100):
        swarm.step(0.005)
        peak = max(peak, abs(float(swarm.truth(0).body_rates_radps[0])))
    return peak


def test_roll_rate_saturates_at_150_deg_per_s() -> None:
    lim = math.radians(150.0)
    unsaturated = _peak_roll_rate(PelicanParams(rate_limit_radps=100.0))
    assert unsaturated > 1.2 * lim, "the step must be large enough to saturate"
    assert _peak_roll_rate(PARAMS) <= lim * 1.01


def test_yaw_rate_settles_and_turns_clockwise() -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0), yaw_enu_rad=0.0)
    swarm.set_command(
        0, AttitudeCommand(throttle=PARAMS.hover_throttle, yaw_rate_rad_s=1.0)
    )
    swarm.step(2.0)
    r_ss = (PARAMS.kr0 / PARAMS.yaw_rate_radps_per_count) / PARAMS.kr1
    assert swarm.truth(0).body_rates_radps[2] == pytest.approx(r_ss * 1.0, rel=1e-3)
    # Clockwise seen from above: the ENU yaw decreases.
    assert swarm.truth(0).yaw_enu_rad < -0.5


@pytest.mark.parametrize(
    ("yaw_enu_rad", "command", "expected_direction_enu"),
    [
        # Facing east (body x = ENU +x): nose down goes east, right roll goes south.
        (0.0, AttitudeCommand(pitch_rad=-0.2), (1.0, 0.0)),
        (0.0, AttitudeCommand(pitch_rad=0.2), (-1.0, 0.0)),
        (0.0, AttitudeCommand(roll_rad=0.2), (0.0, -1.0)),
        # Facing north: nose down goes north, right roll goes east.
        (math.pi / 2, AttitudeCommand(pitch_rad=-0.2), (0.0, 1.0)),
        (math.pi / 2, AttitudeCommand(roll_rad=0.2), (1.0, 0.0)),
        (math.pi / 2, AttitudeCommand(roll_rad=-0.2), (-1.0, 0.0)),
    ],
)
def test_tilt_accelerates_in_expected_enu_direction(
    yaw_enu_rad: float,
    command: AttitudeCommand,
    expected_direction_enu: tuple[float, float],
) -> None:
    swarm = quiet_swarm()
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 50.0), yaw_enu_rad=yaw_enu_rad)
    swarm.set_command(
        0,
        AttitudeCommand(
            pitch_rad=command.pitch_rad,
            roll_rad=command.roll_rad,
            throttle=PARAMS.hover_throttle,
        ),
    )
    swarm.step(1.0)
    vel = swarm.truth(0).velocity_enu_mps[:2]
    direction = vel / np.linalg.norm(vel)
    np.testing.assert_allclose(direction, expected_direction_enu, atol=0.02)
    assert np.linalg.norm(vel) > 0.5


def test_commands_are_clamped() -> None:
    swarm = quiet_swarm()
    swarm.set_command(
        0, AttitudeCommand(pitch_rad=2.0, roll_rad=-3.0, throttle=1.5, yaw_rate_rad_s=9)
    )
    assert swarm.command(0) == AttitudeCommand(
        pitch_rad=0.9, roll_rad=-0.9, throttle=1.0, yaw_rate_rad_s=4.5
    )
    swarm.set_command(0, AttitudeCommand(throttle=-0.5, yaw_rate_rad_s=-9))
    assert swarm.command(0).throttle == 0.0
    assert swarm.command(0).yaw_rate_rad_s == -4.5


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_commands_are_rejected(bad: float) -> None:
    swarm = quiet_swarm(2)
    with pytest.raises(ValueError, match="non-finite"):
        swarm.set_command(0, AttitudeCommand(throttle=bad))
    commands = np.zeros((2, 4))
    commands[1, 0] = bad
    with pytest.raises(ValueError, match="non-finite"):
        swarm.set_commands(commands)


def test_set_commands_vectorized_matches_single() -> None:
    a = quiet_swarm(3)
    b = quiet_swarm(3)
    commands = np.array([[0.1, 0.0, 0.7, 0.0], [0.0, -0.1, 0.8, 0.5], [0, 0, 0.2, 0]])
    a.set_commands(commands)
    for i, row in enumerate(commands):
        b.set_command(i, AttitudeCommand(*row))
    a.step(1.0)
    b.step(1.0)
    np.testing.assert_array_equal(a.state_ned(), b.state_ned())
    with pytest.raises(ValueError, match="shape"):
        a.set_commands(np.zeros((2, 4)))


def test_step_counts_and_time() -> None:
    swarm = quiet_swarm(rate_hz=200.0)
    assert swarm.step(0.0123) == 2
    assert swarm.step(0.0) == 0
    assert swarm.time_s == pytest.approx(0.01)
    with pytest.raises(ValueError, match="duration_s"):
        swarm.step(-0.1)
    with pytest.raises(ValueError, match="duration_s"):
        swarm.step(math.nan)


def test_bad_construction_and_index() -> None:
    with pytest.raises(ValueError, match="num_vehicles"):
        PelicanSwarm(num_vehicles=0)
    with pytest.raises(ValueError, match="rate_hz"):
        PelicanSwarm(num_vehicles=1, rate_hz=0.0)
    swarm = quiet_swarm(2)
    with pytest.raises(IndexError):
        swarm.truth(2)
    with pytest.raises(IndexError):
        swarm.set_command(-1, AttitudeCommand())


def test_default_layout_is_a_grid_on_the_ground() -> None:
    swarm = quiet_swarm(12)
    pos = swarm.positions_enu_m()
    np.testing.assert_allclose(pos[1], (2.0, 0.0, 0.0))
    np.testing.assert_allclose(pos[11], (2.0, 2.0, 0.0))
    assert swarm.on_ground().all()
