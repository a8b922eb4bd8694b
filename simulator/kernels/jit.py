"""The one decorator every kernel uses, typed for mypy.

numba ships no type information, so a bare ``@njit`` would make every kernel
untyped under ``mypy --strict``. :func:`kernel` compiles exactly like
``njit(cache=True, nogil=True)`` and tells mypy the function keeps its annotated
signature. The numba dispatcher it returns still has ``.py_func``, which the tests
use to compare the compiled code with plain Python.

numba's on-disk cache checks only the source file of the kernel it caches, not of
the kernels it calls and compiles in (``swarm.step_swarm`` calls ``sensors``,
``wind``, ``battery``, ...): an edited callee would leave a stale compiled caller.
So on import this module fingerprints every kernel source of the package and,
when the fingerprint differs from the one the cache was built with, removes the
package's cached kernels (only in numba's default location beside the sources; a
deployment with ``NUMBA_CACHE_DIR`` manages its own cache).
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import config, njit

F64 = npt.NDArray[np.float64]
"""A float64 array (shape given in each docstring)."""
U64 = npt.NDArray[np.uint64]
"""A uint64 array: random streams."""
I64 = npt.NDArray[np.int64]
"""An int64 array: counters and indices."""
B8 = npt.NDArray[np.bool_]
"""A boolean array: per-vehicle flags."""

_Fn = TypeVar("_Fn", bound=Callable[..., Any])

_PACKAGE = Path(__file__).resolve().parent
_STAMP = "kernels-source.sha256"


def drop_stale_cache(package: Path = _PACKAGE) -> bool:
    """Remove ``package``'s cached kernels if any of its sources changed.

    Returns:
        True when the cache was cleared (or started).
    """
    if getattr(config, "CACHE_DIR", ""):
        return False
    digest = hashlib.sha256()
    for source in sorted(package.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    fingerprint = digest.hexdigest()
    cache = package / "__pycache__"
    stamp = cache / _STAMP
    with contextlib.suppress(OSError):
        if stamp.read_text() == fingerprint:
            return False
    with contextlib.suppress(OSError):
        cache.mkdir(exist_ok=True)
        for stale in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
            stale.unlink(missing_ok=True)
        stamp.write_text(fingerprint)
    return True


drop_stale_cache()


def kernel(fn: _Fn) -> _Fn:
    """Compile ``fn`` with ``njit(cache=True, nogil=True)``, keeping its type."""
    return cast(_Fn, njit(cache=True, nogil=True)(fn))
