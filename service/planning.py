"""The one code path from a request document to a response document.

Both the HTTP worker pool and the CLI call :func:`plan_document`; nothing else turns a request
into a plan, so validation, limits and the response shape cannot drift between them.
"""

from __future__ import annotations

from typing import Any

from planner_core.errors import Deadline

from .validation import DEFAULT_LIMITS, RequestLimits, parse_request

__all__ = ["plan_document"]


def plan_document(
    doc: object,
    *,
    limits: RequestLimits = DEFAULT_LIMITS,
    time_budget_s: float | None = None,
) -> dict[str, Any]:
    """Validate ``doc``, plan it and return the response document (a GeoJSON dict).

    Parameters
    ----------
    doc : object
        The decoded request document (see :func:`service.validation.load_json_strict`).
    limits : RequestLimits
        Server limits checked during validation.
    time_budget_s : float or None
        Compute budget in seconds, measured from this call; ``None`` is unlimited.

    Raises
    ------
    planner_core.MissionValidationError
        The request is invalid (every problem, with JSON pointers).
    planner_core.InfeasibleMissionError
        No route satisfies the hard constraints.
    planner_core.ComputeBudgetExceededError
        A node or time limit was exceeded.
    """
    deadline = Deadline.after(time_budget_s)
    mission = parse_request(doc, limits=limits)
    from planner_core.planner import plan  # lazy: keeps this module importable on its own

    document: dict[str, Any] = plan(mission, deadline=deadline).to_document()
    return document
