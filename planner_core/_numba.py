"""The one jit decorator of the compiled kernels (edge feasibility and search).

``numba.njit(cache=True, nogil=True)``: the machine code is cached on disk after the first
compile. numba's cache directory must be writable (set ``NUMBA_CACHE_DIR``, e.g.
``/tmp/numba-cache``, when the package directory is read-only); when numba finds no usable
cache location the kernels are compiled without a cache and :data:`CACHED` turns False.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

__all__ = ["CACHED", "jit"]

#: Whether every kernel compiled so far got an on-disk cache.
CACHED = True


def jit(fn: Callable[..., Any], *, inline: bool = False) -> Any:
    """Compile ``fn`` with ``numba.njit(cache=True, nogil=True)``, uncached as a fallback.

    ``inline=True`` inlines the helper into its callers at numba IR level, so array
    arguments cost no reference counting per call.
    """
    global CACHED
    opts: dict[str, Any] = {"nogil": True, "inline": "always"} if inline else {"nogil": True}
    try:
        return numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        CACHED = False
        return numba.njit(cache=False, **opts)(fn)
