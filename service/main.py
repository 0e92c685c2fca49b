"""The ASGI application: :func:`create_app` (factory) and ``app`` (built from the environment).

``uvicorn service.main:app`` (or ``python -m service``) serves it. The worker pool starts in
the lifespan and drains in-flight plans on shutdown. Every error is an RFC 9457 problem
(:mod:`service.problems`); a true bug still answers problem+json (500) and is logged with
its traceback.
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import AsyncIterator, Awaitable, Callable, MutableMapping
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from . import routers
from .dependencies import ACCEPTED_MEDIA_TYPES
from .logs import configure_logging, request_id_from_header, request_id_var
from .metrics import Metrics
from .pool import WorkerPool
from .problems import PROBLEM_MEDIA_TYPE, PROBLEM_TYPES, Problem, ProblemError
from .security import OPEN_PATHS, SECURITY_REQUIREMENT, SECURITY_SCHEMES, ApiKeyMiddleware
from .settings import Settings

__all__ = ["API_VERSION", "app", "build_openapi", "create_app", "problem_response"]

API_VERSION = "1.0.0"

log = logging.getLogger("service")
access_log = logging.getLogger("service.access")

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


def _instance(request_id: str) -> str | None:
    return f"urn:uuid:{request_id}" if request_id else None


def problem_response(problem: Problem, *, request_id: str = "") -> Response:
    """The HTTP answer for ``problem`` (problem+json, its headers, the request id)."""
    rid = request_id or request_id_var.get()
    return Response(
        content=problem.body(instance=_instance(rid)),
        status_code=problem.status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=problem.headers,
    )


class RequestContextMiddleware:
    """Request id, access log, request metrics, and the last-resort 500 problem (pure ASGI)."""

    def __init__(self, app: ASGIApp, *, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        header = None
        for name, value in scope.get("headers", ()):
            if name == b"x-request-id":
                header = value.decode("latin-1")
                break
        rid = request_id_from_header(header)
        token = request_id_var.set(rid)
        state = scope.setdefault("state", {})
        state["request_id"] = rid
        status = 500
        started = False

        async def send_with_id(message: Message) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                started = True
                status = int(message["status"])
                headers = list(message.get("headers", ()))
                headers.append((b"x-request-id", rid.encode()))
                message["headers"] = headers
            await send(message)

        t0 = time.perf_counter()
        try:
            await self.app(scope, receive, send_with_id)
        except Exception:
            log.exception("unhandled error while serving %s %s", scope["method"], scope["path"])
            status = 500
            if not started:
                response = problem_response(
                    Problem("internal-error", "the service failed unexpectedly (a bug, logged)"),
                    request_id=rid,
                )
                await response(scope, receive, send_with_id)
        finally:
            duration_s = time.perf_counter() - t0
            route = scope.get("route")
            label = getattr(route, "path", None) or "unmatched"
            self.metrics.observe_request(label, scope["method"], status, duration_s)
            fields: dict[str, Any] = {
                "method": scope["method"],
                "route": label,
                "status": status,
                "duration_ms": round(duration_s * 1000, 3),
                "request_id": rid,
            }
            figures = state.get("plan_figures")
            if isinstance(figures, dict):
                fields.update(figures)
            access_log.info("%s %s %s", scope["method"], label, status, extra={"fields": fields})
            request_id_var.reset(token)


def _schema_ref(name: str) -> dict[str, str]:
    return {"$ref": f"#/components/schemas/{name}"}


def build_openapi(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document: FastAPI's, plus the hand-read request body and problem types.

    The plan body is read by hand (for the 413/400 guards), so its schema is injected from
    ``service.schemas.request.PlanRequest`` with its ``$defs`` moved into components; error
    responses are declared as ``application/problem+json``.
    """
    doc = get_openapi(
        title=app.title,
        version=app.version,
        description=app.description,
        routes=app.routes,
    )
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    plan_op = doc["paths"]["/v1/plans"]["post"]
    try:
        from .schemas.request import PlanRequest, paper_example

        body_schema = PlanRequest.model_json_schema(ref_template="#/components/schemas/{model}")
        for name, sub in body_schema.pop("$defs", {}).items():
            schemas[name] = sub
        body_schema.pop("examples", None)
        schemas["PlanRequest"] = body_schema
        try:
            example: Any = paper_example()
        except (OSError, ValueError):
            example = None
    except ImportError:  # early builds without the request schema
        schemas["PlanRequest"] = {"type": "object", "title": "PlanRequest"}
        example = None
    media: dict[str, Any] = {"schema": _schema_ref("PlanRequest")}
    if example is not None:
        doc["components"]["examples"] = {
            "paper_scenario": {
                "summary": "Paper-scale scenario (examples/paper_scenario.json)",
                "value": example,
            }
        }
        media["examples"] = {"paper_scenario": {"$ref": "#/components/examples/paper_scenario"}}
    plan_op["requestBody"] = {
        "required": True,
        "description": "The mission request document (UTF-8 JSON object).",
        "content": {mt: copy.deepcopy(media) for mt in ACCEPTED_MEDIA_TYPES},
    }
    for path_item in doc["paths"].values():
        for op in path_item.values():
            for code, response in op.get("responses", {}).items():
                if code.isdigit() and int(code) >= 400:
                    response["content"] = {PROBLEM_MEDIA_TYPE: {"schema": _schema_ref("Problem")}}
    from .formats import MEDIA_TYPES

    text = {"schema": {"type": "string"}}
    plan_op["responses"]["200"]["content"] = {
        MEDIA_TYPES["geojson"]: {"schema": _schema_ref("PlanResponse")},
        MEDIA_TYPES["qgc-plan"]: {
            "schema": {"type": "object", "description": "QGroundControl .plan document"}
        },
        **{MEDIA_TYPES[f]: copy.deepcopy(text) for f in ("gpx", "kml", "svg")},
    }
    plan_op["responses"]["200"]["headers"] = {
        "Content-Disposition": {
            "description": "attachment with a file name (formats other than geojson)",
            "schema": {"type": "string"},
        }
    }
    failed = plan_op["responses"]["422"]
    failed["content"][MEDIA_TYPES["svg"]] = copy.deepcopy(text)
    failed["description"] += (
        "\n\nWith `format=svg`, a mission without a route is answered 422 with the picture "
        "(image/svg+xml) and the problem type in X-Problem-Type."
    )
    failed["headers"] = {
        "X-Problem-Type": {
            "description": "the problem type URN of an svg failure picture",
            "schema": {"type": "string"},
        }
    }
    _add_security(doc)
    return doc


