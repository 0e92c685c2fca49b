"""The one jit decorator of the compiled kernels (edge feasibility and search).

``numba.njit(cache=True, nogil=True)``: the machine code is cached on disk after the first
compile. numba's cache directory must be writable (set ``NUMBA_CACHE_DIR``, e.g.
``/tmp/numba-cache``, when the package directory is read-only); when numba finds no usable
cache location the kernels are compiled without a cache and :data:`CACHED` turns False.

numba keys a cached kernel on its own source file only, so a kernel that inlines helpers
from another module would load stale machine code after that module changed. The cache
therefore lives in a subdirectory named after a hash of every kernel module's source
(:data:`CACHE_KEY`): any change of any of them compiles afresh.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
from collections.abc import Callable
from typing import Any

import numba

__all__ = ["CACHED", "CACHE_KEY", "cache_key", "jit"]

#: Whether every kernel compiled so far got an on-disk cache.
CACHED = True


def cache_key(package: pathlib.Path) -> str:
    """SHA-256 prefix of the sources of every module under ``package`` that compiles kernels
    (imports this module's ``jit``), and of this module."""
    here = package
    digest = hashlib.sha256()
    for path in sorted(here.rglob("*.py")):
        text = path.read_bytes()
        if b"_numba import jit" in text or path.name == "_numba.py":
            digest.update(path.relative_to(here).as_posix().encode() + b"\0" + text)
    return digest.hexdigest()[:16]


#: Names the cache subdirectory of this version of the kernels.
CACHE_KEY = cache_key(pathlib.Path(__file__).resolve().parent)


def _cache_dir() -> str:
    """``NUMBA_CACHE_DIR`` (or the package's ``__pycache__/numba``, else the user's cache
    directory when the package is read-only) / ``kernels-<CACHE_KEY>``."""
    base = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    if not base:
        package = pathlib.Path(__file__).resolve().parent
        writable = os.access(package, os.W_OK)
        base = str(
            package / "__pycache__" / "numba"
            if writable
            else pathlib.Path.home() / ".cache" / "uav-mission-planner" / "numba"
        )
    return os.path.join(base, f"kernels-{CACHE_KEY}")


numba.config.CACHE_DIR = _cache_dir()  # type: ignore[attr-defined]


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
