"""The path-integral planner (Gomez et al., AAAI 2016): kernels, orchestrator, tuning.

Importing this package configures numba before any kernel module loads it:

- Threading. numba's OpenMP layer busy-waits by default, and a replan that took
  0.66 ms on a quiet 2-core machine took 96 ms beside another busy process
  (DESIGN section 5). ``OMP_WAIT_POLICY=PASSIVE`` (and ``KMP_BLOCKTIME=0`` for
  Intel's runtime) make idle worker threads sleep; a deployment can override either
  variable, or choose another layer with ``NUMBA_THREADING_LAYER``.
- Vector width: 512-bit vectors where the CPU has AVX-512 (``simd``).

Measurements: docs/planner-tuning.md, "Threading" and "Speed".
"""

import os

from groundstation.planner import simd

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("KMP_BLOCKTIME", "0")
simd.configure()
