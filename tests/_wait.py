"""Wait for a condition by polling it, never for a guessed time (no tests here).

``wait_until`` (threads, subprocesses) and ``until`` (inside an event loop, where the
predicate may be a coroutine function) return as soon as the predicate is true, with whether
it became true within ``timeout_s``; callers that need it ``assert`` the result.
"""

from __future__ import annotations

import asyncio
import inspect
import time
from collections.abc import Awaitable, Callable

__all__ = ["until", "wait_until"]


def wait_until(
    predicate: Callable[[], object], timeout_s: float = 10.0, *, interval_s: float = 0.01
) -> bool:
    """Poll ``predicate`` until it is true (``True``) or ``timeout_s`` passes (``False``)."""
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval_s)


async def until(
    predicate: Callable[[], object | Awaitable[object]],
    timeout_s: float = 10.0,
    *,
    interval_s: float = 0.01,
) -> bool:
    """:func:`wait_until` for a running event loop; ``predicate`` may return an awaitable."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if inspect.isawaitable(value):
            value = await value
        if value:
            return True
        if time.monotonic() >= deadline:
            return False
        await asyncio.sleep(interval_s)
