"""MIL-F-8785C mean wind shear and turbulence filter (spec, "Wind").

The formulas are written in feet, as in the specification; inputs and outputs
cross in SI and the conversion happens here.
"""

from __future__ import annotations

import math

import numpy as np

from simulator.kernels.jit import F64, U64, kernel
from simulator.kernels.rng import normal

FT_PER_M = 1.0 / 0.3048
M_PER_FT = 0.3048


@kernel
def shear_speed_mps(height_m: float, w20_mps: float, z0_ft: float) -> float:
    """Mean wind speed at ``height_m`` above ground (MIL-F-8785C log profile) [m/s].

    ``W(h) = W20 ln(h / z0) / ln(20 / z0)`` with ``h`` in feet; zero below 0.05 ft
    and, where the logarithm turns negative (0.05 ft < h < z0), zero as well.
    """
    h_ft = height_m * FT_PER_M
    if h_ft < 0.05:
        return 0.0
    speed = w20_mps * math.log(h_ft / z0_ft) / math.log(20.0 / z0_ft)
    return max(speed, 0.0)


@kernel
def turbulence_sigmas_lengths(height_ft: float, w20_mps: float, out: F64) -> None:
    """Turbulence intensities [m/s] and scale lengths [ft] at ``height_ft``.

    out: (6,) written with ``sigma_u, sigma_v, sigma_w, L_u, L_v, L_w``.
    """
    s = 0.177 + 0.000823 * height_ft
    sigma_uv = 0.1 * w20_mps / s**0.4
    length_uv = height_ft / s**1.2
    out[0] = sigma_uv
    out[1] = sigma_uv
    out[2] = 0.1 * w20_mps
    out[3] = length_uv
    out[4] = length_uv
    out[5] = height_ft


@kernel
def turbulence_step(
    gust_mps: F64,
    height_m: float,
    airspeed_mps: float,
    dt_s: float,
    w20_mps: float,
    min_height_ft: float,
    max_height_ft: float,
    streams: U64,
    spares: F64,
    i: int,
    work: F64,
) -> None:
    """Advance one vehicle's gust by one step of the first-order filter, in place.

    ``x <- (1 - V dt / L) x + sqrt(2 V dt / L) sigma eta`` per axis of the frame
    aligned with the mean wind. The height is held inside MIL-F-8785C's
    low-altitude range ``[min_height_ft, max_height_ft]`` so that the scale lengths
    stay positive near the ground; ``V dt / L`` is held at most 1.

    gust_mps: (3,) along-wind, cross-wind, vertical (down) gust [m/s].
    work: (6,) scratch.
    """
    h_ft = min(max(height_m * FT_PER_M, min_height_ft), max_height_ft)
    turbulence_sigmas_lengths(h_ft, w20_mps, work)
    v_ftps = airspeed_mps * FT_PER_M
    for axis in range(3):
        a = min(v_ftps * dt_s / work[3 + axis], 1.0)
        gust_mps[axis] = (1.0 - a) * gust_mps[axis] + math.sqrt(2.0 * a) * work[
            axis
        ] * normal(streams, spares, i)


@kernel
def turbulence_initial(
    gust_mps: F64,
    height_m: float,
    w20_mps: float,
    min_height_ft: float,
    max_height_ft: float,
    streams: U64,
    spares: F64,
    i: int,
    work: F64,
) -> None:
    """Draw a gust from the filter's stationary distribution at ``height_m``.

    Starting in the stationary state spares a start-up transient as long as the
    correlation time (``L / V``, over a minute for a hovering vehicle).
    gust_mps: (3,) written in place. work: (6,) scratch.
    """
    h_ft = min(max(height_m * FT_PER_M, min_height_ft), max_height_ft)
    turbulence_sigmas_lengths(h_ft, w20_mps, work)
    for axis in range(3):
        gust_mps[axis] = work[axis] * normal(streams, spares, i)


@kernel
def turbulence_series(
    out_mps: F64,
    height_m: float,
    airspeed_mps: float,
    dt_s: float,
    w20_mps: float,
    min_height_ft: float,
    max_height_ft: float,
    streams: U64,
    spares: F64,
    i: int,
) -> None:
    """Run the filter at a fixed height and airspeed: validation and plots.

    out_mps: (T, 3) written with T successive gusts, starting stationary.
    """
    work = np.empty(6)
    gust = np.empty(3)
    turbulence_initial(
        gust, height_m, w20_mps, min_height_ft, max_height_ft, streams, spares, i, work
    )
    for t in range(out_mps.shape[0]):
        turbulence_step(
            gust,
            height_m,
            airspeed_mps,
            dt_s,
            w20_mps,
            min_height_ft,
            max_height_ft,
            streams,
            spares,
            i,
            work,
        )
        for axis in range(3):
            out_mps[t, axis] = gust[axis]
