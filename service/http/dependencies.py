"""FastAPI dependencies: settings, pool, metrics, and the guarded request-body reader.

The plan body is read by hand (not by FastAPI) so that the size limit is enforced while
reading -- also for chunked bodies without ``Content-Length`` -- and so that JSON that
Python would silently accept (duplicate keys, NaN) is a 400 rather than a surprise.
"""

from __future__ import annotations

import asyncio
from typing import Any

from fastapi import Request

from ..pool import WorkerPool
from ..request import RequestBodyError, load_json_strict
from ..settings import Settings
from .middleware.metrics import Metrics
from .problems import Problem, ProblemError

__all__ = [
    "ACCEPTED_MEDIA_TYPES",
    "check_content_type",
    "get_metrics",
    "get_pool",
    "get_settings",
    "read_body_limited",
    "read_json_object",
]

#: Request media types of ``POST /v1/plans`` (a ``charset`` parameter must be UTF-8).
ACCEPTED_MEDIA_TYPES = ("application/json", "application/geo+json")


def get_settings(request: Request) -> Settings:
    """The app's :class:`Settings`."""
    settings: Settings = request.app.state.settings
    return settings


def get_pool(request: Request) -> WorkerPool:
    """The app's running :class:`WorkerPool` (503 ``unavailable`` if there is none)."""
    pool: WorkerPool | None = getattr(request.app.state, "pool", None)
    if pool is None:
        raise ProblemError(Problem("unavailable", "the planner pool is not running"))
    return pool


def get_metrics(request: Request) -> Metrics:
    """The app's :class:`Metrics`."""
    metrics: Metrics = request.app.state.metrics
    return metrics


def check_content_type(value: str | None) -> None:
    """Raise a 415 problem unless ``value`` is an accepted JSON media type (UTF-8)."""
    if not value:
        raise ProblemError(
            Problem.at(
                "unsupported-media-type",
                "Content-Type is missing; send application/json or application/geo+json",
                parameter="Content-Type",
            )
        )
    media, *params = (part.strip() for part in value.split(";"))
    media = media.lower()
    if media not in ACCEPTED_MEDIA_TYPES:
        raise ProblemError(
            Problem.at(
                "unsupported-media-type",
                f"Content-Type {media!r} is not accepted; send application/json or "
                "application/geo+json",
                parameter="Content-Type",
            )
        )
    for param in params:
        name, _, raw = param.partition("=")
        if name.strip().lower() == "charset":
            charset = raw.strip().strip('"').lower()
            if charset not in ("utf-8", "utf8"):
                raise ProblemError(
                    Problem.at(
                        "unsupported-media-type",
                        f"charset {charset!r} is not accepted; JSON must be UTF-8",
                        parameter="Content-Type",
                    )
                )


def _too_large(max_bytes: int) -> ProblemError:
    return ProblemError(
        Problem.at(
            "body-too-large",
            f"request body exceeds the limit of {max_bytes} bytes",
            max_body_bytes=max_bytes,
        )
    )


async def read_body_limited(request: Request, *, max_bytes: int, timeout_s: float) -> bytes:
    """The request body, refusing more than ``max_bytes`` (413) or slower than ``timeout_s``.

    A declared ``Content-Length`` over the limit is refused before reading; otherwise the
    stream is counted chunk by chunk, so chunked uploads cannot exceed the limit either.
    """
    declared = request.headers.get("content-length")
    if declared is not None:
        try:
            if int(declared) > max_bytes:
                raise _too_large(max_bytes)
        except ValueError:
            raise ProblemError(
                Problem.at("malformed-json", "Content-Length is not a number")
            ) from None
    chunks: list[bytes] = []
    size = 0
    try:
        async with asyncio.timeout(timeout_s):
            async for chunk in request.stream():
                size += len(chunk)
                if size > max_bytes:
                    raise _too_large(max_bytes)
                if chunk:
                    chunks.append(chunk)
    except TimeoutError:
        raise ProblemError(
            Problem.at(
                "request-timeout",
                f"request body not received within {timeout_s:g} s",
            )
        ) from None
    return b"".join(chunks)


def read_json_object(body: bytes) -> dict[str, Any]:
    """Strictly parse ``body`` as a JSON object (400 ``malformed-json`` otherwise)."""
    if not body.strip():
        raise ProblemError(Problem.at("malformed-json", "request body is empty"))
    try:
        doc = load_json_strict(body)
    except RequestBodyError as exc:
        raise ProblemError(Problem.at("malformed-json", str(exc))) from None
    except (ValueError, RecursionError) as exc:  # e.g. integer string too long
        raise ProblemError(
            Problem.at("malformed-json", f"request is not acceptable JSON: {exc}")
        ) from None
    if not isinstance(doc, dict):
        kind = "an array" if isinstance(doc, list) else f"a {type(doc).__name__} value"
        raise ProblemError(
            Problem.at("malformed-json", f"the request must be a JSON object, got {kind}")
        )
    return doc
