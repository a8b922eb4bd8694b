"""The planner's choice of vector width (groundstation.planner.simd)."""

import os
import subprocess
import sys

from groundstation.planner import simd


def test_wide_features_drop_the_256_bit_preference_only_with_avx512():
    assert simd.wide_features("+avx2,+fma,-avx512f") is None
    wide = simd.wide_features("+avx2,+fma,+avx512f")
    assert wide == "+avx2,+fma,+avx512f,-prefer-256-bit"
    assert simd.vector_bits(wide) == 512
    assert simd.vector_bits("+avx2,+fma,+avx512f") == 256  # LLVM's own preference
    assert simd.vector_bits("+avx2,+fma,-avx512f,-prefer-256-bit") == 256


def _lanes_in_child(env: dict[str, str], numba_first: bool) -> int:
    first = "import numba; " if numba_first else ""
    code = (
        f"{first}import groundstation.planner, os; "
        "from groundstation.planner import kernels; print(kernels.LANES)"
    )
    argv = [sys.executable, "-c", code]
    out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


def test_a_deployment_features_and_the_import_order_decide_the_width():
    env = {k: v for k, v in os.environ.items() if k != simd.FEATURES_ENV}
    # numba fixes its target when it loads: imported first, it keeps its default
    # width, and the blocks follow the compiled code, not the environment
    assert _lanes_in_child(env, numba_first=True) == 128
    narrow = {**env, simd.FEATURES_ENV: "+avx2,+fma,+f16c,+avx,+sse4.2"}
    assert _lanes_in_child(narrow, numba_first=False) == 128
    wide = simd.wide_features(simd._host_features())
    expected = 256 if wide is not None else 128
    assert _lanes_in_child(env, numba_first=False) == expected


def test_the_narrow_width_can_be_asked_for_on_any_host():
    env = {k: v for k, v in os.environ.items() if k != simd.FEATURES_ENV}
    assert _lanes_in_child({**env, simd.WIDTH_ENV: "256"}, numba_first=False) == 128
