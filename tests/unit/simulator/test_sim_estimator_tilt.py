"""The estimator while the vehicle tilts back and forth, and at hover.

The manoeuvre: roll and pitch commanded as ±0.3 rad square waves at 0.25 Hz, a
quarter period apart, for 60 s, the height held at 5 m by a proportional loop on the
*truth* (so that the estimate cannot steer the vehicle). The accelerometer must read
the specific force (with ``omega x v``) and be rotated with the attitude of its own
step, or the vertical channel drifts by metres (it did: 5.6 m and 4.2 m/s).

The documented barometer (spec: Gauss-Markov, ``tau = 300 s``, ``sigma = 0.03 m`` per
50 Hz sample) wanders about 1.6 m a minute from the truth, and the estimated height,
which has nothing else to go by, wanders with it; so the height is checked against the
truth where the barometer's drift is off, and, in the documented world, against a
hover of the same seed, which sees exactly the same sensor errors. The comments by
the bounds give the largest value measured over seeds 0 to 7.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt
import pytest

from simulator import AttitudeCommand, PelicanSwarm, SensorConfig, SimConfig, WindConfig

SEEDS = (0, 1, 2)
SECONDS = 60.0
PERIOD_S = 0.02
SETTLE_S = 1.0
"""Errors are checked after the first second."""

CONFIGS = {
    "documented": SimConfig(),
    "no_baro_drift": SimConfig(sensors=SensorConfig(baro_sigma_m=0.0)),
}


@functools.cache
def fly(seed: int, tilt_rad: float, config: str) -> dict[str, npt.NDArray[np.float64]]:
    """Errors of the estimate (ENU, sensed minus truth) every 20 ms after 1 s.

    Returns ``position`` and ``velocity`` (T, 3), ``baro`` (T,) the barometer's
    reading minus the true height, and ``gps`` (T, 3) the last delivered fix minus the
    true position at its measurement time (the common-mode error and receiver noise).
    """
    swarm = PelicanSwarm(num_vehicles=1, seed=seed, config=CONFIGS[config])
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 5.0), yaw_enu_rad=0.0)
    truth_at = {0: swarm.truth(0).position_enu_m}
    rows: dict[str, list[npt.NDArray[np.float64] | float]] = {
        "position": [],
        "velocity": [],
        "baro": [],
        "gps": [],
    }
    for k in range(round(SECONDS / PERIOD_S)):
        t = k * PERIOD_S
        roll = tilt_rad * math.copysign(1.0, math.sin(2.0 * math.pi * 0.25 * t))
        pitch = tilt_rad * math.copysign(1.0, math.cos(2.0 * math.pi * 0.25 * t))
        truth = swarm.truth(0)
        throttle = (
            0.59
            + 0.1 * (5.0 - truth.position_enu_m[2])
            - 0.1 * truth.velocity_enu_mps[2]
        ) / max(0.8, math.cos(roll) * math.cos(pitch))
        swarm.set_command(
            0, AttitudeCommand(pitch_rad=pitch, roll_rad=roll, throttle=throttle)
        )
        swarm.step(PERIOD_S)
        truth = swarm.truth(0)
        truth_at[k + 1] = truth.position_enu_m
        if (k + 1) * PERIOD_S <= SETTLE_S:
            continue
        sensed = swarm.sensed(0)
        readings = swarm.sensor_readings(0)
        fix_k = round(readings.gps_measured_at_s / PERIOD_S)
        rows["position"].append(sensed.position_enu_m - truth.position_enu_m)
        rows["velocity"].append(sensed.velocity_enu_mps - truth.velocity_enu_mps)
        rows["baro"].append(readings.baro_height_m - truth.height_m)
        rows["gps"].append(readings.gps_position_enu_m - truth_at[fix_k])
    assert not swarm.crashed().any()
    return {name: np.array(values) for name, values in rows.items()}


@pytest.mark.parametrize("seed", SEEDS)
def test_tilt_manoeuvre_keeps_height_and_vertical_velocity_on_the_truth(
    seed: int,
) -> None:
    # Every documented error but the barometer's drift: the estimator's own error.
    err = fly(seed, 0.3, "no_baro_drift")
    assert np.abs(err["position"][:, 2]).max() < 0.6  # measured <= 0.10 m
    assert np.abs(err["velocity"][:, 2]).max() < 0.4  # measured <= 0.13 m/s


@pytest.mark.parametrize("seed", SEEDS)
def test_tilt_manoeuvre_in_the_documented_world(seed: int) -> None:
    err = fly(seed, 0.3, "documented")
    hover = fly(seed, 0.0, "documented")
    # The same seed draws the same sensor errors, whatever the vehicle does.
    np.testing.assert_allclose(err["baro"], hover["baro"], rtol=0.0, atol=1e-9)
    # Vertical velocity against the truth, the barometer's drift included.
    assert np.abs(err["velocity"][:, 2]).max() < 0.4  # measured <= 0.34 m/s
    # Height: what the manoeuvre adds to the hover's error (the barometer's).
    added = err["position"][:, 2] - hover["position"][:, 2]
    assert np.abs(added).max() < 0.15  # measured <= 0.07 m
    added_v = err["velocity"][:, 2] - hover["velocity"][:, 2]
    assert np.abs(added_v).max() < 0.2  # measured <= 0.10 m/s
    # Horizontal: the estimate follows the GPS, whose common-mode error (1 m per
    # axis, shared by every vehicle) it cannot know; beyond that error it stays
    # within 1 m, and its velocity within 1 m/s (the attitude's Gauss-Markov error).
    beyond_gps = err["position"][:, :2] - err["gps"][:, :2]
    assert np.hypot(beyond_gps[:, 0], beyond_gps[:, 1]).max() < 1.0  # <= 0.78 m
    assert np.abs(err["velocity"][:, :2]).max() < 1.0  # measured <= 0.61 m/s


@pytest.mark.parametrize("seed", SEEDS)
def test_hover_errors_are_the_sensors_own(seed: int) -> None:
    # Without the barometer's drift the hovering estimate is on the truth.
    calm = fly(seed, 0.0, "no_baro_drift")
    assert np.abs(calm["position"][:, 2]).max() < 0.15  # measured <= 0.06 m
    assert np.abs(calm["velocity"][:, 2]).max() < 0.1  # measured <= 0.04 m/s
    # With it, the height error is the barometer's, smoothed by the filter
    # (tc = 5 s): it follows the barometer's error, and the velocity stays within
    # the rate at which that error wanders.
    err = fly(seed, 0.0, "documented")
    z_err = err["position"][:, 2]
    beyond_baro = z_err - err["baro"]
    assert abs(beyond_baro.mean()) < 0.2  # measured <= 0.03 m
    assert np.sqrt(np.mean(beyond_baro**2)) < 0.5  # measured <= 0.27 m
    assert np.abs(err["velocity"][:, 2]).max() < 0.4  # measured <= 0.31 m/s


def _body_to_ned(phi: float, theta: float, psi: float) -> npt.NDArray[np.float64]:
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def test_accelerometer_reads_the_acceleration_of_a_rotating_moving_vehicle() -> None:
    # Rotated to NED, the reading plus gravity is the change of the true NED
    # velocity over the step, also while the body turns with speed (omega x v).
    config = SimConfig(
        wind=WindConfig(enabled=False),
        sensors=SensorConfig(accel_sigma_mps2=0.0, gyro_sigma_radps=0.0),
    )
    swarm = PelicanSwarm(num_vehicles=1, process_noise=False, seed=4, config=config)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 20.0))
    g = np.array([0.0, 0.0, swarm.params.gravity_mps2])
    throttle = swarm.params.hover_throttle + 0.03
    dt = 0.005
    x = swarm.state_ned()[0]
    r_prev = _body_to_ned(*x[3:6])
    v_prev = r_prev @ x[6:9]
    errors, turning = [], []
    for k in range(1600):  # 8 s
        t = k * dt
        tilt = 0.3 * math.copysign(1.0, math.sin(2.0 * math.pi * 0.5 * t))
        swarm.set_command(
            0, AttitudeCommand(pitch_rad=tilt, roll_rad=-tilt, throttle=throttle)
        )
        swarm.step(dt)
        x = swarm.state_ned()[0]
        r_now = _body_to_ned(*x[3:6])
        v_now = r_now @ x[6:9]
        reading = swarm.sensor_readings(0).accel_body_mps2
        measured = 0.5 * (r_prev + r_now) @ reading + g
        errors.append(measured - (v_now - v_prev) / dt)
        turning.append(np.linalg.norm(np.cross(x[9:12], x[6:9])))
        r_prev, v_prev = r_now, v_now
    assert max(turning) > 1.0  # omega x v of several m/s² at the reversals
    assert np.abs(np.array(errors)).max() < 0.1  # measured 0.06 (7.8 without)
    assert not swarm.on_ground()[0]
