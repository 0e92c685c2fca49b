"""The planning pipeline.

:func:`plan` runs mission -> graph (geodesy, zones, nodes, edges) -> cost -> search ->
alternatives -> routes and returns a :class:`PlanResult`, pure data; the service renders it
(``service/formats``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from .cost import CostModel, EdgeCosts
from .diagnostics import diagnose_infeasible
from .errors import Deadline, PlanWarning
from .graph import Graph, build_graph
from .mission import Mission
from .routes import SAME_PATH_TOLERANCE_M, Route, build_route, shared_fraction, short_legs
from .search import (
    COST_QUANTUM,
    DEFAULT_MAX_LABELS,
    RouteCandidate,
    SearchResult,
    k_best_routes,
)

__all__ = ["SAME_PATH_SHARE", "PlanResult", "plan", "warm_up"]

#: A route sharing more than this fraction of its length with a better one flies the same
#: path (it differs only by waypoints on straight legs): it is never reported twice.
SAME_PATH_SHARE = 0.999

#: Most candidates the distinct-route selection asks the search for (doubling from k).
MAX_CANDIDATES = 16


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Everything one plan produced.

    Attributes
    ----------
    mission : Mission
    graph : Graph
    costs : EdgeCosts
    routes : tuple of Route
        Ranked, best first (at least one).
    search : SearchResult
        The last search run (the candidates the routes were chosen from).
    exhaustive : bool
        True when the routes are provably the best distinct feasible ones.
    timings_ms : dict of str to float
        Phase timings: ``zones``, ``nodes``, ``edges``, ``cost``, ``search``, ``routes``, ``total``.
    warnings : list of PlanWarning
    """

    mission: Mission
    graph: Graph
    costs: EdgeCosts
    routes: tuple[Route, ...]
    search: SearchResult
    exhaustive: bool
    timings_ms: dict[str, float]
    warnings: list[PlanWarning] = field(default_factory=list)


def warm_up() -> float:
    """Compile (or load from numba's cache) every compiled kernel; seconds spent.

    The edge-feasibility and search kernels; call once at process start so that no plan pays
    for compilation (several seconds cold, about 0.2 s from the cache). Never raises.
    """
    from . import edges, search

    t0 = time.perf_counter()
    edges.warm_up()
    search.warm_up()
    return time.perf_counter() - t0


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1000.0


def _search(
    graph: Graph,
    cost: NDArray[np.float64],
    mission: Mission,
    *,
    max_turn_deg: float,
    k: int,
    max_length_m: float,
    deadline: Deadline | None,
    max_labels: int | None = None,
) -> SearchResult:
    """Run the search the mission asks for on the given edge costs.

    ``max_labels`` bounds the exact search's label widening; ``None`` means ``k``.
    """
    common: dict[str, Any] = {
        "n_nodes": graph.n_nodes,
        "src": graph.src,
        "dst": graph.dst,
        "cost": cost,
        "length_m": graph.length_m,
        "azimuth_departure_deg": graph.azimuth_departure_deg,
        "azimuth_arrival_deg": graph.azimuth_arrival_deg,
        "max_turn_deg": max_turn_deg,
        "k": k,
        "max_length_m": max_length_m,
        "deadline": deadline,
    }
    if mission.options.algorithm == "paper":
        from .paper import paper_routes

        paper_result: SearchResult = paper_routes(**common)
        return paper_result
    # No label widening inside the search beyond the candidates asked for: the planner widens
    # by asking for more candidates. With the range limit binding, the search's own doubling
    # rarely certifies anything at mission scale and costs two passes a doubling.
    return k_best_routes(**common, max_labels=k if max_labels is None else max_labels)


def _same_corridor_m(mission: Mission) -> float:
    """Distance (m) within which two routes fly the same corridor: a tenth of a turn radius."""
    return max(SAME_PATH_TOLERANCE_M, 0.1 * mission.vehicle.turn_radius_m)


def _distinct(
    candidates: tuple[RouteCandidate, ...] | list[RouteCandidate],
    graph: Graph,
    *,
    k: int,
    max_share: float,
    tolerance_m: float,
    kept: list[RouteCandidate] | None = None,
) -> list[RouteCandidate]:
    """Extend ``kept`` with candidates (in rank order) that differ enough from the ones kept.

    A candidate is kept when at most ``min(max_share, SAME_PATH_SHARE)`` of its length flies
    within ``tolerance_m`` of each kept one (:func:`~.routes.shared_fraction`). Stops at
    ``k``. O(c k) overlap tests.
    """
    limit = min(max_share, SAME_PATH_SHARE)
    out: list[RouteCandidate] = list(kept or [])
    out_xy = [graph.xy[c.nodes] for c in out]
    for cand in candidates:
        if len(out) == k:
            break
        xy = graph.xy[cand.nodes]
        if all(shared_fraction(b, xy, tolerance_m=tolerance_m) <= limit for b in out_xy):
            out.append(cand)
            out_xy.append(xy)
    return out


