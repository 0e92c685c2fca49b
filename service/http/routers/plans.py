"""``POST /v1/plans``: plan a mission in a worker and return the response document."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from ...formats import FORMATS, MEDIA_TYPES
from ...pool import PlanOutcome, RenderedFailureError, WorkerPool
from ...schemas.problem import Problem as ProblemModel
from ...schemas.response import PlanResponse
from ..dependencies import FormatDep, MetricsDep, PlanBodyDep, PoolDep, SettingsDep
from ..problems import PROBLEM_TYPES, Problem, ProblemError, problem_for_exception

__all__ = ["PLAN_RESPONSES", "router"]

log = logging.getLogger("service.plans")


class ClientDisconnectedError(Exception):
    """The client went away before its plan finished (its worker was freed)."""


router = APIRouter(tags=["plans"])


def _describe(*slugs: str) -> str:
    return "\n".join(f"- `{PROBLEM_TYPES[s].uri}`: {PROBLEM_TYPES[s].meaning}" for s in slugs)


#: Documented responses of ``POST /v1/plans`` (status -> OpenAPI response object).
PLAN_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {
        "model": ProblemModel,
        "description": _describe("malformed-json", "malformed-request", "cors-preflight-refused"),
    },
    408: {"model": ProblemModel, "description": _describe("request-timeout")},
    413: {"model": ProblemModel, "description": _describe("body-too-large")},
    415: {"model": ProblemModel, "description": _describe("unsupported-media-type")},
    422: {
        "model": ProblemModel,
        "description": _describe("invalid-request", "no-feasible-route", "compute-budget-exceeded"),
    },
    500: {"model": ProblemModel, "description": _describe("internal-error")},
    503: {
        "model": ProblemModel,
        "description": _describe("overloaded", "worker-lost", "unavailable")
        + "\n\nSent with a Retry-After header (s).",
        "headers": {
            "Retry-After": {"description": "Seconds to wait", "schema": {"type": "integer"}}
        },
    },
}


async def _wait_disconnect(request: Request) -> None:
    """Return when the client goes away (after the body has been read)."""
    while True:
        message = await request.receive()
        if message["type"] == "http.disconnect":
            return


async def _plan_or_disconnect(
    pool: WorkerPool, request: Request, doc: Any, fmt: str
) -> PlanOutcome:
    """Run the plan; if the client disconnects first, cancel it (freeing the worker/slot)."""
    plan_task = asyncio.ensure_future(pool.submit(doc, fmt=fmt))
    watch = asyncio.ensure_future(_wait_disconnect(request))
    try:
        done, _ = await asyncio.wait({plan_task, watch}, return_when=asyncio.FIRST_COMPLETED)
    except asyncio.CancelledError:
        plan_task.cancel()
        raise
    finally:
        watch.cancel()
    if plan_task not in done:
        plan_task.cancel()
        log.info("client disconnected; plan cancelled")
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await plan_task
        raise ClientDisconnectedError
    return plan_task.result()


@router.post(
    "/v1/plans",
    operation_id="createPlan",
    summary="Plan a mission: ranked routes as a GeoJSON FeatureCollection",
    response_model=PlanResponse,
    response_class=Response,
    responses={
        200: {
            "description": "The ranked routes, rendered per `format` (or the Accept header): "
            "GeoJSON by default; QGroundControl .plan, GPX 1.1, KML 2.2 or an SVG picture. "
            "Formats other than GeoJSON carry Content-Disposition with a file name.",
            "content": {
                "application/geo+json": {},
                **{MEDIA_TYPES[f]: {} for f in FORMATS if f not in ("geojson", "qgc-plan")},
            },
        },
        **PLAN_RESPONSES,
    },
)
async def create_plan(
    request: Request,
    chosen: FormatDep,
    doc: PlanBodyDep,
    pool: PoolDep,
    settings: SettingsDep,
    metrics: MetricsDep,
) -> Response:
    """Validate and plan the mission request in a worker process.

    The body is the request document of docs/architecture.md (media type
    application/json or application/geo+json, UTF-8). Errors are RFC 9457 problems.
    """
    try:
        outcome = await _plan_or_disconnect(pool, request, doc, chosen)
    except RenderedFailureError as failure:
        problem = problem_for_exception(
            failure.error, retry_after_s=settings.retry_after_s, doc=doc
        )
        return Response(
            content=failure.body,
            status_code=problem.status,
            media_type=failure.media_type,
            headers={"X-Problem-Type": problem.kind.uri},
        )
    except ClientDisconnectedError:
        # Nobody reads this answer; it only gives the access log and metrics a status.
        raise ProblemError(Problem("client-closed-request", "client disconnected")) from None
    except Exception as exc:
        raise ProblemError(
            problem_for_exception(exc, retry_after_s=settings.retry_after_s, doc=doc)
        ) from exc
    metrics.observe_plan(outcome.timings_ms, outcome.queue_wait_s)
    request.state.plan_figures = {
        "worker_pid": outcome.worker_pid,
        "queue_wait_ms": round(outcome.queue_wait_s * 1000, 3),
        "plan_ms": round(outcome.run_s * 1000, 3),
        "response_bytes": len(outcome.body),
    }
    headers = {}
    if chosen != "geojson":
        headers["Content-Disposition"] = f'attachment; filename="{outcome.filename}"'
    return Response(content=outcome.body, media_type=outcome.media_type, headers=headers)
