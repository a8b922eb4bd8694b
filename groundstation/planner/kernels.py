"""Numba kernels of the path-integral planner: array functions only, no state, no I/O.

This is the only module of ``groundstation`` that imports numba. Every kernel is a
deterministic function of its array and scalar inputs and of a seed; the
orchestration (buffers, configuration, warm start) lives in ``mppi.py``.

One file on purpose: numba's on-disk cache re-validates a cached function against
its own source file only, so a kernel that inlines helpers from another module would
keep stale machine code after that module changed. Sections: 1. counter-based noise
and vectorisable float32 math; 2. scenario state costs on blocks of lanes; 3. the
samplers and the small kernels the orchestrator calls.

Dimension legend (short names are allowed inside kernels only):

    K  samples (sampled noise sequences)        T  horizon steps of dt seconds
    M  vehicles                                 D  = 2 control dims (east, north)
    C  chunks: the K samples are cut into C fixed, contiguous chunks; a chunk is the
       unit of parallel work, so results do not depend on the number of threads.

Model (the paper's Eq. 3, discretised with semi-implicit Euler, per vehicle):

    v_{s+1} = v_s + u_s dt + dxi_s,    dxi_s ~ N(0, sigma_u^2 dt I)
    p_{s+1} = p_s + v_{s+1} dt

Path cost of sample k under the importance control u (docs/architecture.md,
"Planner"):

    S_k = sum_s [ r(x_{s+1}) dt + 1/2 u_s' R u_s dt + gamma u_s' R dxi_{k,s} ],
    R = lambda / sigma_u^2 I

The state cost is evaluated at x_1 .. x_T: r(x_0) is the same for every sample and does
not change the weights. The weighted noise sum_k w_k dxi_k is accumulated on the fly,
chunk by chunk, with a running minimum cost (a streaming log-sum-exp), so the noise is
never stored for all samples: the working set of a chunk is T x M x D numbers.

Noise comes from a counter-based generator: sample k, step t, vehicle m hashes
counter(k, t, m) under a key derived from (seed, tick), turned into two Gaussians by
Box-Muller, one per control dim (gaussian_pair32). The same seed and
tick give the same numbers whatever the number of threads.

Threading: see ``groundstation.planner`` (OMP_WAIT_POLICY=PASSIVE by default).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import (  # type: ignore[attr-defined]
    config,
    extending,
    get_thread_id,
    njit,
    prange,
    types,
)

from groundstation.planner import simd

# ---------------------------------------------------------------------------
# 1. Numba kernels, part 1: counter-based noise and vectorisable float32 math.
#
# Array-free scalar functions inlined into the samplers of ``kernels.py``: a
# counter-based generator (SplitMix64 for the key, lowbias32 for the counters) turned
# into Gaussians by Box-Muller, and float32 ``exp``, ``log``, ``1/sqrt`` and ``sincos``
# written without libm calls or divisions so that LLVM vectorises the loops over
# sample lanes (there is no SVML here). Accuracy: relative errors of 1e-6 or better,
# checked by tests/unit/planner/test_kernels.py. Only the planner's kernel modules
# import numba (the threading layer is configured in ``groundstation.planner``).
# ---------------------------------------------------------------------------

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S32 = np.uint64(32)
_LOW32 = np.uint64(0xFFFFFFFF)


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


def _compiled_features() -> str:
    """The feature string numba's CPU target compiles with (part of its cache key)."""
    from numba.core.registry import cpu_target

    return str(cpu_target.target_context.codegen().magic_tuple()[2])


LANES = 16 * simd.vector_bits(_compiled_features()) // 32
"""Samples rolled out together in SIMD lanes: sixteen float32 vectors, 128 lanes with
AVX2 and 256 with AVX-512. Loops this long amortise their set-up (at 16 lanes the
block loops cost more than the maths), and sixteen vectors of the machine's width
were the fastest block measured (docs/planner-tuning.md, "Speed", fifth and sixth
passes). The set of samples does not depend on it (antithetic pairs are numbered
across blocks)."""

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
_F_TINY_Q = np.float32(1e-30)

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


_LOGF_P = (
    np.float32(7.0376836292e-2),
    np.float32(-1.1514610310e-1),
    np.float32(1.1676998740e-1),
    np.float32(-1.2420140846e-1),
    np.float32(1.4249322787e-1),
    np.float32(-1.6668057665e-1),
    np.float32(2.0000714765e-1),
    np.float32(-2.4999993993e-1),
    np.float32(3.3333331174e-1),
)
"""Cephes logf minimax polynomial for log(1 + x), x in [sqrt(1/2) - 1, sqrt(2) - 1]."""


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def log32(x: np.float32) -> np.float32:
    """Natural log of a positive normal float32: exponent split, Cephes polynomial.

    Relative error about 1e-7; no libm call and no division, so it vectorises.
    """
    bits = _f32_bits(x)
    e = np.int32((bits >> _I23) - _I127)
    m = _bits_f32(np.int32((bits & _MANT) | _ONE_BITS))
    # Branch-free centring on [sqrt(1/2), sqrt(2)) (a branch would stop vectorisation).
    big = np.int32(m > _F_SQRT2)
    m = m * (np.float32(1.0) - np.float32(0.5) * np.float32(big))
    e = np.int32(e + big)
    y = m - np.float32(1.0)
    z = y * y
    # Estrin's scheme: four independent pairs, then two levels (a shorter dependency
    # chain than Horner's nine steps; 5 % faster in the noise loop)
    z2 = z * z
    p87 = _LOGF_P[7] * y + _LOGF_P[8]
    p65 = _LOGF_P[5] * y + _LOGF_P[6]
    p43 = _LOGF_P[3] * y + _LOGF_P[4]
    p21 = _LOGF_P[1] * y + _LOGF_P[2]
    p = ((_LOGF_P[0] * z + p21) * z + p43) * z2 + (p65 * z + p87)
    r = y + (y * z * p - np.float32(0.5) * z)
    return np.float32(np.float32(e) * _F_LN2 + r)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def rsqrt32(x: np.float32) -> np.float32:
    """1 / sqrt(x) for a positive normal float32.

    Written as a division by sqrt under fastmath: LLVM turns it into the hardware
    estimate (vrsqrtps, 12 bits) plus one Newton step, relative error about 2e-7,
    without the slow sqrt and divide instructions, in vectorised loops.
    """
    return np.float32(np.float32(1.0) / np.sqrt(x))


