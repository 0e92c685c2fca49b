"""The uvicorn side of the edge: a guarded HTTP/1.1 protocol and a bounded error log.

uvicorn (0.57, h11) has a keep-alive timeout but no time limit for the request line and
headers, and no limit on open connections other than ``limit_concurrency`` (which still
accepts and parses every request and answers text/plain). :func:`edge_protocol` builds an
:class:`~uvicorn.protocols.http.h11_impl.H11Protocol` subclass that

- closes a connection whose request line and headers have not arrived within
  ``header_timeout_s`` (timed from the connection, or from the first byte of a further
  request on a keep-alive connection) with a 408 ``request-timeout`` problem;
- refuses a connection beyond ``max_connections`` open ones at once: 503 ``overloaded`` with
  Retry-After, then closed (the descriptor is freed at once, so the server stays below the
  file-descriptor limit and ``accept()`` keeps working);
- answers a request h11 cannot parse with a 400 ``malformed-request`` problem, not text/plain.

:class:`RateLimitedLog` bounds what repeated errors write: the event loop's exception
handler (e.g. ``accept()`` out of file descriptors, which asyncio reports with a traceback at
every retry) and uvicorn's per-request warnings log the first occurrence, then at most one
line per ``interval_s`` per message with the count suppressed meanwhile.
"""

from __future__ import annotations

import asyncio
import http
import logging
import time
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from .problems import PROBLEM_MEDIA_TYPE, Problem

__all__ = ["RateLimitedLog", "edge_protocol", "install_error_limits", "raw_problem"]

log = logging.getLogger("service.server")


def raw_problem(problem: Problem) -> bytes:
    """A complete HTTP/1.1 answer for ``problem`` with ``Connection: close`` (bypassing h11,
    for connections that have no request to answer)."""
    body = problem.body()
    phrase = http.HTTPStatus(problem.status).phrase
    lines = [
        f"HTTP/1.1 {problem.status} {phrase}",
        f"content-type: {PROBLEM_MEDIA_TYPE}",
        f"content-length: {len(body)}",
        "connection: close",
        "x-content-type-options: nosniff",
        "cache-control: no-store",
        *(f"{k.lower()}: {v}" for k, v in problem.headers.items()),
    ]
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body


class EdgeH11Protocol(H11Protocol):
    """H11Protocol with a header-read timeout, a connection limit and problem+json 400s."""

    header_timeout_s: float = 10.0
    max_connections: int = 512
    retry_after_s: int = 1

    _header_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._header_timer = None
        if len(self.connections) > self.max_connections:
            problem = Problem(
                "overloaded",
                f"the server has {self.max_connections} open connections (its limit); retry",
                headers={"Retry-After": str(self.retry_after_s)},
            )
            transport.write(raw_problem(problem))
            transport.close()
            return
        self._arm_header_timer()

    def _arm_header_timer(self) -> None:
        if self._header_timer is None:
            self._header_timer = self.loop.call_later(self.header_timeout_s, self._header_timeout)

    def _disarm_header_timer(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        if self.transport.is_closing() or self.conn.their_state is not h11.IDLE:
            self._disarm_header_timer()  # the head has arrived (or the connection is done)
        else:
            self._arm_header_timer()  # (part of) a request head is still to come

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_header_timer()
        super().connection_lost(exc)

    def _header_timeout(self) -> None:
        self._header_timer = None
        if self.transport.is_closing() or self.conn.their_state is not h11.IDLE:
            return
        problem = Problem(
            "request-timeout",
            f"request line and headers not received within {self.header_timeout_s:g} s",
        )
        self.transport.write(raw_problem(problem))
        self.transport.close()

    def send_400_response(self, msg: str) -> None:
        problem = Problem("malformed-request", f"the HTTP request cannot be parsed: {msg}")
        body = problem.body()
        headers = [
            (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
            (b"connection", b"close"),
            (b"x-content-type-options", b"nosniff"),
            (b"cache-control", b"no-store"),
        ]
        try:
            self.transport.write(
                self.conn.send(
                    h11.Response(status_code=400, headers=headers, reason=b"Bad Request")
                )
                or b""
            )
            self.transport.write(self.conn.send(h11.Data(data=body)) or b"")
            self.transport.write(self.conn.send(h11.EndOfMessage()) or b"")
        except h11.LocalProtocolError:
            pass
        self.transport.close()


def edge_protocol(
    *, header_timeout_s: float, max_connections: int, retry_after_s: int = 1
) -> type[EdgeH11Protocol]:
    """The protocol class for ``uvicorn.run(http=...)`` with these limits."""
    return type(
        "ConfiguredEdgeH11Protocol",
        (EdgeH11Protocol,),
        {
            "header_timeout_s": header_timeout_s,
            "max_connections": max_connections,
            "retry_after_s": retry_after_s,
        },
    )


class RateLimitedLog(logging.Filter):
    """Let a message through once per ``interval_s`` (per message text); count the rest.

    As a logging filter (uvicorn's warnings) and as an asyncio exception handler
    (:meth:`loop_handler`). Remembers at most ``max_keys`` messages.
    """

    def __init__(self, interval_s: float = 10.0, max_keys: int = 256) -> None:
        super().__init__()
        self.interval_s = interval_s
        self.max_keys = max_keys
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._seen: set[str] = set()  # messages logged with their traceback once

    def admit(self, key: str) -> tuple[bool, int]:
        """``(log it?, how many were suppressed since the last one logged)``."""
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.interval_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False, 0
        if last is None and len(self._last) >= self.max_keys:
            oldest = min(self._last, key=self._last.__getitem__)
            self._last.pop(oldest)
            self._suppressed.pop(oldest, None)
        self._last[key] = now
        return True, self._suppressed.pop(key, 0)

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        ok, suppressed = self.admit(f"{record.name}:{record.msg}")
        if ok and suppressed:
            record.msg = f"{record.msg} ({suppressed} like it suppressed in the last interval)"
        return ok

    def loop_handler(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        """An asyncio exception handler: one line per message and interval, no traceback
        after the first of its kind."""
        message = str(context.get("message", "event loop error"))
        ok, suppressed = self.admit("loop:" + message)
        if not ok:
            return
        exc = context.get("exception")
        first = message not in self._seen and len(self._seen) < self.max_keys
        if first:
            self._seen.add(message)
        log.error(
            "%s%s",
            message,
            f": {exc!r}"[:300] if exc is not None else "",
            exc_info=exc if first and isinstance(exc, BaseException) else None,
            extra={"fields": {"suppressed": suppressed}},
        )


def install_error_limits(interval_s: float) -> RateLimitedLog:
    """Bound the running loop's exception log and uvicorn's warnings (see the module doc)."""
    limiter = RateLimitedLog(interval_s)
    asyncio.get_running_loop().set_exception_handler(limiter.loop_handler)
    for name in ("uvicorn.error", "uvicorn"):
        lg = logging.getLogger(name)
        for old in [f for f in lg.filters if isinstance(f, RateLimitedLog)]:
            lg.removeFilter(old)
        lg.addFilter(limiter)
    return limiter
