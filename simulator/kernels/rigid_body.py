"""The Pelican equations of motion (spec, "Equations"): derivatives and one RK4 step.

Everything is NED and SI; the identified gains act on raw command counts, which the
caller computes once per step (:func:`raw_commands`). Rotation ``R`` below is
body-to-NED for ZYX Euler angles; the spec's ``D`` is its transpose.
"""

from __future__ import annotations

import math

from simulator.kernels.jit import F64, kernel
from simulator.kernels.layout import (
    ODE_SIZE,
    P_ANGLE_PER_COUNT,
    P_CTH0,
    P_CTH1,
    P_CTH2,
    P_CVB0,
    P_CVB1,
    P_G,
    P_KP0,
    P_KP1,
    P_KP2,
    P_KR0,
    P_KR1,
    P_KUV,
    P_KW,
    P_MASS,
    P_RATE_LIM,
    P_TAU0,
    P_TAU1,
    P_TH_COUNTS,
    P_TH_RELAX_BELOW,
    P_VB_MAX,
    P_VB_MIN,
    P_YAW_RATE_PER_COUNT,
)


@kernel
def thrust_cap_n(voltage_v: float, prm: F64) -> float:
    """Battery thrust cap ``Cvb0 + Cvb1 vb`` with ``vb`` clamped to 9..12 V [N]."""
    vb = min(max(voltage_v, prm[P_VB_MIN]), prm[P_VB_MAX])
    cap: float = prm[P_CVB0] + prm[P_CVB1] * vb
    return cap


@kernel
def update_thrust(
    thrust_n: float, throttle: float, cap_n: float, prm: F64, dt_s: float
) -> float:
    """Advance the rotor thrust by one step (spec, thrust map and slew limit).

    Below 300 raw counts the thrust relaxes to the map's target with rate ``tau0``
    (integrated exactly over the step); above, it moves towards the target at no more
    than ``tau1`` N/s. Either way it never exceeds ``cap_n``, the battery's limit.

    Returns:
        ``F_next`` [N], the thrust used by this step's translational dynamics.
    """
    raw = prm[P_TH_COUNTS] * throttle
    target = prm[P_CTH0] + prm[P_CTH1] * raw + prm[P_CTH2] * raw * raw
    if raw < prm[P_TH_RELAX_BELOW]:
        f_next = target + (thrust_n - target) * math.exp(-prm[P_TAU0] * dt_s)
    else:
        max_change = prm[P_TAU1] * dt_s
        f_next = thrust_n + min(max(target - thrust_n, -max_change), max_change)
    f_capped: float = max(min(f_next, cap_n), 0.0)
    return f_capped


