"""Noisy sensors and the autopilot's state estimator (spec, "Sensors").

Per vehicle, every step: accelerometer and gyroscope with white noise; at 50 Hz the
orientation estimate and the barometer, each with a Gauss-Markov error; at 5 Hz a
GPS fix made of the true position, a common-mode Gauss-Markov error shared by every
vehicle, and receiver noise, delivered one sample late.

The accelerometer reads the specific force, the vehicle's acceleration relative to
the (inertial) NED frame less gravity, in body axes: the spec's ``(u', v', w') - g_b``
plus ``omega x v``, the part of the acceleration that the derivatives of the
body-frame velocity components leave out (see :func:`sensors_step`).

The position and velocity the agent sees come from a third-order complementary
filter per axis, the inertial navigation of ArduPilot before its EKF
(``AP_InertialNav``): the accelerometer, rotated by the *estimated* attitude and
corrected by an estimated bias, is integrated to velocity and position, and the
position error against GPS (horizontal, compared with the estimate of the fix's
measurement time to undo its delay, as ``AP_InertialNav`` does with its history of
uncorrected positions) or barometer (vertical) is fed back with gains
``k1 = 3 / tc``, ``k2 = 3 / tc²``, ``k3 = 1 / tc³``. Between two 50 Hz orientation
estimates the estimator's rotation is carried by the gyroscope, as an autopilot's
attitude runs at its IMU's rate, and each step's reading is rotated with the
attitude at the middle of that step. Each step integrates first and then takes the
step's new measurements, so that a measurement at ``t`` meets the estimate at ``t``.
"""

from __future__ import annotations

import math

from simulator.kernels.jit import F64, U64, kernel
from simulator.kernels.layout import (
    C_ACC_SIGMA,
    C_ATT_DECAY,
    C_ATT_SIGMA,
    C_BARO_DECAY,
    C_BARO_SIGMA,
    C_GPS_CM_DECAY,
    C_GPS_CM_DRIVE_H,
    C_GPS_CM_DRIVE_V,
    C_GPS_DELAY,
    C_GPS_RX_SIGMA,
    C_GYR_SIGMA,
    C_K1_XY,
    C_K1_Z,
    C_K2_XY,
    C_K2_Z,
    C_K3_XY,
    C_K3_Z,
    PHI,
    PX,
    PZ,
    S_ACC,
    S_ATT_ERR,
    S_ATT_EST,
    S_BARO_ERR,
    S_BARO_H,
    S_EST_BASE,
    S_EST_BIAS,
    S_EST_CORR,
    S_EST_ERR,
    S_EST_HIST,
    S_EST_VEL,
    S_GPS_COUNT,
    S_GPS_OUT,
    S_GPS_OUT_T,
    S_GPS_PEND,
    S_GPS_PEND_T,
    S_GYR,
    S_PEND_VALID,
    S_ROT,
    S_ROT_MID,
    S_TRANSPORT,
    P,
    U,
)
from simulator.kernels.rng import normal

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@kernel
def common_mode_step(
    gps_common_ned_m: F64, cfg: F64, streams: U64, spares: F64, k: int
) -> None:
    """Advance the GPS error shared by all receivers by one GPS period, in place.

    gps_common_ned_m: (3,) first-order Gauss-Markov processes, one per axis.
    k: index of the world's own stream in ``streams``.
    """
    a = cfg[C_GPS_CM_DECAY]
    gps_common_ned_m[0] = a * gps_common_ned_m[0] + cfg[C_GPS_CM_DRIVE_H] * normal(
        streams, spares, k
    )
    gps_common_ned_m[1] = a * gps_common_ned_m[1] + cfg[C_GPS_CM_DRIVE_H] * normal(
        streams, spares, k
    )
    gps_common_ned_m[2] = a * gps_common_ned_m[2] + cfg[C_GPS_CM_DRIVE_V] * normal(
        streams, spares, k
    )