_EXPF_P = (
    np.float32(1.0000001192092896),
    np.float32(0.9999997019767761),
    np.float32(0.4999889135360718),
    np.float32(0.16667576134204865),
    np.float32(0.04191562905907631),
    np.float32(0.00829761940985918),
)
"""exp(r) on [-ln2 / 2, ln2 / 2], degree 5: minimax for relative error (Lawson's
iteration on 4001 Chebyshev points, float64, rounded to float32)."""


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def exp32(x: np.float32) -> np.float32:
    """exp of a float32, clamped to [-87, 88], by 2^n times a degree-5 polynomial.

    The polynomial is the minimax (relative error) fit on [-ln2 / 2, ln2 / 2]: one
    multiply-add fewer than Taylor's degree 6, as accurate in float32 (relative
    error 2.1e-7 against 2.4e-7). No libm call, so it vectorises.
    """
    x = min(max(x, np.float32(-87.0)), np.float32(88.0))
    n = np.floor(x * _F_LOG2E + np.float32(0.5))
    r = x - n * _F_LN2_HI - n * _F_LN2_LO
    p = _EXPF_P[0] + r * (
        _EXPF_P[1]
        + r * (_EXPF_P[2] + r * (_EXPF_P[3] + r * (_EXPF_P[4] + r * _EXPF_P[5])))
    )
    return np.float32(p * _bits_f32(np.int32((np.int32(n) + _I127) << _I23)))


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def exp_pair32(x: np.float32) -> tuple[np.float32, np.float32]:
    """(exp(x), exp(-x)) of a float32 clamped to [-87, 87], from one range reduction.

    exp32's polynomial split into its even and odd parts, p(r) = e(r^2) + r o(r^2):
    p(-r) = e - r o is the same fit for exp(-r) on the same symmetric interval, so
    both have exp32's accuracy, and the pair costs one exp and three operations
    instead of an exp and a division (whose latency sat on the speed term's chain).
    """
    x = min(max(x, np.float32(-87.0)), np.float32(87.0))
    n = np.floor(x * _F_LOG2E + np.float32(0.5))
    r = x - n * _F_LN2_HI - n * _F_LN2_LO
    r2 = r * r
    even = _EXPF_P[0] + r2 * (_EXPF_P[2] + r2 * _EXPF_P[4])
    odd = r * (_EXPF_P[1] + r2 * (_EXPF_P[3] + r2 * _EXPF_P[5]))
    ni = np.int32(n)
    up = _bits_f32(np.int32((ni + _I127) << _I23))
    down = _bits_f32(np.int32((_I127 - ni) << _I23))
    return np.float32((even + odd) * up), np.float32((even - odd) * down)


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
    # two keyed rounds: a is a bijection of the counter, b a bijection of a
    a = hash32(np.uint32(np.uint32(ctr ^ k0) + k1))
    b = hash32(np.uint32(np.uint32(a ^ k2) + k3))
    u1 = (np.float32(np.int32(a >> _U8)) + _F_HALF_ULP) * _F_2_M24
    u2 = np.float32(np.int32(b >> _U8)) * _F_2_M24 - np.float32(0.5)
    # u1 rounds to 1 for the top counter values: q = 0 would give 0 * inf below
    q = max(np.float32(-2.0) * log32(u1), _F_TINY_Q)
    r = q * rsqrt32(q)
    c, s = sincos_turns32(u2)
    return r * c, r * s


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
    """Evaluate the float32 helpers on x (n,) f32: out (n, 6) = exp32, log32, cos,
    sin, and exp_pair32's exp(x), exp(-x).

    log32 is evaluated at |x| (0 maps to the smallest normal number), the sincos
    at 2 pi x for x in [-0.5, 0.5].
    """
    for i in range(x.shape[0]):
        out[i, 0] = exp32(x[i])
        out[i, 1] = log32(max(abs(x[i]), np.float32(1.1754944e-38)))
        c, s = sincos_turns32(x[i])
        out[i, 2] = c
        out[i, 3] = s
        up, down = exp_pair32(x[i])
        out[i, 4] = up
        out[i, 5] = down


# ---------------------------------------------------------------------------
# 2. Numba kernels, part 2: the scenarios' state costs, evaluated on blocks of lanes.
#
# A scenario's state cost is a ``*_block`` function that adds r(x) of each of LANES
# sampled joint states to a lane accumulator, in float32, plus (if the scenario has a
# world that moves inside the rollouts, as the mouse does) an ``advance_*`` function.
# ``block_state_cost`` and ``block_advance_world`` dispatch on the cost code; adding a
# scenario adds a branch there and leaves the samplers untouched.
#
# Block shapes: px, py, vx, vy (M, LANES) f32; world (WORLD_ROWS, LANES) f32 (its rows
# from SCRATCH_ROW are the state costs' scratch); out (M, LANES) f32, the cost of each
# vehicle. Pair terms come from a pair list (P, 2) int64 of (i, j):
# ``both = 0`` adds a pair's cost to vehicle i only (the exact mode: the sum over
# vehicles is r), ``both = 1`` to both (the swarm mode's per-vehicle local costs).
# A hard constraint adds KILL to a lane; the samplers turn a path cost at or above
# KILLED into +inf (a killed particle, zero weight).
# ---------------------------------------------------------------------------

COST_HOLDING = 0
"""r_HP; params: (vmin_mps, vmax_mps, radius_m, c_hit, min_distance_m, two_sided,
ring_exp_up_to_m)."""
COST_QUADRATIC = 1
"""r = q_p |p|^2 + q_v |v|^2 summed over vehicles; params: (q_p, q_v)."""
COST_CAT_MOUSE = 2
"""r_CM = r_HP + sum_i (w |p_i - p_mouse| + c_mouse / |p_i - p_mouse|); params: r_HP's
five, vmax_mouse, w, c_mouse; world rows: mouse east, north, and two scratch
rows."""
COST_DRUNKEN = 3
"""w dist(p, target) + kill inside boxes; params: tx, ty, w, n_boxes, then per box
(x_min, x_max, y_min, y_max), then the distance flag (0 straight line, 1 geodesic
grid: x_0, y_0, 1 / step, n_x, n_y and the n_x * n_y values, x-major)."""
COST_FORMATION = 4
"""r_FT: goal, formation-keeping, speed and pair terms; params: gx, gy, w_g, w_f,
vmax, c_hit, min_distance, delta, n_slots, then (s_x, s_y) per slot
(costs.FormationTransitParams)."""

