"""Numba kernels of the path-integral planner: array functions only, no state, no I/O.

This is the only module of ``groundstation`` that imports numba. Everything here is a
deterministic function of its array and scalar inputs and of a seed; the orchestration
(buffers, configuration, warm start) lives in ``mppi.py``.

Dimension legend (short names are allowed inside kernels only):

    K  samples (sampled noise sequences)        T  horizon steps of dt seconds
    M  vehicles                                 D  = 2 control dims (east, north)
    C  chunks: the K samples are cut into C fixed, contiguous chunks; a chunk is the
       unit of parallel work, so results do not depend on the number of threads.

Model (the paper's Eq. 3, discretised with semi-implicit Euler, per vehicle):

    v_{s+1} = v_s + u_s dt + dxi_s,    dxi_s ~ N(0, sigma_u^2 dt I)
    p_{s+1} = p_s + v_{s+1} dt

Path cost of sample k under the importance control u (DESIGN section 5):

    S_k = sum_s [ r(x_{s+1}) dt + 1/2 u_s' R u_s dt + gamma u_s' R dxi_{k,s} ],
    R = lambda / sigma_u^2 I

The state cost is evaluated at x_1 .. x_T: r(x_0) is the same for every sample and does
not change the weights. The weighted noise sum_k w_k dxi_k is accumulated on the fly,
chunk by chunk, with a running minimum cost (a streaming log-sum-exp), so the noise is
never stored for all samples: the working set of a chunk is T x M x D numbers.

Noise comes from a counter-based generator: sample k, step t, vehicle m draws the
SplitMix64 hash of (key(seed, tick), counter(k, t, m)), turned into two Gaussians by
Box-Muller, one per control dim. The same seed and tick give the same numbers whatever
the number of threads.

Threading: numba's OpenMP layer busy-waits by default, which starves the other
processes of a ground station on a 2-core machine (DESIGN section 5). Unless the
deployment says otherwise, this module asks for ``OMP_WAIT_POLICY=PASSIVE`` before numba
loads its threading layer (see docs/planner-tuning.md, "Threading").
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("KMP_BLOCKTIME", "0")

from typing import Any

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import extending, njit, prange, types

COST_HOLDING = 0
"""r_HP; params: (vmin_mps, vmax_mps, radius_m, c_hit, min_distance_m)."""
COST_QUADRATIC = 1
"""r = q_p |p|^2 + q_v |v|^2 summed over vehicles; params: (q_p, q_v)."""

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S32 = np.uint64(32)
_LOW32 = np.uint64(0xFFFFFFFF)
_TWO_PI = 2.0 * math.pi
_INV_2_32 = 1.0 / 4294967296.0


@njit(cache=True, nogil=True, inline="always")
def splitmix64(x: np.uint64) -> np.uint64:
    """SplitMix64 finaliser of x + golden ratio (Steele, Lea, Flood 2014)."""
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(cache=True, nogil=True)
def stream_key(seed: int, tick: int) -> np.uint64:
    """The 64-bit key of one replan: a hash of (seed, tick)."""
    return splitmix64(splitmix64(np.uint64(seed)) ^ np.uint64(tick))


@njit(cache=True, nogil=True, inline="always")
def gaussian_pair(key: np.uint64, counter: np.uint64) -> tuple[float, float]:
    """Two independent N(0, 1) numbers from one hash, by Box-Muller."""
    h = splitmix64(key + counter * _GOLDEN)
    u1 = (float(h >> _S32) + 0.5) * _INV_2_32
    u2 = float(h & _LOW32) * _INV_2_32
    r = math.sqrt(-2.0 * math.log(u1))
    a = _TWO_PI * u2
    return r * math.cos(a), r * math.sin(a)


LANES = 16
"""Samples rolled out together in SIMD lanes (two AVX2 float32 vectors)."""

_H1 = np.uint32(0x7FEB352D)
_H2 = np.uint32(0x846CA68B)
_U16 = np.uint32(16)
_U15 = np.uint32(15)
_U8 = np.uint32(8)
_I23 = np.int32(23)
_I127 = np.int32(127)
_MANT = np.int32(0x007FFFFF)
_ONE_BITS = np.int32(0x3F800000)
_F_2_M24 = np.float32(2.0**-24)
_F_HALF_ULP = np.float32(0.5)
_F_LN2 = np.float32(math.log(2.0))
_F_SQRT2 = np.float32(math.sqrt(2.0))
_F_LOG2E = np.float32(1.0 / math.log(2.0))
_F_LN2_HI = np.float32(0.693359375)
_F_LN2_LO = np.float32(-2.12194440e-4)
_F_QUARTER_TURN = np.float32(math.pi / 2.0)

intrinsic: Any = extending.intrinsic


@intrinsic
def _f32_bits(typingctx, x):  # type: ignore[no-untyped-def]
    """Reinterpret a float32 as int32 (an LLVM bitcast, so it vectorises)."""
    if x != types.float32:
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.bitcast(args[0], ir.IntType(32))

    return types.int32(types.float32), codegen


@intrinsic
def _bits_f32(typingctx, x):  # type: ignore[no-untyped-def]
    """Reinterpret an int32 as float32 (an LLVM bitcast, so it vectorises)."""
    if x != types.int32:
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.bitcast(args[0], ir.FloatType())

    return types.float32(types.int32), codegen


@njit(cache=True, nogil=True)
def f32_bits(x: float) -> int:
    """int32 bit pattern of float32(x) (callable from Python, for tests)."""
    return int(_f32_bits(np.float32(x)))


@njit(cache=True, nogil=True)
def bits_f32(x: int) -> float:
    """float32 with bit pattern int32(x) (callable from Python, for tests)."""
    return float(_bits_f32(np.int32(x)))


@njit(cache=True, nogil=True, inline="always")
def hash32(x: np.uint32) -> np.uint32:
    """lowbias32 integer hash (C. Wellons), a bijection of 32-bit words."""
    x = np.uint32(x ^ (x >> _U16))
    x = np.uint32(x * _H1)
    x = np.uint32(x ^ (x >> _U15))
    x = np.uint32(x * _H2)
    return np.uint32(x ^ (x >> _U16))


@njit(cache=True, nogil=True)
def key_words(
    seed: int, tick: int
) -> tuple[np.uint32, np.uint32, np.uint32, np.uint32]:
    """Four 32-bit key words of one replan, from stream_key(seed, tick)."""
    a = stream_key(seed, tick)
    b = splitmix64(a)
    return (
        np.uint32(a & _LOW32),
        np.uint32(a >> _S32),
        np.uint32(b & _LOW32),
        np.uint32(b >> _S32),
    )


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def log32(x: np.float32) -> np.float32:
    """Natural log of a float32 in (0, 1] by exponent split and an atanh series.

    Relative error below 1e-6 (float32 rounding); no libm call, so it vectorises.
    """
    bits = _f32_bits(x)
    e = np.int32((bits >> _I23) - _I127)
    m = _bits_f32(np.int32((bits & _MANT) | _ONE_BITS))
    # Branch-free centring on [sqrt(1/2), sqrt(2)) (a branch would stop vectorisation).
    big = np.int32(m > _F_SQRT2)
    m = m * (np.float32(1.0) - np.float32(0.5) * np.float32(big))
    e = np.int32(e + big)
    s = (m - np.float32(1.0)) / (m + np.float32(1.0))
    s2 = s * s
    poly = np.float32(1.0) + s2 * (
        np.float32(1.0 / 3.0)
        + s2
        * (np.float32(0.2) + s2 * (np.float32(1.0 / 7.0) + s2 * np.float32(1.0 / 9.0)))
    )
    return np.float32(np.float32(e) * _F_LN2 + np.float32(2.0) * s * poly)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def exp32(x: np.float32) -> np.float32:
    """exp of a float32, clamped to [-87, 88], by 2^n times a degree-6 polynomial.

    Relative error about 1e-7; no libm call, so it vectorises.
    """
    x = min(max(x, np.float32(-87.0)), np.float32(88.0))
    n = np.floor(x * _F_LOG2E + np.float32(0.5))
    r = x - n * _F_LN2_HI - n * _F_LN2_LO
    p = np.float32(1.0) + r * (
        np.float32(1.0)
        + r
        * (
            np.float32(0.5)
            + r
            * (
                np.float32(1.0 / 6.0)
                + r
                * (
                    np.float32(1.0 / 24.0)
                    + r * (np.float32(1.0 / 120.0) + r * np.float32(1.0 / 720.0))
                )
            )
        )
    )
    return np.float32(p * _bits_f32(np.int32((np.int32(n) + _I127) << _I23)))


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def sincos_turns32(x: np.float32) -> tuple[np.float32, np.float32]:
    """(cos, sin) of 2 pi x, x in [-0.5, 0.5]: Taylor at a quarter angle, doubled."""
    a = x * _F_QUARTER_TURN
    a2 = a * a
    s = a * (
        np.float32(1.0)
        - a2
        * np.float32(1.0 / 6.0)
        * (
            np.float32(1.0)
            - a2
            * np.float32(1.0 / 20.0)
            * (np.float32(1.0) - a2 * np.float32(1.0 / 42.0))
        )
    )
    c = np.float32(1.0) - a2 * np.float32(0.5) * (
        np.float32(1.0)
        - a2
        * np.float32(1.0 / 12.0)
        * (
            np.float32(1.0)
            - a2
            * np.float32(1.0 / 30.0)
            * (np.float32(1.0) - a2 * np.float32(1.0 / 56.0))
        )
    )
    s, c = np.float32(2.0) * s * c, c * c - s * s
    s, c = np.float32(2.0) * s * c, c * c - s * s
    return c, s


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def gaussian_pair32(
    ctr: np.uint32, k0: np.uint32, k1: np.uint32, k2: np.uint32, k3: np.uint32
) -> tuple[np.float32, np.float32]:
    """Two N(0, 1) float32 numbers for counter ctr under key (k0..k3), Box-Muller."""
    a = hash32(np.uint32(hash32(np.uint32(ctr ^ k0)) + k1))
    b = hash32(np.uint32(hash32(np.uint32(ctr ^ k2)) + k3))
    u1 = (np.float32(np.int32(a >> _U8)) + _F_HALF_ULP) * _F_2_M24
    u2 = np.float32(np.int32(b >> _U8)) * _F_2_M24 - np.float32(0.5)
    r = np.sqrt(np.float32(-2.0) * log32(u1))
    c, s = sincos_turns32(u2)
    return r * c, r * s


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def holding_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add r_HP of each lane to out. px..vy: (M, L) f32; out: (L,) f32."""
    n_veh = px.shape[0]
    n_lanes = px.shape[1]
    vmin = np.float32(params[0])
    vmax = np.float32(params[1])
    radius = np.float32(params[2])
    c_hit = np.float32(params[3])
    dmin2 = np.float32(params[4] * params[4])
    for i in range(n_veh):
        for ln in range(n_lanes):
            speed = np.sqrt(vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln])
            dist = np.sqrt(px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln])
            out[ln] += exp32(speed - vmax) + exp32(vmin - speed) + exp32(dist - radius)
    for i in range(n_veh):
        for k in range(i + 1, n_veh):
            for ln in range(n_lanes):
                dx = px[i, ln] - px[k, ln]
                dy = py[i, ln] - py[k, ln]
                d2 = max(dx * dx + dy * dy, dmin2)
                out[ln] += c_hit / np.sqrt(d2)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def quadratic_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add q_p |p|^2 + q_v |v|^2 summed over vehicles to out (L,)."""
    q_p = np.float32(params[0])
    q_v = np.float32(params[1])
    for i in range(px.shape[0]):
        for ln in range(px.shape[1]):
            out[ln] += q_p * (px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln]) + q_v * (
                vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln]
            )


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def block_state_cost(
    kind: int,
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add the state cost r of every lane to out: the scenario dispatch.

    kind: COST_*; params: (P,) packed f64; px, py, vx, vy: (M, L) f32; out: (L,) f32.
    A new scenario adds a branch here; the sampler does not change.
    """
    if kind == COST_HOLDING:
        holding_block(params, px, py, vx, vy, out)
    else:
        quadratic_block(params, px, py, vx, vy, out)


