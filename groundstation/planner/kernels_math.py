"""Numba kernels, part 1: counter-based noise and vectorisable float32 math.

Array-free scalar functions inlined into the samplers of ``kernels.py``: a
counter-based generator (SplitMix64 for the key, lowbias32 for the counters) turned
into Gaussians by Box-Muller, and float32 ``exp``, ``log``, ``1/sqrt`` and ``sincos``
written without libm calls or divisions so that LLVM vectorises the loops over
sample lanes (there is no SVML here). Accuracy: relative errors of 1e-6 or better,
checked by tests/unit/planner/test_kernels.py. Only the planner's kernel modules
import numba (the threading layer is configured in ``groundstation.planner``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import extending, njit, types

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
_F_TINY = np.float32(1e-30)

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
_RSQRT_MAGIC = np.int32(0x5F375A86)
_I1 = np.int32(1)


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
    p = _LOGF_P[0]
    p = p * y + _LOGF_P[1]
    p = p * y + _LOGF_P[2]
    p = p * y + _LOGF_P[3]
    p = p * y + _LOGF_P[4]
    p = p * y + _LOGF_P[5]
    p = p * y + _LOGF_P[6]
    p = p * y + _LOGF_P[7]
    p = p * y + _LOGF_P[8]
    r = y + (y * z * p - np.float32(0.5) * z)
    return np.float32(np.float32(e) * _F_LN2 + r)


@njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def rsqrt32(x: np.float32) -> np.float32:
    """1 / sqrt(x) for a positive normal float32: bit-level guess, two Newton steps.

    Relative error below 5e-6, and without the slow sqrt and divide instructions.
    """
    y = _bits_f32(np.int32(_RSQRT_MAGIC - (_f32_bits(x) >> _I1)))
    h = np.float32(0.5) * x
    y = y * (np.float32(1.5) - h * y * y)
    y = y * (np.float32(1.5) - h * y * y)
    return np.float32(y)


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
    q = np.float32(-2.0) * log32(u1)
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
