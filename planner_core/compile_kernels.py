"""``python -m planner_core.compile_kernels``: compile every kernel into numba's disk cache.

Run once after installing (the container image build and ``make run`` do), so that no
process start compiles: a worker then loads the kernels from the cache in about 0.3 s
instead of compiling them for 40-60 s. The cache goes where :mod:`planner_core._numba`
puts it (``NUMBA_CACHE_DIR/kernels-<CACHE_KEY>``, else the package's ``__pycache__``); numba
keys each entry on the source file's directory, so compile where the package is installed.
Exit status 1 when a kernel failed to compile or got no cache.
"""

from __future__ import annotations

import importlib
import math
import pathlib
import sys
from typing import Any

import numba
from numba.core.registry import CPUDispatcher

from . import _numba

__all__ = ["index_pattern", "kernels", "main"]


def kernels() -> dict[str, Any]:
    """``module.name -> dispatcher`` of every cached kernel that is called on its own.

    Helpers compiled with ``inline=True`` have no machine code of their own (they are
    compiled into their callers) and are left out.
    """
    package = pathlib.Path(__file__).resolve().parent
    found: dict[str, Any] = {}
    for path in _numba.kernel_sources(package):
        parts = path.relative_to(package).with_suffix("").parts
        module = importlib.import_module(".".join(("planner_core", *parts)))
        for attr, value in vars(module).items():
            inline = getattr(value, "targetoptions", {}).get("inline") == "always"
            own = getattr(getattr(value, "py_func", None), "__module__", None) == module.__name__
            if isinstance(value, CPUDispatcher) and own and not inline:
                found[f"{module.__name__}.{attr}"] = value
    return found


def index_pattern(kernel: Any) -> str:
    """Glob pattern of the cache index numba writes for ``kernel`` (``<module file stem>.
    <qualname>-<first line>.py<version>.nbi``, ``numba.core.caching``)."""
    fn = kernel.py_func
    stem = pathlib.Path(fn.__code__.co_filename).stem
    qualname = fn.__qualname__.replace("<", "").replace(">", "")
    return f"{stem}.{qualname}-{fn.__code__.co_firstlineno}.py*.nbi"


def main() -> int:
    """Compile (or load) every kernel; print the cache directory; 0 when all are cached.

    A kernel counts as cached when its index file is in the cache: kernels called only from
    other kernels get no signature of their own when their callers load from the cache.
    """
    from .planner import warm_up

    seconds = warm_up()
    cache = pathlib.Path(numba.config.CACHE_DIR)  # type: ignore[attr-defined]
    compiled = kernels()
    missing = sorted(n for n, fn in compiled.items() if not any(cache.rglob(index_pattern(fn))))
    if math.isnan(seconds) or missing or not _numba.CACHED:
        print(
            f"kernel cache incomplete in {cache}: warm-up {seconds:.1f} s, not cached: "
            f"{missing or 'none'}, cache location found: {_numba.CACHED}",
            file=sys.stderr,
        )
        return 1
    print(f"{len(compiled)} kernels cached in {cache} ({seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
