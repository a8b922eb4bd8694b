"""The one decorator every kernel uses, typed for mypy.

numba ships no type information, so a bare ``@njit`` would make every kernel
untyped under ``mypy --strict``. :func:`kernel` compiles exactly like
``njit(cache=True, nogil=True)`` and tells mypy the function keeps its annotated
signature. The numba dispatcher it returns still has ``.py_func``, which the tests
use to compare the compiled code with plain Python.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

F64 = npt.NDArray[np.float64]
"""A float64 array (shape given in each docstring)."""
U64 = npt.NDArray[np.uint64]
"""A uint64 array: random streams."""
I64 = npt.NDArray[np.int64]
"""An int64 array: counters and indices."""
B8 = npt.NDArray[np.bool_]
"""A boolean array: per-vehicle flags."""

_Fn = TypeVar("_Fn", bound=Callable[..., Any])


def kernel(fn: _Fn) -> _Fn:
    """Compile ``fn`` with ``njit(cache=True, nogil=True)``, keeping its type."""
    return cast(_Fn, njit(cache=True, nogil=True)(fn))
