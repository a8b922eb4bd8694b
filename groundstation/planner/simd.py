"""The vector width the kernels are compiled for, chosen before numba compiles.

On a CPU with AVX-512, LLVM's tuning for Intel cores prefers 256-bit vectors
(``prefer-256-bit``, against the frequency drop of the first AVX-512 parts). The
kernels' lane loops are arithmetic-bound, so twice the lanes per instruction run
a replan faster, and :func:`configure` passes the host's features to numba without
that preference (``NUMBA_CPU_FEATURES``). A deployment that sets
``NUMBA_CPU_FEATURES`` itself keeps its own. The features must be in the
environment before numba is imported: numba fixes its target when it loads, so a
process that imported numba first compiles at numba's default width (the results
are the same to float32 rounding, only slower).

Measurements: docs/planner-tuning.md, "Speed" (sixth pass).
"""

from __future__ import annotations

import os

FEATURES_ENV = "NUMBA_CPU_FEATURES"
WIDTH_ENV = "PI_SWARM_VECTOR_BITS"
"""``256`` keeps numba's default width on an AVX-512 host: the planner's outcome tests
run once more so (``make test``), since the two widths draw different noise streams."""
_NO_256_PREFERENCE = "-prefer-256-bit"


def _host_features() -> str:
    from llvmlite import binding  # type: ignore[import-untyped]

    binding.initialize_native_target()
    return str(binding.get_host_cpu_features().flatten())


def wide_features(host_features: str) -> str | None:
    """host_features without the 256-bit preference; None where there is no AVX-512."""
    if "+avx512f" not in host_features.split(","):
        return None
    return f"{host_features},{_NO_256_PREFERENCE}"


def configure() -> None:
    """Set NUMBA_CPU_FEATURES for 512-bit vectors on AVX-512 hosts, unless it is set
    or PI_SWARM_VECTOR_BITS=256 asks for numba's default width."""
    if FEATURES_ENV in os.environ:
        return
    width = os.environ.get(WIDTH_ENV, "")
    if width == "256":
        return
    if width not in ("", "512"):
        raise ValueError(f"{WIDTH_ENV}={width!r}: expected 256 or 512")
    features = wide_features(_host_features())
    if features is not None:
        os.environ[FEATURES_ENV] = features


def vector_bits(features: str) -> int:
    """Width of the float32 vectors LLVM uses under features: 512 or 256 bits.

    The kernels pass the features numba actually compiles with (its cache key), not
    the environment's: a process that imported numba before :func:`configure`
    compiles, and caches, at numba's default width, and its blocks must match.
    """
    flags = features.split(",")
    return 512 if "+avx512f" in flags and _NO_256_PREFERENCE in flags else 256