def _corridor_edges(
    graph: Graph, routes: list[RouteCandidate], *, tolerance_m: float
) -> NDArray[np.bool_]:
    """Edges lying within ``tolerance_m`` of any of ``routes`` (ends and middle). O(E)."""
    lines = shapely.multilinestrings([shapely.LineString(graph.xy[r.nodes]) for r in routes])
    corridor = shapely.buffer(lines, tolerance_m)
    shapely.prepare(corridor)
    near_node = shapely.contains_xy(corridor, graph.xy[:, 0], graph.xy[:, 1])
    mid = 0.5 * (graph.xy[graph.src] + graph.xy[graph.dst])
    near_mid = shapely.contains_xy(corridor, mid[:, 0], mid[:, 1])
    return np.asarray(near_node[graph.src] & near_node[graph.dst] & near_mid, dtype=bool)


def _select_routes(
    graph: Graph, costs: EdgeCosts, mission: Mission, *, deadline: Deadline | None
) -> tuple[list[RouteCandidate], SearchResult, bool]:
    """The k best distinct routes: ``(routes, last search, exhaustive)``.

    First the exact enumeration in cost order, asking the search for more candidates
    (doubling up to :data:`MAX_CANDIDATES`) until k distinct ones are found or they run out.
    When near-identical variants flood the candidates (e.g. weights that make length and
    waypoints free), alternatives are sought by penalising the legs along the routes already
    chosen (the penalty method of alternative-route planners); such a result is ranked by true
    cost but is not certified (``exhaustive`` False).
    """
    o = mission.options
    tol = _same_corridor_m(mission)

    def search(cost: NDArray[np.float64], k: int, max_labels: int | None = None) -> SearchResult:
        return _search(
            graph,
            cost,
            mission,
            max_turn_deg=mission.vehicle.max_turn_deg,
            k=k,
            max_length_m=mission.vehicle.max_range_m,
            deadline=deadline,
            max_labels=max_labels,
        )

    n_candidates = o.routes
    while True:
        result = search(costs.total, n_candidates)
        if not result.routes and not result.exhaustive:
            # the best-effort labels all failed: widen before concluding that none exists,
            # then fall back to the shortest routes (ranked by length the range pruning is
            # exact), re-costed, so that a feasible route is never reported as missing
            result = search(costs.total, n_candidates, DEFAULT_MAX_LABELS)
            if not result.routes:
                by_length = np.where(np.isfinite(costs.total), graph.length_m, np.inf)
                shortest = search(by_length, n_candidates, DEFAULT_MAX_LABELS)
                routes = [
                    replace(c, cost=float(np.sum(costs.total[c.edges]))) for c in shortest.routes
                ]
                routes.sort(key=lambda c: (round(c.cost / COST_QUANTUM), c.edges.shape[0]))
                result = replace(shortest, routes=tuple(routes), exhaustive=False)
        chosen = _distinct(result.routes, graph, k=o.routes, max_share=o.max_share, tolerance_m=tol)
        ran_out = len(result.routes) < n_candidates
        if len(chosen) == o.routes or ran_out or n_candidates >= MAX_CANDIDATES:
            break
        n_candidates = min(2 * n_candidates, MAX_CANDIDATES)
    exhaustive = bool(result.exhaustive) and (len(chosen) == o.routes or ran_out)
    if not chosen or len(chosen) == o.routes or ran_out:
        return chosen, result, exhaustive

    finite = costs.total[np.isfinite(costs.total)]
    penalty = float(np.ptp(finite)) + 1.0 if finite.size else 1.0
    for _ in range(2 * o.routes):
        along = _corridor_edges(graph, chosen, tolerance_m=tol)
        penalised = np.where(along, costs.total + penalty, costs.total)
        # true costs of the alternatives, from the unpenalised edge costs
        alternatives = [
            replace(c, cost=float(np.sum(costs.total[c.edges])))
            for c in search(penalised, o.routes).routes
        ]
        before = len(chosen)
        chosen = _distinct(
            alternatives,
            graph,
            k=before + 1,
            max_share=o.max_share,
            tolerance_m=tol,
            kept=chosen,
        )
        if len(chosen) == before or len(chosen) == o.routes:
            break
    chosen.sort(key=lambda c: (round(c.cost / COST_QUANTUM), c.edges.shape[0], c.length_m))
    return chosen, result, False


