"""The one timing helper of the benchmarks (wall clock, after a warm-up call)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

__all__ = ["times_ms"]

T = TypeVar("T")


def times_ms(fn: Callable[[], T], repeats: int) -> tuple[list[float], T]:
    """Call ``fn`` once (the warm-up, whose result is returned), then ``repeats`` times:
    ``(wall times in ms, warm-up result)``."""
    result = fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1000.0)
    return out, result