@kernel
def estimate_rotation(sens: F64) -> None:
    """Refresh ``S_ROT`` (body to NED, ZYX) from the orientation estimate."""
    phi = sens[S_ATT_EST]
    theta = sens[S_ATT_EST + 1]
    psi = sens[S_ATT_EST + 2]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    sth = math.sin(theta)
    cth = math.cos(theta)
    spsi = math.sin(psi)
    cpsi = math.cos(psi)
    sens[S_ROT] = cth * cpsi
    sens[S_ROT + 1] = sphi * sth * cpsi - cphi * spsi
    sens[S_ROT + 2] = cphi * sth * cpsi + sphi * spsi
    sens[S_ROT + 3] = cth * spsi
    sens[S_ROT + 4] = sphi * sth * spsi + cphi * cpsi
    sens[S_ROT + 5] = cphi * sth * spsi - sphi * cpsi
    sens[S_ROT + 6] = -sth
    sens[S_ROT + 7] = sphi * cth
    sens[S_ROT + 8] = cphi * cth


@kernel
def propagate_rotation(sens: F64, dt_s: float) -> None:
    """Carry ``S_ROT`` over one step with the gyroscope; write ``S_ROT_MID``.

    ``R ← R · exp([phi]x)`` with ``phi = omega_gyro · dt``, the exponential to second
    order (``I + [phi]x + [phi]x² / 2``; at 200 Hz and the model's 150 deg/s per
    axis, ``|phi| < 0.02`` and the neglected ``|phi|³ / 6`` about 1e-6 per step, and
    the next orientation estimate replaces the product anyway). ``S_ROT_MID`` is the
    mean of the rotations at the start and the end of the step.

    sens: (SENS_SIZE,) row: reads ``S_GYR``, updates ``S_ROT``, writes ``S_ROT_MID``.
    """
    fx = sens[S_GYR] * dt_s
    fy = sens[S_GYR + 1] * dt_s
    fz = sens[S_GYR + 2] * dt_s
    # M = I + [phi]x + [phi]x^2 / 2 = (1 - |phi|^2 / 2) I + [phi]x + phi phi^T / 2.
    d = 1.0 - 0.5 * (fx * fx + fy * fy + fz * fz)
    m00 = d + 0.5 * fx * fx
    m11 = d + 0.5 * fy * fy
    m22 = d + 0.5 * fz * fz
    m01 = -fz + 0.5 * fx * fy
    m10 = fz + 0.5 * fx * fy
    m02 = fy + 0.5 * fx * fz
    m20 = -fy + 0.5 * fx * fz
    m12 = -fx + 0.5 * fy * fz
    m21 = fx + 0.5 * fy * fz
    for row in range(3):
        b = S_ROT + 3 * row
        r0 = sens[b]
        r1 = sens[b + 1]
        r2 = sens[b + 2]
        n0 = r0 * m00 + r1 * m10 + r2 * m20
        n1 = r0 * m01 + r1 * m11 + r2 * m21
        n2 = r0 * m02 + r1 * m12 + r2 * m22
        c = S_ROT_MID + 3 * row
        sens[c] = 0.5 * (r0 + n0)
        sens[c + 1] = 0.5 * (r1 + n1)
        sens[c + 2] = 0.5 * (r2 + n2)
        sens[b] = n0
        sens[b + 1] = n1
        sens[b + 2] = n2


@kernel
def transport_acceleration(x: F64, out: F64) -> None:
    """``omega x v`` of the true body rates and body velocity [m/s²], body frame.

    The model's ``(u', v', w')`` are the derivatives of the body-frame velocity
    components; the acceleration of the vehicle in the (inertial) NED frame, in body
    axes, is ``(u', v', w') + omega x v`` (Coriolis' theorem), which is what a
    strapdown accelerometer senses on top of gravity.

    x: (13,) true state. out: (3,) written in place.
    """
    u = x[U]
    v = x[U + 1]
    w = x[U + 2]
    p = x[P]
    q = x[P + 1]
    r = x[P + 2]
    out[0] = q * w - r * v
    out[1] = r * u - p * w
    out[2] = p * v - q * u


