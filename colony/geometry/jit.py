"""The compiler for our hot loops: numba's ``njit``, with its on-disk cache.

A few kernels (a segment against many capsules, interval unions per segment) run thousands of
times per model step on arrays of a few hundred rows, where numpy's cost per call, not the
arithmetic, is what is paid. Written as plain loops and compiled, they cost microseconds. The
cache (next to the source, in ``__pycache__``, or in ``NUMBA_CACHE_DIR``) makes every process
after the first load the machine code instead of compiling it again. Kernels compile lazily, on
their first call with new argument types, so a process compiles only what it runs;
``colony warm-up`` (`colony.warmup`) runs the kernels of every strategy once, at install time.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

__all__ = ["njit"]


def njit(func: Callable[..., Any]) -> Callable[..., Any]:
    """Compile `func` in nopython mode, cached on disk; IEEE arithmetic (no fastmath)."""
    return numba.njit(cache=True, nogil=True)(func)