WORLD_ROWS = 6
"""Rows of the per-lane world block: the scenario's moving world (the mouse needs
four, rows 0-3) and, from SCRATCH_ROW, two scratch rows for the state costs."""
SCRATCH_ROW = 4
"""First of the world block's two state-cost scratch rows (holding_block's speeds
and distances of one vehicle, formation_block's centroid)."""
KILL = np.float32(1e30)
KILLED = 1e29

_F_TINY = np.float32(1e-30)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def holding_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
    scratch: np.ndarray,
    two_sided: bool = False,
) -> None:
    """Add r_HP's terms to each vehicle's lane costs (see the module docstring).

    scratch: (2, LANES) f32, overwritten (the world block's scratch rows).
    two_sided: exp(| |p| - d |) for the ring term (HoldingPatternParams.two_sided),
    growing linearly beyond x0 = params[6] metres off the ring:
    exp(x0) (1 + |x| - x0) (HoldingPatternParams.ring_exp_up_to_m).
    """
    radius = np.float32(params[2])
    x0 = np.float32(params[6]) if two_sided else np.float32(0.0)
    c_hit = np.float32(params[3])
    dmin2 = np.float32(params[4] * params[4])
    e_neg_vmax = np.float32(math.exp(-params[1]))
    e_vmin = np.float32(math.exp(params[0]))
    speeds = scratch[0]
    dists = scratch[1]
    for i in range(px.shape[0]):
        # two passes: the square roots of every lane, then the exps. In one loop the
        # scheduler laid out the speed term's whole chain before the ring term's, and
        # the reorder buffer held too few lanes to hide it: 24 % faster at M = 10
        for ln in range(LANES):
            v2 = max(vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln], _F_TINY)
            p2 = max(px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln], _F_TINY)
            speeds[ln] = v2 * rsqrt32(v2)
            dists[ln] = p2 * rsqrt32(p2)
        for ln in range(LANES):
            # exp(speed - vmax) + exp(vmin - speed) from one exp pair
            e_up, e_down = exp_pair32(speeds[ln])
            if two_sided:
                off = abs(dists[ln] - radius)
                tail = np.float32(1.0) + max(off - x0, np.float32(0.0))
                ring = exp32(min(off, x0)) * tail
            else:
                ring = exp32(dists[ln] - radius)
            out[i, ln] += e_up * e_neg_vmax + e_down * e_vmin + ring
    pair_block(c_hit, dmin2, px, py, pairs, n_pairs, both, out)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def pair_block(
    c_hit: np.float32,
    dmin2: np.float32,
    px: np.ndarray,
    py: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
) -> None:
    """Add c_hit / max(|p_i - p_k|, d_min) of the first n_pairs pairs (i, k).

    both = 0: to row 0 (exact mode, only the sum is used); both = 1: to i and k.
    """
    if both == 0.0:
        # exact mode: only the sum over vehicles is used, so every pair term goes to
        # row 0; one accumulator keeps the lane loop a clean SIMD loop (10 % faster),
        # indexed in 2-D (row views cost a reference count per pair: 10 % slower)
        for q in range(n_pairs):
            i = pairs[q, 0]
            k = pairs[q, 1]
            for ln in range(LANES):
                dx = px[i, ln] - px[k, ln]
                dy = py[i, ln] - py[k, ln]
                d2 = max(dx * dx + dy * dy, dmin2)
                out[0, ln] += c_hit * rsqrt32(d2)
        return
    for q in range(n_pairs):
        i = pairs[q, 0]
        k = pairs[q, 1]
        for ln in range(LANES):
            dx = px[i, ln] - px[k, ln]
            dy = py[i, ln] - py[k, ln]
            d2 = max(dx * dx + dy * dy, dmin2)
            cost = c_hit * rsqrt32(d2)
            out[i, ln] += cost
            out[k, ln] += cost


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def quadratic_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add q_p |p_i|^2 + q_v |v_i|^2 to each vehicle's lane costs."""
    q_p = np.float32(params[0])
    q_v = np.float32(params[1])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            out[i, ln] += q_p * (
                px[i, ln] * px[i, ln] + py[i, ln] * py[i, ln]
            ) + q_v * (vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln])


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def mouse_distance_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    world: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add w |p_i - p_mouse| + c_mouse / |p_i - p_mouse| to each cat's lane costs."""
    w = np.float32(params[6])
    c_mouse = np.float32(params[7])
    dmin2 = np.float32(params[4] * params[4])
    for i in range(px.shape[0]):
        for ln in range(LANES):
            dx = px[i, ln] - world[0, ln]
            dy = py[i, ln] - world[1, ln]
            d2 = max(dx * dx + dy * dy, dmin2)
            inv = rsqrt32(d2)
            out[i, ln] += w * d2 * inv + c_mouse * inv


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def advance_mouse(
    params: np.ndarray, px: np.ndarray, py: np.ndarray, world: np.ndarray, dt: float
) -> None:
    """Move the mouse of each lane one step by its flee law, from the sampled cats.

    v_mouse = vmax_mouse f / |f|, f = sum_i (p_mouse - p_i) / |p_mouse - p_i|^2: away
    from the cats, weighted by closeness (the paper's formula points towards them; a
    fleeing mouse needs this sign).
    """
    vm = np.float32(params[5] * dt)
    for ln in range(LANES):
        world[2, ln] = 0.0
        world[3, ln] = 0.0
    for i in range(px.shape[0]):
        for ln in range(LANES):
            dx = world[0, ln] - px[i, ln]
            dy = world[1, ln] - py[i, ln]
            inv = np.float32(1.0) / max(dx * dx + dy * dy, _F_TINY)
            world[2, ln] += dx * inv
            world[3, ln] += dy * inv
    for ln in range(LANES):
        f2 = max(world[2, ln] * world[2, ln] + world[3, ln] * world[3, ln], _F_TINY)
        g = vm * rsqrt32(f2)
        world[0, ln] += g * world[2, ln]
        world[1, ln] += g * world[3, ln]


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def drunken_block(
    params: np.ndarray, px: np.ndarray, py: np.ndarray, out: np.ndarray
) -> None:
    """Add w dist(p_i, target) and KILL for a vehicle inside any box.

    dist is the straight line, or the geodesic distance interpolated bilinearly
    on the grid packed after the boxes (costs.DrunkenQuadrotorParams.pack); past
    the grid's edge it grows by the straight line to the edge.
    """
    tx = np.float32(params[0])
    ty = np.float32(params[1])
    w = np.float32(params[2])
    n_boxes = int(params[3])
    flag = 4 + 4 * n_boxes
    geodesic = params[flag] == 1.0
    for i in range(px.shape[0]):
        if geodesic:
            gx0 = np.float32(params[flag + 1])
            gy0 = np.float32(params[flag + 2])
            inv = np.float32(params[flag + 3])
            nx = int(params[flag + 4])
            ny = int(params[flag + 5])
            base = flag + 6
            fx_hi = np.float32(nx - 1)
            fy_hi = np.float32(ny - 1)
            for ln in range(LANES):
                fx = (px[i, ln] - gx0) * inv
                fy = (py[i, ln] - gy0) * inv
                cx = min(max(fx, np.float32(0.0)), fx_hi)
                cy = min(max(fy, np.float32(0.0)), fy_hi)
                ex = (fx - cx) / inv
                ey = (fy - cy) / inv
                e2 = ex * ex + ey * ey
                beyond = e2 * rsqrt32(max(e2, _F_TINY))
                ix = min(int(cx), nx - 2)
                iy = min(int(cy), ny - 2)
                ax = cx - np.float32(ix)
                ay = cy - np.float32(iy)
                k = base + ix * ny + iy
                g00 = np.float32(params[k])
                g01 = np.float32(params[k + 1])
                g10 = np.float32(params[k + ny])
                g11 = np.float32(params[k + ny + 1])
                lo = g00 + ay * (g01 - g00)
                hi = g10 + ay * (g11 - g10)
                out[i, ln] += w * (lo + ax * (hi - lo) + beyond)
        else:
            for ln in range(LANES):
                dx = px[i, ln] - tx
                dy = py[i, ln] - ty
                d2 = max(dx * dx + dy * dy, _F_TINY)
                out[i, ln] += w * d2 * rsqrt32(d2)
        for b in range(n_boxes):
            x0 = np.float32(params[4 + 4 * b])
            x1 = np.float32(params[5 + 4 * b])
            y0 = np.float32(params[6 + 4 * b])
            y1 = np.float32(params[7 + 4 * b])
            for ln in range(LANES):
                x = px[i, ln]
                y = py[i, ln]
                inside = (x > x0) & (x < x1) & (y > y0) & (y < y1)
                out[i, ln] += KILL * np.float32(inside)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def formation_block(
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
    scratch: np.ndarray,
) -> None:
    """Add r_FT's terms (costs.FormationTransitParams) to each vehicle's lane costs.

    Vehicle i's own terms: w_g huber(|p_i - (g + s_i)|) + w_f |p_i - c - s_i|^2 +
    exp(|v_i| - vmax), with c the lane's centroid of all M vehicles; then the pair
    terms as in holding_block. scratch: (2, LANES) f32, overwritten with c.
    """
    gx = np.float32(params[0])
    gy = np.float32(params[1])
    w_g = np.float32(params[2])
    w_f = np.float32(params[3])
    e_neg_vmax = np.float32(math.exp(-params[4]))
    c_hit = np.float32(params[5])
    dmin2 = np.float32(params[6] * params[6])
    soft = np.float32(params[7])
    soft2 = soft * soft
    n_slots = int(params[8])
    n_veh = px.shape[0]
    cx = scratch[0]
    cy = scratch[1]
    for ln in range(LANES):
        cx[ln] = 0.0
        cy[ln] = 0.0
    for i in range(n_veh):
        for ln in range(LANES):
            cx[ln] += px[i, ln]
            cy[ln] += py[i, ln]
    inv_m = np.float32(1.0 / n_veh)
    for ln in range(LANES):
        cx[ln] *= inv_m
        cy[ln] *= inv_m
    for i in range(n_veh):
        sx = np.float32(params[9 + 2 * i]) if i < n_slots else np.float32(0.0)
        sy = np.float32(params[10 + 2 * i]) if i < n_slots else np.float32(0.0)
        tx = gx + sx
        ty = gy + sy
        for ln in range(LANES):
            dx = px[i, ln] - tx
            dy = py[i, ln] - ty
            h2 = dx * dx + dy * dy + soft2
            ex = px[i, ln] - cx[ln] - sx
            ey = py[i, ln] - cy[ln] - sy
            v2 = max(vx[i, ln] * vx[i, ln] + vy[i, ln] * vy[i, ln], _F_TINY)
            out[i, ln] += (
                w_g * (h2 * rsqrt32(h2) - soft)
                + w_f * (ex * ex + ey * ey)
                + exp32(v2 * rsqrt32(v2)) * e_neg_vmax
            )
    pair_block(c_hit, dmin2, px, py, pairs, n_pairs, both, out)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def block_state_cost(
    kind: int,
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    world: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    both: np.float32,
    out: np.ndarray,
) -> None:
    """Add the state cost of every vehicle and lane to out: the scenario dispatch.

    kind: COST_*; params: (P,) packed f64; shapes in the module docstring.
    A new scenario adds a branch here; the samplers do not change.
    """
    if kind == COST_HOLDING:
        two_sided = params.shape[0] > 5 and params[5] == 1.0
        scratch = world[SCRATCH_ROW:]
        holding_block(
            params, px, py, vx, vy, pairs, n_pairs, both, out, scratch, two_sided
        )
    elif kind == COST_CAT_MOUSE:
        scratch = world[SCRATCH_ROW:]
        holding_block(params, px, py, vx, vy, pairs, n_pairs, both, out, scratch)
        mouse_distance_block(params, px, py, world, out)
    elif kind == COST_DRUNKEN:
        drunken_block(params, px, py, out)
    elif kind == COST_FORMATION:
        scratch = world[SCRATCH_ROW:]
        formation_block(params, px, py, vx, vy, pairs, n_pairs, both, out, scratch)
    else:
        quadratic_block(params, px, py, vx, vy, out)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def block_advance_world(
    kind: int,
    params: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    world: np.ndarray,
    dt: float,
) -> None:
    """Advance the scenario's moving world one step (the mouse); others: no-op."""
    if kind == COST_CAT_MOUSE:
        advance_mouse(params, px, py, world, dt)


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
        two_sided = params.shape[0] > 5 and params[5] == 1.0
        for i in range(m_count):
            speed = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            dist = math.sqrt(p[i, 0] * p[i, 0] + p[i, 1] * p[i, 1])
            total += math.exp(speed - vmax) + math.exp(vmin - speed)
            if two_sided:
                off = abs(dist - radius)
                x0 = params[6]
                total += math.exp(min(off, x0)) * (1.0 + max(off - x0, 0.0))
            else:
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


@njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def state_cost32(
    kind: int,
    params: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    world0: np.ndarray,
    pairs: np.ndarray,
    scratch_state: np.ndarray,
    scratch_world: np.ndarray,
    scratch_out: np.ndarray,
) -> float:
    """r(x) of one joint state through the samplers' float32 block code.

    p, v: (M, 2) f64; world0: (W,) f64 world state; pairs: (P, 2) all pairs;
    scratch_state (4, M, LANES), scratch_world (W, LANES), scratch_out (M, LANES) f32.
    Killed states return +inf.
    """
    m_count = p.shape[0]
    for m in range(m_count):
        for ln in range(LANES):
            scratch_state[0, m, ln] = p[m, 0]
            scratch_state[1, m, ln] = p[m, 1]
            scratch_state[2, m, ln] = v[m, 0]
            scratch_state[3, m, ln] = v[m, 1]
            scratch_out[m, ln] = 0.0
    for w in range(world0.shape[0]):
        for ln in range(LANES):
            scratch_world[w, ln] = world0[w]
    block_state_cost(
        kind,
        params,
        scratch_state[0],
        scratch_state[1],
        scratch_state[2],
        scratch_state[3],
        scratch_world,
        pairs,
        pairs.shape[0],
        np.float32(0.0),
        scratch_out,
    )
    total = 0.0
    for m in range(m_count):
        total += scratch_out[m, 0]
    return total if total < KILLED else np.inf