@kernel
def reset_estimator(
    sens: F64, x: F64, gps_common_ned_m: F64, t_s: float, specific_force: F64
) -> None:
    """Initialise one vehicle's sensors at rest, as after a calibration.

    The Gauss-Markov errors of orientation and barometer start at zero (the
    autopilot zeroes them at power-up); the position estimate starts at what the GPS
    says, velocity and bias at zero. No fix has been delivered yet.

    sens: (SENS_SIZE,) row written in place. x: (13,) true state.
    """
    sens[:] = 0.0
    for j in range(3):
        sens[S_ATT_EST + j] = x[PHI + j]
        sens[S_ACC + j] = specific_force[j]
        fix = x[PX + j] + gps_common_ned_m[j]
        sens[S_GPS_OUT + j] = fix
        sens[S_GPS_PEND + j] = fix
        sens[S_EST_BASE + j] = fix
        sens[S_EST_HIST + j] = fix
    sens[S_BARO_H] = -x[PZ]
    sens[S_EST_BASE + 2] = x[PZ]
    sens[S_EST_HIST + 2] = x[PZ]
    sens[S_GPS_OUT_T] = t_s
    sens[S_GPS_PEND_T] = t_s
    transport_acceleration(x, sens[S_TRANSPORT : S_TRANSPORT + 3])
    for j in range(3):
        sens[S_ACC + j] += sens[S_TRANSPORT + j]
    estimate_rotation(sens)