@kernel
def derivatives(
    x: F64,
    thrust_n: float,
    pt_raw: float,
    rl_raw: float,
    ya_raw: float,
    air_ned_mps: F64,
    noise: F64,
    prm: F64,
    out: F64,
) -> None:
    """Time derivative of the 12 ODE states (spec, "Equations").

    x: (12,) NED position, Euler angles, body velocity, body rates.
    air_ned_mps: (3,) air velocity (mean wind plus gust) in NED [m/s].
    noise: (6,) process noise added to ``u', v', w', p', q', r'``.
    out: (12,) written in place.
    """
    phi = x[3]
    theta = x[4]
    psi = x[5]
    u = x[6]
    v = x[7]
    w = x[8]
    p = x[9]
    q = x[10]
    r = x[11]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    sth = math.sin(theta)
    cth = math.cos(theta)
    tth = sth / cth
    spsi = math.sin(psi)
    cpsi = math.cos(psi)

    # R = Rz(psi) Ry(theta) Rx(phi), body to NED.
    r00 = cth * cpsi
    r01 = sphi * sth * cpsi - cphi * spsi
    r02 = cphi * sth * cpsi + sphi * spsi
    r10 = cth * spsi
    r11 = sphi * sth * spsi + cphi * cpsi
    r12 = cphi * sth * spsi - sphi * cpsi
    r20 = -sth
    r21 = sphi * cth
    r22 = cphi * cth

    out[0] = r00 * u + r01 * v + r02 * w
    out[1] = r10 * u + r11 * v + r12 * w
    out[2] = r20 * u + r21 * v + r22 * w

    out[3] = p + q * sphi * tth + r * cphi * tth
    out[4] = q * cphi - r * sphi
    out[5] = (q * sphi + r * cphi) / cth

    kp0 = prm[P_KP0]
    kp1 = prm[P_KP1]
    kp2 = prm[P_KP2]
    pd = kp1 * (kp0 * rl_raw - phi) + kp2 * p + noise[3]
    qd = kp1 * (kp0 * pt_raw - theta) + kp2 * q + noise[4]
    rd = prm[P_KR0] * ya_raw + prm[P_KR1] * r + noise[5]
    # Rate saturation at 150 deg/s: no acceleration that would push further out.
    lim = prm[P_RATE_LIM]
    if (p > lim and pd > 0.0) or (p < -lim and pd < 0.0):
        pd = 0.0
    if (q > lim and qd > 0.0) or (q < -lim and qd < 0.0):
        qd = 0.0
    out[9] = pd
    out[10] = qd
    out[11] = rd

    # Air velocity and gravity in the body frame: D = R^T.
    an = air_ned_mps[0]
    ae = air_ned_mps[1]
    ad = air_ned_mps[2]
    wu = r00 * an + r10 * ae + r20 * ad
    wv = r01 * an + r11 * ae + r21 * ad
    ww = r02 * an + r12 * ae + r22 * ad
    g = prm[P_G]
    kuv = prm[P_KUV]
    out[6] = -q * w + r * v + g * r20 + kuv * (u - wu) + noise[0]
    out[7] = -r * u + p * w + g * r21 + kuv * (v - wv) + noise[1]
    out[8] = (
        -p * v
        + q * u
        + g * r22
        - thrust_n / prm[P_MASS]
        + prm[P_KW] * (w - ww)
        + noise[2]
    )


@kernel
def raw_commands(
    pitch_rad: float, roll_rad: float, yaw_rate_radps: float, prm: F64, out: F64
) -> None:
    """Convert the SI attitude inputs to the autopilot's raw counts (spec).

    out: (3,) written in place with ``pt_raw, rl_raw, ya_raw``.
    """
    out[0] = -pitch_rad / prm[P_ANGLE_PER_COUNT]
    out[1] = -roll_rad / prm[P_ANGLE_PER_COUNT]
    out[2] = -yaw_rate_radps / prm[P_YAW_RATE_PER_COUNT]


@kernel
def rk4_step(
    x: F64,
    thrust_n: float,
    raw: F64,
    air_ned_mps: F64,
    noise: F64,
    prm: F64,
    dt_s: float,
    work: F64,
    mean_derivative: F64,
) -> None:
    """Advance the 12 ODE states ``x`` by one classical Runge-Kutta step, in place.

    The thrust, the commands, the air velocity and the process noise are held over
    the step (zero-order hold, as QRSim does).

    x: (>=12,) state row (only the first 12 values are touched).
    raw: (3,) raw commands from :func:`raw_commands`.
    work: (5, 12) scratch: the four stages and a temporary state.
    mean_derivative: (12,) written with the step's weighted mean derivative, from
        which the caller reads the accelerometer's ``(u', v', w')``.
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    pt_raw = raw[0]
    rl_raw = raw[1]
    ya_raw = raw[2]
    derivatives(x, thrust_n, pt_raw, rl_raw, ya_raw, air_ned_mps, noise, prm, k1)
    for j in range(ODE_SIZE):
        tmp[j] = x[j] + 0.5 * dt_s * k1[j]
    derivatives(tmp, thrust_n, pt_raw, rl_raw, ya_raw, air_ned_mps, noise, prm, k2)
    for j in range(ODE_SIZE):
        tmp[j] = x[j] + 0.5 * dt_s * k2[j]
    derivatives(tmp, thrust_n, pt_raw, rl_raw, ya_raw, air_ned_mps, noise, prm, k3)
    for j in range(ODE_SIZE):
        tmp[j] = x[j] + dt_s * k3[j]
    derivatives(tmp, thrust_n, pt_raw, rl_raw, ya_raw, air_ned_mps, noise, prm, k4)
    for j in range(ODE_SIZE):
        d = (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0
        mean_derivative[j] = d
        x[j] += dt_s * d