def _plan_warnings(
    mission: Mission, routes: tuple[Route, ...], result: SearchResult, *, exhaustive: bool
) -> list[PlanWarning]:
    """What the user should know about the routes: fewer than asked, an uncertified
    ranking, waypoints beyond N_max, legs shorter than their turns need."""
    o = mission.options
    warnings: list[PlanWarning] = []
    if len(routes) < o.routes:
        warnings.append(
            PlanWarning(
                "fewer-routes",
                ("options", "routes"),
                f"options.routes asked for {o.routes} distinct routes; only "
                f"{len(routes)} "
                + ("exist" if exhaustive else "were found within the search bounds")
                + " under the constraints",
            )
        )
    if not exhaustive:
        if o.algorithm == "paper":
            why = "the paper's multiple-route procedure does not certify its ranking"
        elif result.stats.get("pruned_by_length"):
            why = (
                "with vehicle.max_range_m binding, the search could not certify that no "
                "better feasible route exists within its label bound"
            )
        else:
            why = "the search reached its label or candidate bound before certifying it"
        warnings.append(
            PlanWarning(
                "best-effort-ranking",
                ("options", "algorithm") if o.algorithm == "paper" else (),
                f"the ranking is best effort: every route meets every constraint, "
                f"but {why} (plan.exhaustive is false)",
            )
        )
    for r in routes:
        if r.waypoint_count > o.max_waypoints:
            warnings.append(
                PlanWarning(
                    "max-waypoints-exceeded",
                    ("options", "max_waypoints"),
                    f"route {r.rank} has {r.waypoint_count} waypoints, more than "
                    f"options.max_waypoints {o.max_waypoints} (N_max normalizes the waypoint "
                    "term; it is not a hard limit)",
                )
            )
        short = short_legs(r, turn_radius_m=mission.vehicle.turn_radius_m)
        if short.size:
            warnings.append(
                PlanWarning(
                    "leg-shorter-than-turns",
                    ("vehicle", "turn_radius_m"),
                    f"route {r.rank}: {short.size} leg(s) (first: leg "
                    f"{int(short[0]) + 1}) are shorter than the turns at their ends need "
                    "with vehicle.turn_radius_m "
                    f"{mission.vehicle.turn_radius_m:g} (R tan(turn/2) at each end); the flown "
                    "path cuts those corners",
                )
            )
    return warnings


def plan(mission: Mission, *, deadline: Deadline | None = None) -> PlanResult:
    """Plan a mission: the k best routes under every hard constraint.

    Parameters
    ----------
    mission : Mission
        A validated mission.
    deadline : Deadline, optional
        Cooperative time budget; exceeding it raises ``ComputeBudgetExceededError``.

    Returns
    -------
    PlanResult

    Raises
    ------
    MissionValidationError
        Start or end inside a zone, points too far apart for the local projection, ...
    InfeasibleMissionError
        No route satisfies the constraints; names the blocking one.
    ComputeBudgetExceededError
        Too many nodes or over the time budget.

    Notes
    -----
    Complexity: graph O(N^2) candidate legs, search O(E log E) (exact algorithm).
    """
    t_total = time.perf_counter()
    graph = build_graph(mission, deadline=deadline)
    timings = dict(graph.timings_ms)

    t0 = time.perf_counter()
    model = CostModel.from_mission(mission)
    aoi_values = np.array([a.value for a in mission.aois], dtype=np.float64)
    costs = model.edge_costs(graph, aoi_values)
    timings["cost"] = _ms(t0)
    if deadline is not None:
        deadline.check("cost")

    t0 = time.perf_counter()
    chosen, result, exhaustive = _select_routes(graph, costs, mission, deadline=deadline)
    timings["search"] = _ms(t0)
    if not chosen:
        raise diagnose_infeasible(mission, graph, costs, deadline=deadline)

    t0 = time.perf_counter()
    routes = tuple(
        build_route(rank=i + 1, candidate=c, graph=graph, costs=costs, mission=mission)
        for i, c in enumerate(chosen)
    )
    timings["routes"] = _ms(t0)
    timings["total"] = _ms(t_total)

    warnings = [*graph.warnings, *_plan_warnings(mission, routes, result, exhaustive=exhaustive)]
    return PlanResult(
        mission=mission,
        graph=graph,
        costs=costs,
        routes=routes,
        search=result,
        exhaustive=exhaustive,
        timings_ms=timings,
        warnings=warnings,
    )