@kernel
def sensors_step(
    sens: F64,
    x: F64,
    specific_force: F64,
    gps_common_ned_m: F64,
    cfg: F64,
    g_mps2: float,
    dt_s: float,
    t_s: float,
    att_tick: bool,
    baro_tick: bool,
    gps_tick: bool,
    streams: U64,
    spares: F64,
    i: int,
) -> None:
    """One step of vehicle ``i``'s sensors and estimator, after its dynamics.

    The accelerometer senses the specific force of the step:
    ``specific_force`` (the spec's ``(u', v', w') - g_b``, from the step's mean
    derivatives) plus the step's mean of ``omega x v`` (trapezoid of its values at
    the start and the end of the step; see :func:`transport_acceleration`). Without
    that term the reading is not the acceleration of the vehicle: rotated to NED it
    misses ``R (omega x v)``, which a tilting, moving vehicle rectifies into a bias
    of a good fraction of a m/s² on the vertical axis, and the estimate of height
    diverged by metres in a tilt manoeuvre.

    sens: (SENS_SIZE,) row updated in place. x: (13,) true state at ``t_s``.
    specific_force: (3,) ``(u', v', w') - g_b`` of the step (body) [m/s²].
    """
    acc_sigma = cfg[C_ACC_SIGMA]
    gyr_sigma = cfg[C_GYR_SIGMA]
    # omega x v at the start of the step, then at its end (kept for the next step).
    t0 = sens[S_TRANSPORT]
    t1 = sens[S_TRANSPORT + 1]
    t2 = sens[S_TRANSPORT + 2]
    transport_acceleration(x, sens[S_TRANSPORT : S_TRANSPORT + 3])
    for j in range(3):
        start = t0 if j == 0 else (t1 if j == 1 else t2)
        transport = 0.5 * (start + sens[S_TRANSPORT + j])
        sens[S_ACC + j] = (
            specific_force[j] + transport + acc_sigma * normal(streams, spares, i)
        )
        sens[S_GYR + j] = x[P + j] + gyr_sigma * normal(streams, spares, i)
    # Inertial navigation over the step, from the estimate at its start (t_s - dt)
    # to its end: the accelerometer rotated to NED with the attitude at the middle
    # of the step, plus gravity, with the errors held since the last measurements.
    propagate_rotation(sens, dt_s)
    ax = sens[S_ACC]
    ay = sens[S_ACC + 1]
    az = sens[S_ACC + 2]
    a_n = sens[S_ROT_MID] * ax + sens[S_ROT_MID + 1] * ay + sens[S_ROT_MID + 2] * az
    a_e = sens[S_ROT_MID + 3] * ax + sens[S_ROT_MID + 4] * ay + sens[S_ROT_MID + 5] * az
    a_d = (
        sens[S_ROT_MID + 6] * ax
        + sens[S_ROT_MID + 7] * ay
        + sens[S_ROT_MID + 8] * az
        + g_mps2
    )
    for j in range(3):
        if j < 2:
            k1 = cfg[C_K1_XY]
            k2 = cfg[C_K2_XY]
            k3 = cfg[C_K3_XY]
        else:
            k1 = cfg[C_K1_Z]
            k2 = cfg[C_K2_Z]
            k3 = cfg[C_K3_Z]
        acc = a_n if j == 0 else (a_e if j == 1 else a_d)
        err = sens[S_EST_ERR + j]
        sens[S_EST_BIAS + j] += err * k3 * dt_s
        sens[S_EST_VEL + j] += err * k2 * dt_s
        sens[S_EST_CORR + j] += err * k1 * dt_s
        dv = (acc + sens[S_EST_BIAS + j]) * dt_s
        sens[S_EST_BASE + j] += (sens[S_EST_VEL + j] + 0.5 * dv) * dt_s
        sens[S_EST_VEL + j] += dv

    if att_tick:
        decay = cfg[C_ATT_DECAY]
        sigma = cfg[C_ATT_SIGMA]
        for j in range(3):
            e = decay * sens[S_ATT_ERR + j] + sigma * normal(streams, spares, i)
            sens[S_ATT_ERR + j] = e
            sens[S_ATT_EST + j] = x[PHI + j] + e
        yaw = sens[S_ATT_EST + 2]
        if yaw >= _PI or yaw < -_PI:
            sens[S_ATT_EST + 2] = (yaw + _PI) % _TWO_PI - _PI
        estimate_rotation(sens)
    if baro_tick:
        e = cfg[C_BARO_DECAY] * sens[S_BARO_ERR] + cfg[C_BARO_SIGMA] * normal(
            streams, spares, i
        )
        sens[S_BARO_ERR] = e
        sens[S_BARO_H] = -x[PZ] + e
        # Vertical channel: the barometer arrives without delay.
        sens[S_EST_ERR + 2] = -sens[S_BARO_H] - (
            sens[S_EST_BASE + 2] + sens[S_EST_CORR + 2]
        )
    if gps_tick:
        delayed = cfg[C_GPS_DELAY] > 0.0
        if delayed and sens[S_PEND_VALID] > 0.0:
            for j in range(3):
                sens[S_GPS_OUT + j] = sens[S_GPS_PEND + j]
            sens[S_GPS_OUT_T] = sens[S_GPS_PEND_T]
            sens[S_GPS_COUNT] += 1.0
            for j in range(2):
                sens[S_EST_ERR + j] = sens[S_GPS_OUT + j] - (
                    sens[S_EST_HIST + j] + sens[S_EST_CORR + j]
                )
        rx = cfg[C_GPS_RX_SIGMA]
        for j in range(3):
            sens[S_GPS_PEND + j] = (
                x[PX + j] + gps_common_ned_m[j] + rx * normal(streams, spares, i)
            )
            sens[S_EST_HIST + j] = sens[S_EST_BASE + j]
        sens[S_GPS_PEND_T] = t_s
        sens[S_PEND_VALID] = 1.0
        if not delayed:
            for j in range(3):
                sens[S_GPS_OUT + j] = sens[S_GPS_PEND + j]
            sens[S_GPS_OUT_T] = t_s
            sens[S_GPS_COUNT] += 1.0
            for j in range(2):
                sens[S_EST_ERR + j] = sens[S_GPS_OUT + j] - (
                    sens[S_EST_BASE + j] + sens[S_EST_CORR + j]
                )