def _add_security(doc: dict[str, Any]) -> None:
    """API-key schemes, required on every operation but the probes, with 401/403 answers."""
    doc["components"]["securitySchemes"] = copy.deepcopy(SECURITY_SCHEMES)
    for path, path_item in doc["paths"].items():
        for op in path_item.values():
            if path in OPEN_PATHS:
                op["security"] = []
                continue
            op["security"] = copy.deepcopy(SECURITY_REQUIREMENT)
            responses = op.setdefault("responses", {})
            for code, slug in (("401", "unauthorized"), ("403", "forbidden")):
                kind = PROBLEM_TYPES[slug]
                response: dict[str, Any] = {
                    "description": f"- `{kind.uri}`: {kind.meaning} (only when the server "
                    "has API keys configured)",
                    "content": {PROBLEM_MEDIA_TYPE: {"schema": _schema_ref("Problem")}},
                }
                if code == "401":
                    response["headers"] = {
                        "WWW-Authenticate": {
                            "description": "Bearer challenge",
                            "schema": {"type": "string"},
                        }
                    }
                responses[code] = response
            op["responses"] = dict(sorted(responses.items()))


def _install_handlers(app: FastAPI) -> None:
    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> Response:
        return problem_response(exc.problem)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> Response:
        slug = {404: "not-found", 405: "method-not-allowed", 413: "body-too-large"}.get(
            exc.status_code
        )
        if slug is None:
            slug = "malformed-json" if 400 <= exc.status_code < 500 else "internal-error"
        problem = Problem(slug, str(exc.detail))
        if exc.headers:
            problem.headers.update(exc.headers)
        return problem_response(problem)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> Response:
        errors = []
        for err in exc.errors():
            loc = [str(p) for p in err.get("loc", ())]
            where, rest = (loc[0], loc[1:]) if loc else ("body", [])
            entry = {"pointer": "/" + "/".join(rest) if where == "body" else "", "detail": ""}
            if where != "body":
                entry["parameter"] = ".".join(rest)
            entry["detail"] = f"{'.'.join(rest) or where}: {err.get('msg', 'invalid')}"
            errors.append(entry)
        detail = errors[0]["detail"] if errors else "invalid request"
        return problem_response(Problem("invalid-request", detail, errors))


