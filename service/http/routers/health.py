"""Liveness and readiness probes."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from ...schemas.problem import Problem as ProblemModel
from ..dependencies import OptionalPoolDep, SettingsDep
from ..problems import Problem, ProblemError

router = APIRouter(tags=["operations"])


@router.get(
    "/healthz",
    operation_id="getHealth",
    summary="Liveness: the process answers (does not check the pool)",
    response_model=dict[str, str],
)
async def healthz() -> dict[str, str]:
    """Cheap liveness probe: 200 while the event loop runs."""
    return {"status": "ok"}


@router.get(
    "/readyz",
    operation_id="getReadiness",
    summary="Readiness: a planner worker is alive and the queue is not full",
    response_model=dict[str, Any],
    responses={503: {"model": ProblemModel, "description": "Not ready (starting, full, stopping)"}},
)
async def readyz(pool: OptionalPoolDep, settings: SettingsDep) -> JSONResponse:
    """200 with pool figures when a plan request would be accepted, else 503 ``unavailable``.

    The figures are the pool's real capacity: workers idle, busy, starting and dead (being
    replaced), queue depth, requests in flight, capacity and restarts so far.
    """
    if pool is None or not pool.ready:
        why = "the planner pool is not running"
        if pool is not None and pool.live_workers == 0:
            why = "no planner worker is alive yet"
        elif pool is not None and pool.in_flight >= pool.capacity:
            why = "all planner workers are busy and the queue is full"
        problem = Problem("unavailable", why)
        problem.headers["Retry-After"] = str(settings.retry_after_s)
        raise ProblemError(problem)
    return JSONResponse({"status": "ready", "workers_live": pool.live_workers, **pool.stats()})
