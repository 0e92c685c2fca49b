"""The one code path from a request document to a rendered response.

Both the HTTP worker pool and the CLI call :func:`plan_rendered`; nothing else turns a request
into a plan, so validation, limits, rendering and the response shape cannot drift between them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planner_core.errors import Deadline, InfeasibleMissionError

from .formats import DEFAULT_FORMAT, Rendered, render, render_failure
from .formats.geojson import plan_member
from .request import DEFAULT_LIMITS, RequestLimits, parse_request

__all__ = ["RENDER_ALLOWANCE_S", "PlanOutput", "plan_rendered"]

#: Time (s) a plan whose search was cut short by its budget (``time-budget``) still gets to
#: render its routes; the pool's hard kill (budget + ``kill_grace_s``, 2 s by default) stays
#: the backstop.
RENDER_ALLOWANCE_S = 1.0


def _render_deadline(server: Deadline, stats: dict[str, float | int]) -> Deadline:
    """The server's deadline, at least :data:`RENDER_ALLOWANCE_S` from now after a
    ``time-budget`` cut (the routes found by then are the answer)."""
    if not stats.get("time_budget_exhausted") or server.at is None:
        return server
    import time

    return Deadline(max(server.at, time.monotonic() + RENDER_ALLOWANCE_S), server.budget_s)


@dataclass(frozen=True, slots=True)
class PlanOutput:
    """A rendered plan (or, for pictures, a rendered failure).

    Attributes
    ----------
    rendered : Rendered
        Body, media type and a file name.
    plan : dict
        The response's ``plan`` member (timings, counts, warnings); empty on failure.
    error : InfeasibleMissionError or None
        Set when no route exists and the format draws the mission with the reason
        (``svg``); the caller answers it as a failure with this body.
    """

    rendered: Rendered
    plan: dict[str, Any] = field(default_factory=dict)
    error: InfeasibleMissionError | None = None


def plan_rendered(
    doc: object,
    *,
    fmt: str = DEFAULT_FORMAT,
    limits: RequestLimits = DEFAULT_LIMITS,
    time_budget_s: float | None = None,
) -> PlanOutput:
    """Validate ``doc``, plan it and render the result in format ``fmt``.

    Parameters
    ----------
    doc : object
        The decoded request document (see :func:`service.request.load_json_strict`).
    fmt : str
        One of :data:`service.formats.FORMATS`.
    limits : RequestLimits
        Server limits checked during validation.
    time_budget_s : float or None
        Compute budget in seconds, measured from this call; ``None`` is unlimited. A
        request's ``options.timeout_ms`` lowers it for the plan (never raises it); rendering
        keeps the server's budget, and a plan cut short by its budget after a first route
        (warning ``time-budget``) still gets :data:`RENDER_ALLOWANCE_S` to render.

    Raises
    ------
    planner_core.MissionValidationError
        The request is invalid (every problem, with JSON pointers).
    planner_core.InfeasibleMissionError
        No route satisfies the hard constraints (except for ``svg``, see :class:`PlanOutput`).
    planner_core.ComputeBudgetExceededError
        A node or time limit was exceeded.
    """
    server = Deadline.after(time_budget_s)
    mission = parse_request(doc, limits=limits)
    timeout_ms = mission.options.timeout_ms
    deadline = server.capped(None if timeout_ms is None else timeout_ms / 1000.0)
    from planner_core.planner import plan  # lazy: keeps this module light to import

    try:
        result = plan(mission, deadline=deadline)
    except InfeasibleMissionError as exc:
        if fmt != "svg":
            raise
        # the diagnosed graph; none when the end is beyond range: the mission alone is drawn
        return PlanOutput(render_failure(mission, exc.graph, exc, fmt=fmt), error=exc)
    rendered = render(
        result,
        fmt=fmt,
        deadline=_render_deadline(server, result.search.stats),
        max_bytes=limits.max_response_bytes,
        airborne_start=mission.start_airborne,
    )
    return PlanOutput(rendered, plan_member(result))
