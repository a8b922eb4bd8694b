"""The path-integral planner (Gomez et al., AAAI 2016): kernels, orchestrator, tuning.

Importing this package configures numba before any kernel module loads it:

- Threading. numba's OpenMP layer busy-waits by default, so its idle worker
  threads take the cores that Zenoh, the API and the UI share with the planner
  (docs/architecture.md, "Planner"). ``OMP_WAIT_POLICY=PASSIVE`` (and
  ``KMP_BLOCKTIME=0`` for Intel's runtime) make them sleep; a deployment can
  override either variable, or choose another layer with ``NUMBA_THREADING_LAYER``.
- Vector width: 512-bit vectors where the CPU has AVX-512 (``simd``).

Measurements: docs/planner-tuning.md, "Threading" and "Speed".
"""

import os

from groundstation.planner import simd

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("KMP_BLOCKTIME", "0")
simd.configure()
