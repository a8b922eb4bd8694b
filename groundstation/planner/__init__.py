"""The path-integral planner (Gomez et al., AAAI 2016): kernels, orchestrator, tuning.

Importing this package configures numba's threading before any kernel module loads
numba's parallel layer: numba's OpenMP layer busy-waits by default, and a replan that
took 0.66 ms on a quiet 2-core machine took 96 ms beside another busy process
(DESIGN section 5). ``OMP_WAIT_POLICY=PASSIVE`` (and ``KMP_BLOCKTIME=0`` for Intel's
runtime) make idle worker threads sleep; a deployment can override either variable,
or choose another layer with ``NUMBA_THREADING_LAYER``. Measurements:
docs/planner-tuning.md, "Threading".
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("KMP_BLOCKTIME", "0")