# ---------------------------------------------------------------------------
# 3. Samplers and orchestrator-facing kernels
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _start_block(
    p0: np.ndarray,
    v0: np.ndarray,
    world0: np.ndarray,
    st: np.ndarray,
    world: np.ndarray,
    lane: np.ndarray,
) -> None:
    """Every lane of the block starts at (p0, v0, world0); cost accumulators zeroed."""
    for m in range(p0.shape[0]):
        for ln in range(LANES):
            st[0, m, ln] = p0[m, 0]
            st[1, m, ln] = p0[m, 1]
            st[2, m, ln] = v0[m, 0]
            st[3, m, ln] = v0[m, 1]
            lane[0, m, ln] = 0.0
            lane[1, m, ln] = 0.0
    for w in range(world0.shape[0]):
        for ln in range(LANES):
            world[w, ln] = world0[w]


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _noise_block(
    b0: int,
    sig: np.float32,
    stride: np.uint32,
    k0: np.uint32,
    k1: np.uint32,
    k2: np.uint32,
    k3: np.uint32,
    antithetic: bool,
    xi: np.ndarray,
) -> None:
    """xi = sig * gaussian_pair32 for the samples b0 .. b0 + LANES - 1.

    Independent draws: xi (T, M, 2, LANES); sample k, step t, vehicle m uses counter
    k * stride + t * M + m. Antithetic draws: xi (T, M, 2, LANES / 2): lane ln <
    LANES / 2 and lane ln + LANES / 2 form a pair that shares one draw with opposite
    signs, and only the first is stored (the rollout and the weights negate it:
    half the noise block's memory traffic, which at M = 100 no longer fits in L2);
    pair j = b0 / 2 + ln uses counter j * stride + t * M + m (b0 is a multiple of
    LANES). Drawn for the whole block before its rollout, so the rollout's lane loops
    carry no noise code. (Measured: splitting Box-Muller into separate hash, radius
    and angle passes over the lanes was 50 % slower than this one fused loop.)
    """
    n_steps = xi.shape[0]
    n_veh = xi.shape[1]
    first = np.uint32(b0 // 2) if antithetic else np.uint32(b0)
    drawn = LANES // 2 if antithetic else LANES
    # two independent Box-Muller chains per iteration (lanes ln and ln + q): one
    # chain's long dependency (hash, log, 1/sqrt) left the out-of-order core idle,
    # two are 10 % faster; the counters are u32 inductions, step stride
    q = drawn // 2
    q_stride = np.uint32(np.uint32(q) * stride)
    for t in range(n_steps):
        for m in range(n_veh):
            x0 = xi[t, m, 0]
            x1 = xi[t, m, 1]
            ctr = np.uint32(first * stride + np.uint32(t * n_veh + m))
            for ln in range(q):
                g0, g1 = gaussian_pair32(ctr, k0, k1, k2, k3)
                h0, h1 = gaussian_pair32(np.uint32(ctr + q_stride), k0, k1, k2, k3)
                x0[ln] = sig * g0
                x1[ln] = sig * g1
                x0[q + ln] = sig * h0
                x1[q + ln] = sig * h1
                ctr = np.uint32(ctr + stride)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _step_block(
    t: int,
    u: np.ndarray,
    dt32: np.float32,
    st: np.ndarray,
    xi: np.ndarray,
    lane: np.ndarray,
    with_cross: bool,
) -> None:
    """Integrate the model one step t with the block's noise xi[t] (M, 2, L).

    L = LANES, or LANES / 2 for antithetic noise (lane L + ln gets -xi[..., ln]).
    Adds u_t' dxi (without R) to lane[1] per vehicle if with_cross (gamma > 0;
    lane[1] stays zero otherwise).
    The importance-sampling lane loop is separate from the dynamics loop: two short
    loops keep LLVM's alias checks few enough that both vectorise.
    """
    n_veh = u.shape[1]
    stored = xi.shape[3]
    for m in range(n_veh):
        ux = np.float32(u[t, m, 0])
        uy = np.float32(u[t, m, 1])
        dvx = ux * dt32
        dvy = uy * dt32
        xtm = xi[t, m]
        if with_cross:
            for ln in range(stored):
                lane[1, m, ln] += ux * xtm[0, ln] + uy * xtm[1, ln]
            if stored < LANES:
                for ln in range(stored):
                    lane[1, m, stored + ln] -= ux * xtm[0, ln] + uy * xtm[1, ln]
        for ln in range(stored):
            st[2, m, ln] += dvx + xtm[0, ln]
            st[3, m, ln] += dvy + xtm[1, ln]
            st[0, m, ln] += st[2, m, ln] * dt32
            st[1, m, ln] += st[3, m, ln] * dt32
        if stored < LANES:
            for ln in range(stored):
                k = stored + ln
                st[2, m, k] += dvx - xtm[0, ln]
                st[3, m, k] += dvy - xtm[1, ln]
                st[0, m, k] += st[2, m, k] * dt32
                st[1, m, k] += st[3, m, k] * dt32


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _weigh_lanes(
    s_row: np.ndarray,
    w_row: np.ndarray,
    m_lo: int,
    m_hi: int,
    xi: np.ndarray,
    lam: float,
    antithetic: bool,
    stats: np.ndarray,
    acc: np.ndarray,
) -> None:
    """Fold one block's path costs s_row (LANES,) into a streaming weighted sum.

    stats: (3,) running (c, sum w, sum w^2) with w = exp(-(S - c)/lam), c the running
    minimum; acc: (T, M, 2) running sum of w dxi over vehicles m_lo .. m_hi - 1;
    w_row: (LANES,) f64 scratch; xi: the block's noise (T, M, 2, LANES), or
    (T, M, 2, LANES / 2) if antithetic: lanes ln and ln + LANES / 2 hold opposite
    noise, the first stored (_noise_block). Killed lanes (S = inf) get weight 0.
    """
    bmin = np.inf
    for ln in range(LANES):
        bmin = min(bmin, s_row[ln])
    if not bmin < np.inf:
        return
    c = stats[0]
    if bmin < c:
        scale = math.exp(-(c - bmin) / lam)
        c = bmin
        stats[0] = c
        stats[1] *= scale
        stats[2] *= scale * scale
        for t in range(acc.shape[0]):
            for m in range(m_lo, m_hi):
                acc[t, m, 0] *= scale
                acc[t, m, 1] *= scale
    z0 = 0.0
    z2 = 0.0
    inv = 1.0 / lam
    for ln in range(LANES):
        w = exp32(np.float32(max(-(s_row[ln] - c) * inv, -100.0)))
        w = w if s_row[ln] < np.inf else np.float32(0.0)
        w_row[ln] = w
        z0 += float(w)
        z2 += float(w * w)
    stats[1] += z0
    stats[2] += z2
    used = LANES
    if antithetic:
        # lane ln + LANES / 2 holds -dxi of lane ln: sum w dxi over the block is
        # sum over the first half of (w_ln - w_ln+half) dxi_ln, half the work
        used = LANES // 2
        for ln in range(used):
            w_row[ln] -= w_row[used + ln]
    for t in range(acc.shape[0]):
        for m in range(m_lo, m_hi):
            a0 = np.float32(0.0)
            a1 = np.float32(0.0)
            for ln in range(used):
                a0 += w_row[ln] * xi[t, m, 0, ln]
                a1 += w_row[ln] * xi[t, m, 1, ln]
            acc[t, m, 0] += a0
            acc[t, m, 1] += a1


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _ghost_block(
    t: int,
    ghost_paths: np.ndarray,
    ghost_pairs: np.ndarray,
    n_ghost_pairs: int,
    c_hit: np.float32,
    dmin2: np.float32,
    st: np.ndarray,
    out: np.ndarray,
) -> None:
    """Add c_hit / max(|p_m - g|, d_min) of each (own m, ghost g) pair at step t to
    vehicle m's lanes: the ghost is one fixed point per step, the same for every lane.
    """
    for q in range(n_ghost_pairs):
        m = ghost_pairs[q, 0]
        g = ghost_pairs[q, 1]
        gx = np.float32(ghost_paths[t, g, 0])
        gy = np.float32(ghost_paths[t, g, 1])
        for ln in range(LANES):
            dx = st[0, m, ln] - gx
            dy = st[1, m, ln] - gy
            d2 = max(dx * dx + dy * dy, dmin2)
            out[m, ln] += c_hit * rsqrt32(d2)


@njit(cache=True, nogil=True, parallel=True, fastmath=True, error_model="numpy")
def sample_and_weigh(
    p0: np.ndarray,
    v0: np.ndarray,
    world0: np.ndarray,
    u: np.ndarray,
    kind: int,
    params: np.ndarray,
    pairs: np.ndarray,
    n_pairs: int,
    per_vehicle: bool,
    far_field: np.ndarray,
    ghost_paths: np.ndarray,
    ghost_pairs: np.ndarray,
    n_ghost_pairs: int,
    ghost_c_hit: float,
    ghost_min_distance: float,
    dt: float,
    noise_variance: float,
    lam: float,
    gamma: float,
    seed: int,
    tick: int,
    antithetic: bool,
    scratch_state: np.ndarray,
    scratch_world: np.ndarray,
    scratch_xi: np.ndarray,
    scratch_lane: np.ndarray,
    scratch_cost: np.ndarray,
    out_cost: np.ndarray,
    out_acc: np.ndarray,
    out_stats: np.ndarray,
) -> None:
    """Roll out K noisy control sequences, cost them, accumulate weighted noise.

    Samples run LANES at a time in lock-step (float32, so the loops over lanes are
    SIMD); the ceil(K / LANES) blocks of LANES samples are dealt out evenly, chunk j
    holding blocks [j B // C, (j + 1) B // C) (B blocks, C chunks), so the threads'
    shares differ by at most one block; lanes past K get an infinite cost and no
    weight.

    Exact mode (per_vehicle False): one path cost S_k per joint sample, the pair terms
    counted once, one set of weights for every vehicle. Swarm mode (per_vehicle True):
    each vehicle i gets its own local path cost S_k^i (its own terms and all its pair
    terms from the pair list) and its own weights, which it uses for its own controls.

    p0, v0: (M, 2) start state (f64); world0: (W,) scenario world state (f64);
    u: (T, M, 2) importance control [m/s^2]; kind, params: state cost;
    pairs: (P, 2) int64 pair list, the first n_pairs used;
    far_field: (M, 2) gradient of each vehicle's pair terms left out of the pair
    list, at the start positions (far_field_gradient; zeros: none), added as the
    linear cost g_m . p_m at every step (swarm mode's far pairs);
    ghost_paths: (T, G, 2) positions of G vehicles planned elsewhere (a planner
    shard's neighbours, by their published plans) at steps 1 .. T [m] (f64);
    ghost_pairs: (Q, 2) int64 pairs (own vehicle m, ghost g), the first
    n_ghost_pairs used: each adds ghost_c_hit / max(|p_m - g_t|, ghost_min_distance)
    to vehicle m at every step, the pair cost against a path that is not sampled;
    dt: step [s]; noise_variance: sigma_u^2 [m^2/s^3]; lam: temperature lambda;
    gamma: weight of the importance-sampling term; seed, tick: select the noise;
    antithetic: draw samples in pairs (dxi, -dxi) within each block (see _noise_block).
    scratch_state: (S, 4, M, LANES) f32; scratch_world: (S, W, LANES) f32;
    scratch_xi: (S, T, M, 2, L) f32, L = LANES (antithetic: L >= LANES / 2, the
    slot's first T M LANES numbers hold its packed block);
    scratch_lane: (S, 2, M, LANES) f32;
    scratch_cost: (S, M + 1, LANES) f64 (all overwritten), with S = C slots (one per
    chunk) or S >= scratch_slots() (one per worker thread; results are the same).
    out_cost: (K,) S_k (exact) or sum_i S_k^i (swarm); out_acc: (C, T, M, 2) the
    chunks' sums of w dxi; out_stats: (C, G, 3) per chunk and weight group
    (G = 1 exact, M swarm): (minimum S, sum of w, sum of w^2), w = exp(-(S - min)/lam).
    """
    n_samples = out_cost.shape[0]
    n_chunks = out_acc.shape[0]
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    n_blocks = (n_samples + LANES - 1) // LANES
    sig = np.float32(math.sqrt(noise_variance * dt))
    dt32 = np.float32(dt)
    r_gain = lam / noise_variance
    cross = gamma * r_gain
    both = np.float32(1.0) if per_vehicle else np.float32(0.0)
    ghost_c32 = np.float32(ghost_c_hit)
    ghost_dmin2 = np.float32(ghost_min_distance * ghost_min_distance)
    with_cross = cross != 0.0  # gamma = 0: the u'R dxi term is skipped
    k0, k1, k2, k3 = key_words(seed, tick)
    stride = np.uint32(n_steps * n_veh)
    per_thread = scratch_xi.shape[0] < n_chunks
    with_far = False
    for m in range(n_veh):
        with_far = with_far or far_field[m, 0] != 0.0 or far_field[m, 1] != 0.0
    for j in prange(n_chunks):
        # scratch is per chunk, or per worker thread when it has fewer slots (the
        # planner's case: a few MB instead of tens at M = 100, and hot in cache)
        slot = np.int64(get_thread_id()) if per_thread else np.int64(j)
        st = scratch_state[slot]
        world = scratch_world[slot]
        xi = scratch_xi[slot]
        if antithetic:
            # the first halves of the pairs only, packed (see _noise_block)
            half_size = n_steps * n_veh * LANES
            xi = xi.reshape(-1)[:half_size].reshape((n_steps, n_veh, 2, LANES // 2))
        lane = scratch_lane[slot]
        cost = scratch_cost[slot]
        acc = out_acc[j]
        stats = out_stats[j]
        acc[:] = 0.0
        for g in range(stats.shape[0]):
            stats[g, 0] = np.inf
            stats[g, 1] = 0.0
            stats[g, 2] = 0.0
        lo = (j * n_blocks // n_chunks) * LANES
        hi = min(n_samples, ((j + 1) * n_blocks // n_chunks) * LANES)
        for b0 in range(lo, hi, LANES):
            _start_block(p0, v0, world0, st, world, lane)
            _noise_block(b0, sig, stride, k0, k1, k2, k3, antithetic, xi)
            for m in range(n_veh + 1):
                for ln in range(LANES):
                    cost[m, ln] = 0.0
            for t in range(n_steps):
                _step_block(t, u, dt32, st, xi, lane, with_cross)
                block_advance_world(kind, params, st[0], st[1], world, dt)
                block_state_cost(
                    kind,
                    params,
                    st[0],
                    st[1],
                    st[2],
                    st[3],
                    world,
                    pairs,
                    n_pairs,
                    both,
                    lane[0],
                )
                if with_far:
                    # far pairs, linearised at plan time: g_m . p per vehicle
                    for m in range(n_veh):
                        gx = np.float32(far_field[m, 0])
                        gy = np.float32(far_field[m, 1])
                        for ln in range(LANES):
                            lane[0, m, ln] += gx * st[0, m, ln] + gy * st[1, m, ln]
                if n_ghost_pairs > 0:
                    _ghost_block(
                        t,
                        ghost_paths,
                        ghost_pairs,
                        n_ghost_pairs,
                        ghost_c32,
                        ghost_dmin2,
                        st,
                        lane[0],
                    )
            # the lanes summed r and u'dxi over the steps in float32 (T terms of
            # similar size: relative error ~T * 6e-8); the path cost is float64
            if per_vehicle:
                for m in range(n_veh):
                    for ln in range(LANES):
                        cost[m, ln] = dt * lane[0, m, ln] + cross * lane[1, m, ln]
            else:
                for m in range(n_veh):
                    for ln in range(LANES):
                        cost[0, ln] += dt * lane[0, m, ln] + cross * lane[1, m, ln]
            rows = n_veh if per_vehicle else 1
            for g in range(rows):
                # 1/2 u'R u dt of the group's vehicles (the same for every lane)
                m_lo = g if per_vehicle else 0
                m_hi = g + 1 if per_vehicle else n_veh
                ctrl = 0.0
                for t in range(n_steps):
                    for m in range(m_lo, m_hi):
                        ctrl += u[t, m, 0] * u[t, m, 0] + u[t, m, 1] * u[t, m, 1]
                ctrl *= 0.5 * r_gain * dt
                for ln in range(LANES):
                    s = cost[g, ln] + ctrl
                    cost[g, ln] = s if s < KILLED and b0 + ln < hi else np.inf
            # row by row (a lane's sum over the rows strides through memory)
            valid = min(LANES, hi - b0)
            block_cost = out_cost[b0 : b0 + valid]
            block_cost[:] = 0.0
            for g in range(rows):
                for ln in range(valid):
                    block_cost[ln] += cost[g, ln]
            w_row = cost[n_veh]
            if per_vehicle:
                for m in range(n_veh):
                    _weigh_lanes(
                        cost[m], w_row, m, m + 1, xi, lam, antithetic, stats[m], acc
                    )
            else:
                _weigh_lanes(
                    cost[0], w_row, 0, n_veh, xi, lam, antithetic, stats[0], acc
                )


def scratch_slots() -> int:
    """Scratch slots for one per worker thread: numba's thread ids are below this."""
    return int(config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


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

    stats: (C, G, 3) and acc: (C, T, M, 2) from sample_and_weigh; u: (T, M, 2);
    out_ustar: (T, M, 2) written. G = 1: one set of weights for all vehicles; G = M:
    group g is vehicle g, and the ESS returned is the mean over vehicles, min S the
    sum of the vehicles' minima. A group whose samples were all killed keeps u
    (u* = u) and counts ESS 0.
    """
    n_chunks = stats.shape[0]
    n_groups = stats.shape[1]
    n_steps = u.shape[0]
    n_veh = u.shape[1]
    out_ustar[:] = u
    ess_sum = 0.0
    cmin_sum = 0.0
    for g in range(n_groups):
        m_lo = 0 if n_groups == 1 else g
        m_hi = n_veh if n_groups == 1 else g + 1
        c = np.inf
        for j in range(n_chunks):
            c = min(c, stats[j, g, 0])
        cmin_sum += c
        if not c < np.inf:
            continue
        z0 = 0.0
        z2 = 0.0
        for j in range(n_chunks):
            if not stats[j, g, 0] < np.inf:
                continue
            z0 += math.exp(-(stats[j, g, 0] - c) / lam) * stats[j, g, 1]
        inv = 1.0 / (z0 * dt)
        for j in range(n_chunks):
            if not stats[j, g, 0] < np.inf:
                continue
            f = math.exp(-(stats[j, g, 0] - c) / lam)
            z2 += f * f * stats[j, g, 2]
            for t in range(n_steps):
                for m in range(m_lo, m_hi):
                    out_ustar[t, m, 0] += f * acc[j, t, m, 0] * inv
                    out_ustar[t, m, 1] += f * acc[j, t, m, 1] * inv
        ess_sum += z0 * z0 / z2
    return ess_sum / n_groups, cmin_sum


@njit(cache=True, nogil=True)
def all_pairs(num_vehicles: int, out_pairs: np.ndarray) -> int:
    """Write every pair (i, j), i < j, into out_pairs (>= M(M-1)/2, 2); return count."""
    q = 0
    for i in range(num_vehicles):
        for j in range(i + 1, num_vehicles):
            out_pairs[q, 0] = i
            out_pairs[q, 1] = j
            q += 1
    return q


@njit(cache=True, nogil=True)
def neighbour_pairs(p: np.ndarray, radius: float, out_pairs: np.ndarray) -> int:
    """Pairs (i < j) closer than radius now [m]; return their count.

    p: (M, 2) positions; out_pairs: (M(M-1)/2, 2) int64, the first count rows written.
    """
    q = 0
    r2 = radius * radius
    for i in range(p.shape[0]):
        for j in range(i + 1, p.shape[0]):
            dx = p[i, 0] - p[j, 0]
            dy = p[i, 1] - p[j, 1]
            if dx * dx + dy * dy < r2:
                out_pairs[q, 0] = i
                out_pairs[q, 1] = j
                q += 1
    return q


@njit(cache=True, nogil=True)
def ghost_pairs_within(
    p: np.ndarray, ghosts: np.ndarray, radius: float, out_pairs: np.ndarray
) -> int:
    """Pairs (own m, ghost g) closer than radius now [m] (inf: every pair); return
    their count. p: (M, 2); ghosts: (G, 2); out_pairs: (M G, 2) int64."""
    q = 0
    r2 = radius * radius
    for m in range(p.shape[0]):
        for g in range(ghosts.shape[0]):
            dx = p[m, 0] - ghosts[g, 0]
            dy = p[m, 1] - ghosts[g, 1]
            if dx * dx + dy * dy < r2:
                out_pairs[q, 0] = m
                out_pairs[q, 1] = g
                q += 1
    return q


@njit(cache=True, nogil=True)
def add_far_field_of_ghosts(
    p: np.ndarray,
    ghosts: np.ndarray,
    near_radius: float,
    c_hit: float,
    min_distance: float,
    out_g: np.ndarray,
) -> None:
    """Add to out_g (M, 2) the gradient of each own vehicle's pair terms with the
    ghosts (G, 2) at least near_radius away: far_field_gradient's far push, from
    vehicles planned elsewhere."""
    r2 = near_radius * near_radius
    for i in range(p.shape[0]):
        for j in range(ghosts.shape[0]):
            dx = p[i, 0] - ghosts[j, 0]
            dy = p[i, 1] - ghosts[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < r2:
                continue
            d = max(math.sqrt(d2), min_distance)
            out_g[i, 0] -= c_hit * dx / (d * d * d)
            out_g[i, 1] -= c_hit * dy / (d * d * d)


@njit(cache=True, nogil=True)
def far_field_gradient(
    p: np.ndarray,
    near_radius: float,
    c_hit: float,
    min_distance: float,
    out_g: np.ndarray,
) -> None:
    """Gradient of each vehicle's pair terms c_hit / max(d, d_min) with the vehicles
    at least near_radius away (those a neighbour cut-off leaves out), at p.

    p: (M, 2) positions [m]; out_g: (M, 2) written, d/dp_i of
    sum_j c_hit / |p_i - p_j| over the far j. The swarm mode adds g_i . p_i to
    vehicle i's cost: the far vehicles' push, linearised for the horizon (without
    it nothing holds a large ring at its radius: the near neighbours lie along the
    ring and push only along it).
    """
    r2 = near_radius * near_radius
    for i in range(p.shape[0]):
        gx = 0.0
        gy = 0.0
        for j in range(p.shape[0]):
            dx = p[i, 0] - p[j, 0]
            dy = p[i, 1] - p[j, 1]
            d2 = dx * dx + dy * dy
            if j == i or d2 < r2:
                continue
            d = max(math.sqrt(d2), min_distance)
            gx -= c_hit * dx / (d * d * d)
            gy -= c_hit * dy / (d * d * d)
        out_g[i, 0] = gx
        out_g[i, 1] = gy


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


@njit(cache=True, nogil=True)
def swirl_control(p: np.ndarray, accel: float, out_u: np.ndarray) -> None:
    """Tangential prior control: out_u[t, m] = accel * (counter-clockwise unit tangent).

    p: (M, 2) positions [m]; out_u: (T, M, 2) written [m/s^2]; a vehicle at the
    origin gets zero. accel = 0 leaves out_u unchanged.
    """
    if accel == 0.0:
        return
    for m in range(p.shape[0]):
        r = math.sqrt(p[m, 0] * p[m, 0] + p[m, 1] * p[m, 1])
        tx = -p[m, 1] / r if r > 0.0 else 0.0
        ty = p[m, 0] / r if r > 0.0 else 0.0
        for t in range(out_u.shape[0]):
            out_u[t, m, 0] = accel * tx
            out_u[t, m, 1] = accel * ty