@njit(cache=True, nogil=True)
def state_cost(kind: int, params: np.ndarray, p: np.ndarray, v: np.ndarray) -> float:
    """State cost r(x) of one joint state.

    kind: COST_HOLDING or COST_QUADRATIC; params: (P,) packed (see costs.py)
    p, v: (M, 2) positions [m] and velocities [m/s]
    """
    m_count = p.shape[0]
    total = 0.0
    if kind == COST_HOLDING:
        vmin = params[0]
        vmax = params[1]
        radius = params[2]
        c_hit = params[3]
        dmin = params[4]
        for i in range(m_count):
            speed = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            dist = math.sqrt(p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1])
            total += math.exp(speed - vmax) + math.exp(vmin - speed)
            total += math.exp(dist - radius)
            for j in range(i + 1, m_count):
                dx = p[i, 0] - p[j, 0]
                dy = p[i, 1] - p[j, 1]
                d = max(math.sqrt(dx * dx + dy * dy), dmin)
                total += c_hit / d
    else:
        q_p = params[0]
        q_v = params[1]
        for i in range(m_count):
            total += q_p * (p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1])
            total += q_v * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
    return total


@njit(cache=True, nogil=True, parallel=True, fastmath=True, error_model="numpy")
def sample_and_weigh(
    p0: np.ndarray,
    v0: np.ndarray,
    u: np.ndarray,
    kind: int,
    params: np.ndarray,
    dt: float,
    noise_variance: float,
    lam: float,
    gamma: float,
    seed: int,
    tick: int,
    scratch_state: np.ndarray,
    scratch_xi: np.ndarray,
    scratch_lane: np.ndarray,
    scratch_cost: np.ndarray,
    out_cost: np.ndarray,
    out_acc: np.ndarray,
    out_stats: np.ndarray,
) -> None:
    """Roll out K noisy control sequences, cost them, accumulate weighted noise.

    Samples run LANES at a time in lock-step (float32, so the loops over lanes are
    SIMD); chunk j holds samples [j * chunk, (j + 1) * chunk), chunk a multiple of
    LANES; lanes past K get an infinite cost and no weight.

    p0, v0: (M, 2) start state (float64); u: (T, M, 2) importance control [m/s^2]
    kind, params: state cost (see block_state_cost)
    dt: step [s]; noise_variance: sigma_u^2 [m^2/s^3]; lam: temperature lambda;
    gamma: weight of the importance-sampling term; seed, tick: select the noise
    scratch_state: (C, 4, M, LANES) f32; scratch_xi: (C, T, M, 2, LANES) f32;
    scratch_lane: (C, LANES) f32; scratch_cost: (C, 2, LANES) f64 (overwritten)
    out_cost: (K,) S_k; out_acc: (C, T, M, 2) sum over chunk j of
    exp(-(S_k - c_j)/lam) dxi_k; out_stats: (C, 3) rows (c_j, sum of those weights,
    sum of their squares), c_j the minimum S_k of chunk j (inf if all were killed).
    """
    n_samples = out_cost.shape[0]
    n_chunks = out_acc.shape[0]
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    per_chunk = (n_samples + n_chunks - 1) // n_chunks
    chunk = ((per_chunk + LANES - 1) // LANES) * LANES
    sig = np.float32(math.sqrt(noise_variance * dt))
    dt32 = np.float32(dt)
    r_gain = lam / noise_variance
    ctrl_cost = 0.0
    for t in range(n_steps):
        for m in range(n_veh):
            ctrl_cost += u[t, m, 0] * u[t, m, 0] + u[t, m, 1] * u[t, m, 1]
    ctrl_cost *= 0.5 * r_gain * dt
    cross = gamma * r_gain
    k0, k1, k2, k3 = key_words(seed, tick)
    stride = np.uint32(n_steps * n_veh)
    for j in prange(n_chunks):
        px = scratch_state[j, 0]
        py = scratch_state[j, 1]
        vx = scratch_state[j, 2]
        vy = scratch_state[j, 3]
        xi = scratch_xi[j]
        tmp = scratch_lane[j]
        s_l = scratch_cost[j, 0]
        w_l = scratch_cost[j, 1]
        acc = out_acc[j]
        acc[:] = 0.0
        c = np.inf
        z0 = 0.0
        z2 = 0.0
        lo = j * chunk
        hi = min(n_samples, lo + chunk)
        for b0 in range(lo, hi, LANES):
            for m in range(n_veh):
                for ln in range(LANES):
                    px[m, ln] = p0[m, 0]
                    py[m, ln] = p0[m, 1]
                    vx[m, ln] = v0[m, 0]
                    vy[m, ln] = v0[m, 1]
            for ln in range(LANES):
                s_l[ln] = ctrl_cost
            for t in range(n_steps):
                for ln in range(LANES):
                    tmp[ln] = 0.0
                for m in range(n_veh):
                    ux = np.float32(u[t, m, 0])
                    uy = np.float32(u[t, m, 1])
                    dvx = ux * dt32
                    dvy = uy * dt32
                    off = np.uint32(t * n_veh + m)
                    xtm = xi[t, m]
                    for ln in range(LANES):
                        ctr = np.uint32(np.uint32(b0 + ln) * stride + off)
                        g0, g1 = gaussian_pair32(ctr, k0, k1, k2, k3)
                        xtm[0, ln] = sig * g0
                        xtm[1, ln] = sig * g1
                    for ln in range(LANES):
                        e0 = xtm[0, ln]
                        e1 = xtm[1, ln]
                        tmp[ln] += ux * e0 + uy * e1
                        vx[m, ln] += dvx + e0
                        vy[m, ln] += dvy + e1
                        px[m, ln] += vx[m, ln] * dt32
                        py[m, ln] += vy[m, ln] * dt32
                for ln in range(LANES):
                    s_l[ln] += cross * tmp[ln]
                    tmp[ln] = 0.0
                block_state_cost(kind, params, px, py, vx, vy, tmp)
                for ln in range(LANES):
                    s_l[ln] += dt * tmp[ln]
            bmin = np.inf
            for ln in range(LANES):
                k = b0 + ln
                if k < hi:
                    out_cost[k] = s_l[ln]
                else:
                    s_l[ln] = np.inf
                bmin = min(bmin, s_l[ln])
            if not bmin < np.inf:
                continue
            if bmin < c:
                scale = math.exp(-(c - bmin) / lam)
                c = bmin
                z0 *= scale
                z2 *= scale * scale
                for t in range(n_steps):
                    for m in range(n_veh):
                        acc[t, m, 0] *= scale
                        acc[t, m, 1] *= scale
            for ln in range(LANES):
                w = math.exp(-(s_l[ln] - c) / lam)
                w_l[ln] = w
                z0 += w
                z2 += w * w
            for ln in range(LANES):
                tmp[ln] = np.float32(w_l[ln])
            for t in range(n_steps):
                for m in range(n_veh):
                    a0 = np.float32(0.0)
                    a1 = np.float32(0.0)
                    for ln in range(LANES):
                        a0 += tmp[ln] * xi[t, m, 0, ln]
                        a1 += tmp[ln] * xi[t, m, 1, ln]
                    acc[t, m, 0] += a0
                    acc[t, m, 1] += a1
        out_stats[j, 0] = c
        out_stats[j, 1] = z0
        out_stats[j, 2] = z2


@njit(cache=True, nogil=True)
def combine_chunks(
    stats: np.ndarray,
    acc: np.ndarray,
    lam: float,
    dt: float,
    u: np.ndarray,
    out_ustar: np.ndarray,
) -> tuple[float, float]:
    """Merge the chunks into u* = u + (1/dt) sum_k w_k dxi_k; return (ESS, min S).

    stats: (C, 3) and acc: (C, T, M, 2) from sample_and_weigh; u: (T, M, 2)
    out_ustar: (T, M, 2) written. If every sample was killed, u* = u and ESS = 0.
    """
    n_chunks = stats.shape[0]
    c = np.inf
    for j in range(n_chunks):
        c = min(c, stats[j, 0])
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    out_ustar[:] = 0.0
    if not c < np.inf:
        out_ustar[:] = u
        return 0.0, c
    z0 = 0.0
    z2 = 0.0
    for j in range(n_chunks):
        if not stats[j, 0] < np.inf:
            continue
        f = math.exp(-(stats[j, 0] - c) / lam)
        z0 += f * stats[j, 1]
        z2 += f * f * stats[j, 2]
        for t in range(n_steps):
            for m in range(n_veh):
                out_ustar[t, m, 0] += f * acc[j, t, m, 0]
                out_ustar[t, m, 1] += f * acc[j, t, m, 1]
    inv = 1.0 / (z0 * dt)
    for t in range(n_steps):
        for m in range(n_veh):
            out_ustar[t, m, 0] = u[t, m, 0] + out_ustar[t, m, 0] * inv
            out_ustar[t, m, 1] = u[t, m, 1] + out_ustar[t, m, 1] * inv
    return z0 * z0 / z2, c


@njit(cache=True, nogil=True)
def rollout_mean(
    p0: np.ndarray, v0: np.ndarray, u: np.ndarray, dt: float, out_path: np.ndarray
) -> None:
    """Noise-free rollout of u from (p0, v0).

    p0, v0: (M, 2); u: (T, M, 2); out_path: (M, T + 1, 2) positions, out_path[:, 0] = p0
    """
    n_steps = u.shape[0]
    for m in range(p0.shape[0]):
        px = p0[m, 0]
        py = p0[m, 1]
        vx = v0[m, 0]
        vy = v0[m, 1]
        out_path[m, 0, 0] = px
        out_path[m, 0, 1] = py
        for t in range(n_steps):
            vx += u[t, m, 0] * dt
            vy += u[t, m, 1] * dt
            px += vx * dt
            py += vy * dt
            out_path[m, t + 1, 0] = px
            out_path[m, t + 1, 1] = py


@njit(cache=True, nogil=True)
def shift_control(
    ustar: np.ndarray, shift: float, repeat_last: bool, out_u: np.ndarray
) -> None:
    """Next importance control: out_u[s] = ustar at step s + shift, the tail filled.

    ustar, out_u: (T, M, 2) (distinct arrays); shift >= 0 in steps (the replan period
    over dt), fractional shifts interpolate linearly between steps. Past the end of
    ustar the control is ustar[T - 1] if repeat_last, else zero.
    """
    n_steps = ustar.shape[0]
    for t in range(n_steps):
        pos = t + shift
        i0 = math.floor(pos)
        frac = pos - i0
        for m in range(ustar.shape[1]):
            for d in range(2):
                if i0 < n_steps:
                    a = ustar[i0, m, d]
                elif repeat_last:
                    a = ustar[n_steps - 1, m, d]
                else:
                    a = 0.0
                if i0 + 1 < n_steps:
                    b = ustar[i0 + 1, m, d]
                elif repeat_last:
                    b = ustar[n_steps - 1, m, d]
                else:
                    b = 0.0
                out_u[t, m, d] = a + frac * (b - a) if frac > 0.0 else a


@njit(cache=True, nogil=True)
def propagate_state(
    p: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    duration: float,
    out_p: np.ndarray,
    out_v: np.ndarray,
) -> None:
    """Constant-acceleration prediction over `duration` seconds (latency compensation).

    p, v, a: (M, 2); out_p, out_v: (M, 2) written (may alias p and v).
    """
    for m in range(p.shape[0]):
        for d in range(2):
            out_p[m, d] = p[m, d] + v[m, d] * duration + 0.5 * a[m, d] * duration**2
            out_v[m, d] = v[m, d] + a[m, d] * duration


@njit(cache=True, nogil=True)
def velocity_command(
    v_ref: np.ndarray, u0: np.ndarray, lead: float, out_cmd: np.ndarray
) -> None:
    """out_cmd = v_ref + u0 * lead, all (M, 2): the paper's v_t' = v_t + (t'-t) u*_t."""
    for m in range(v_ref.shape[0]):
        out_cmd[m, 0] = v_ref[m, 0] + u0[m, 0] * lead
        out_cmd[m, 1] = v_ref[m, 1] + u0[m, 1] * lead


@njit(cache=True, nogil=True)
def all_finite(a: np.ndarray) -> bool:
    """True if every element of the (M, 2) array is finite."""
    for m in range(a.shape[0]):
        for d in range(a.shape[1]):
            if not math.isfinite(a[m, d]):
                return False
    return True


@njit(cache=True, nogil=True)
def normalized_weights(costs: np.ndarray, lam: float, out_w: np.ndarray) -> float:
    """w_k = exp(-(S_k - min S)/lam) / sum; return ESS = 1 / sum w^2.

    costs: (K,) path costs (inf: killed); out_w: (K,) written. If every cost is
    infinite the weights are zero and the ESS is 0.
    """
    c = np.inf
    for k in range(costs.shape[0]):
        c = min(c, costs[k])
    if not c < np.inf:
        out_w[:] = 0.0
        return 0.0
    z = 0.0
    for k in range(costs.shape[0]):
        w = math.exp(-(costs[k] - c) / lam)
        out_w[k] = w
        z += w
    z2 = 0.0
    for k in range(costs.shape[0]):
        out_w[k] /= z
        z2 += out_w[k] * out_w[k]
    return 1.0 / z2


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def gaussian_array(seed: int, tick: int, out: np.ndarray) -> None:
    """Fill out (n, 2) f32 with the sampler's Gaussian pairs for counters 0..n-1."""
    k0, k1, k2, k3 = key_words(seed, tick)
    for i in range(out.shape[0]):
        g0, g1 = gaussian_pair32(np.uint32(i), k0, k1, k2, k3)
        out[i, 0] = g0
        out[i, 1] = g1


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def math32_array(x: np.ndarray, out: np.ndarray) -> None:
    """Evaluate the float32 helpers on x (n,) f32: out (n, 4) = exp32, log32, cos, sin.

    log32 is evaluated at |x| (0 maps to the smallest normal number), the sincos
    at 2 pi x for x in [-0.5, 0.5].
    """
    for i in range(x.shape[0]):
        out[i, 0] = exp32(x[i])
        out[i, 1] = log32(max(abs(x[i]), np.float32(1.1754944e-38)))
        c, s = sincos_turns32(x[i])
        out[i, 2] = c
        out[i, 3] = s


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def state_cost32(kind: int, params: np.ndarray, p: np.ndarray, v: np.ndarray) -> float:
    """r(x) through the sampler's float32 block code, one lane: (M, 2) f64 inputs."""
    m_count = p.shape[0]
    px = np.empty((m_count, 1), dtype=np.float32)
    py = np.empty((m_count, 1), dtype=np.float32)
    vx = np.empty((m_count, 1), dtype=np.float32)
    vy = np.empty((m_count, 1), dtype=np.float32)
    for m in range(m_count):
        px[m, 0] = p[m, 0]
        py[m, 0] = p[m, 1]
        vx[m, 0] = v[m, 0]
        vy[m, 0] = v[m, 1]
    out = np.zeros(1, dtype=np.float32)
    block_state_cost(kind, params, px, py, vx, vy, out)
    return float(out[0])