def create_app(settings: Settings | None = None, *, start_pool: bool = True) -> FastAPI:
    """Build the application.

    Parameters
    ----------
    settings : Settings, optional
        Defaults to :class:`Settings` read from the ``UAV_PLANNER_*`` environment.
    start_pool : bool
        Start the worker pool in the lifespan (``False``: the app answers 503 ``unavailable``
        for plans; used to export the OpenAPI document).
    """
    settings = settings or Settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        configure_logging(settings.log_level)
        pool = None
        if start_pool:
            pool = WorkerPool(
                workers=settings.workers,
                queue_length=settings.queue_length,
                task=settings.task,
                limits=settings.limits_kwargs(),
                time_budget_s=settings.plan_time_budget_s,
                kill_grace_s=settings.kill_grace_s,
                max_tasks=settings.worker_max_tasks,
                memory_mb=settings.worker_memory_mb,
                start_timeout_s=settings.worker_start_timeout_s,
            )
            await pool.start(wait_ready_s=settings.worker_start_timeout_s)
            app.state.pool = pool
            metrics.attach_pool(pool)
            log.info(
                "planner pool started",
                extra={"fields": {"workers": settings.workers, "queue": settings.queue_length}},
            )
        try:
            yield
        finally:
            if pool is not None:
                log.info(
                    "draining in-flight plans", extra={"fields": {"in_flight": pool.in_flight}}
                )
                await pool.close(
                    drain_timeout_s=settings.plan_time_budget_s + settings.kill_grace_s
                )
                app.state.pool = None
                metrics.attach_pool(None)

    app = FastAPI(
        title="uav-mission-planner",
        version=API_VERSION,
        description=(
            "Plans 2-D UAV missions: ranked, turn-constrained routes around no-go zones "
            "through areas of interest. Errors are RFC 9457 problem documents "
            "(application/problem+json) with stable `type` URNs."
        ),
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.pool = None
    app.include_router(routers.plans.router)
    app.include_router(routers.health.router)
    app.include_router(routers.metrics.router)
    _install_handlers(app)
    # Outermost last: RequestContext (request id, access log) -> CORS (answers preflights,
    # decorates every answer, 401s included) -> API keys -> the routes.
    if settings.auth_enabled:
        app.add_middleware(ApiKeyMiddleware, key_hashes=settings.api_key_sha256)
    if settings.cors_allow_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_allow_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Content-Type", "X-Request-ID", "Authorization", "X-API-Key", "Accept"],
            expose_headers=["X-Request-ID", "Retry-After", "Content-Disposition", "X-Problem-Type"],
            max_age=600,
        )
    app.add_middleware(RequestContextMiddleware, metrics=metrics)

    def custom_openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = build_openapi(app)
        return app.openapi_schema

    app.openapi = custom_openapi  # type: ignore[method-assign]
    return app


app = create_app()
