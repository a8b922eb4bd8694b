"""Counter-based random numbers for the kernels (SplitMix64 + Box-Muller).

Each vehicle owns one 64-bit stream (one element of a ``uint64`` array, with one
cached normal draw in a float array beside it), so the
numbers a vehicle draws do not depend on how many other vehicles exist or on how
``step`` calls are chunked: the same seed gives the same flight. SplitMix64
(Steele, Lea and Flood, 2014) passes BigCrush and needs one add, two multiplies and
three xor-shifts per draw; all arithmetic wraps modulo 2**64, as intended.
"""

from __future__ import annotations

import math

import numpy as np

from simulator.kernels.jit import F64, U64, kernel

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_POW_M53 = 1.0 / 9007199254740992.0
_TWO_PI = 2.0 * math.pi


@kernel
def next_uint64(streams: U64, i: int) -> np.uint64:
    """Advance stream ``i`` of ``streams`` (uint64 (N,)) and return 64 random bits."""
    s = streams[i] + _GOLDEN
    streams[i] = s
    z = (s ^ (s >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    out: np.uint64 = z ^ (z >> _S31)
    return out


@kernel
def uniform(streams: U64, i: int) -> float:
    """A uniform draw in [0, 1) from stream ``i`` (53 random bits)."""
    return float(next_uint64(streams, i) >> _S11) * _TWO_POW_M53


@kernel
def normal(streams: U64, spares: F64, i: int) -> float:
    """A standard normal draw from stream ``i`` (Box-Muller, both branches).

    Each Box-Muller transform yields two independent normals: the sine one is kept
    in ``spares[i]`` (NaN when empty) and returned by the next call.
    """
    spare = spares[i]
    if spare == spare:  # not NaN
        spares[i] = math.nan
        cached: float = spare
        return cached
    u1 = 1.0 - uniform(streams, i)  # in (0, 1], so the log is finite
    u2 = uniform(streams, i)
    radius = math.sqrt(-2.0 * math.log(u1))
    angle = _TWO_PI * u2
    spares[i] = radius * math.sin(angle)
    cosine: float = radius * math.cos(angle)
    return cosine
