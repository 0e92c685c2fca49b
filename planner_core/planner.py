"""The planning pipeline and its response document.

:func:`plan` runs mission -> graph (geodesy, zones, nodes, edges) -> cost -> search -> routes
and returns a :class:`PlanResult`; :meth:`PlanResult.to_document` renders the GeoJSON
FeatureCollection the service and the CLI hand out (see ``docs/architecture.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .cost import CostModel, EdgeCosts
from .errors import Deadline, InfeasibleMissionError
from .graph import Graph, NodeKind, build_graph
from .mission import Mission
from .routes import Route, build_route
from .search import SearchResult, k_best_routes

__all__ = ["PlanResult", "plan"]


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
    timings_ms : dict of str to float
        Phase timings: ``zones``, ``nodes``, ``edges``, ``cost``, ``search``, ``routes``, ``total``.
    warnings : list of dict
        ``{"code", "pointer", "detail"}`` entries.
    """

    mission: Mission
    graph: Graph
    costs: EdgeCosts
    routes: tuple[Route, ...]
    search: SearchResult
    timings_ms: dict[str, float]
    warnings: list[dict[str, str]] = field(default_factory=list)

    def plan_member(self) -> dict[str, Any]:
        """The ``plan`` member: algorithm, counts, exhaustiveness, timings, warnings."""
        g, o = self.graph, self.mission.options
        return {
            "algorithm": o.algorithm,
            "node_count": g.n_nodes,
            "edge_count": g.n_edges,
            "candidate_edge_count": g.candidate_edges,
            "nodes_removed": dict(g.removed),
            "max_waypoints": o.max_waypoints,
            "routes_requested": o.routes,
            "routes_found": len(self.routes),
            "exhaustive": bool(self.search.exhaustive),
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
            "warnings": list(self.warnings),
        }

    def graph_member(self) -> dict[str, Any]:
        """The ``graph`` member: nodes ``[lon, lat]``, kinds and edges in sorted order."""
        g = self.graph
        return {
            "nodes": g.lonlat.tolist(),
            "kinds": [NodeKind(int(k)).label for k in g.kinds],
            "edges": np.column_stack([g.src, g.dst]).tolist(),
        }

    def to_document(self) -> dict[str, Any]:
        """The response document: a GeoJSON FeatureCollection with ``plan`` (and ``graph``)."""
        doc: dict[str, Any] = {
            "type": "FeatureCollection",
            "features": [r.to_feature() for r in self.routes],
            "plan": self.plan_member(),
        }
        if "graph" in self.mission.options.include:
            doc["graph"] = self.graph_member()
        return doc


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
) -> SearchResult:
    """Run the search the mission asks for on the given edge costs."""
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
    return k_best_routes(**common, max_share=mission.options.max_share)


def diagnose_infeasible(
    mission: Mission, graph: Graph, costs: EdgeCosts, *, deadline: Deadline | None = None
) -> InfeasibleMissionError:
    """Explain why no route exists, naming the blocking constraint with numbers.

    Relaxes the hard constraints one family at a time (zones/graph connectivity, approach
    tolerance, turn limit, range) with the exact search, and reports the first family whose
    relaxation makes a route appear. Complexity: a few searches, O(E log E) each.
    """
    v = mission.vehicle
    target = graph.n_nodes - 1
    into = graph.dst == target
    n_into = int(np.count_nonzero(into))
    n_into_ok = int(np.count_nonzero(into & costs.feasible))
    diagnostics: dict[str, Any] = {
        "node_count": graph.n_nodes,
        "edge_count": graph.n_edges,
        "edges_into_end": n_into,
        "edges_into_end_within_approach_tolerance": n_into_ok,
        "nodes_removed": dict(graph.removed),
        "max_range_m": v.max_range_m,
        "max_turn_deg": v.max_turn_deg,
    }

    def found(cost: NDArray[np.float64], *, turn: float, length: float) -> SearchResult:
        return k_best_routes(
            n_nodes=graph.n_nodes,
            src=graph.src,
            dst=graph.dst,
            cost=cost,
            length_m=graph.length_m,
            azimuth_departure_deg=graph.azimuth_departure_deg,
            azimuth_arrival_deg=graph.azimuth_arrival_deg,
            max_turn_deg=turn,
            max_length_m=length,
            k=1,
            deadline=deadline,
        )

    # 1. Connectivity alone (no turn, approach or length limits), by graph length.
    if not found(graph.length_m, turn=180.0, length=math.inf).routes:
        return InfeasibleMissionError(
            "zones",
            f"no-go zones seal off the end: no obstacle-free chain of legs joins start and end "
            f"({n_into} legs reach the end; {graph.n_nodes} nodes, {graph.n_edges} legs after "
            f"expanding the zones)",
            diagnostics=diagnostics,
        )
    # 2. Approach tolerance.
    if n_into_ok == 0 or not found(costs.total, turn=180.0, length=math.inf).routes:
        return InfeasibleMissionError(
            "approach_tolerance",
            f"no leg reaches the end within approach_tolerance_deg "
            f"{mission.approach_tolerance_deg:g} of approach_azimuth_deg "
            f"{mission.approach_azimuth_deg:g} ({n_into} legs reach the end, "
            f"{n_into_ok} within tolerance)",
            diagnostics=diagnostics,
        )
    # 3. Turn limit (with the approach tolerance, without the length limit).
    by_length = np.where(np.isfinite(costs.total), graph.length_m, np.inf)
    if not found(by_length, turn=v.max_turn_deg, length=math.inf).routes:
        return InfeasibleMissionError(
            "turn_limit",
            f"every obstacle-free route needs a turn sharper than vehicle.max_turn_deg "
            f"{v.max_turn_deg:g}",
            diagnostics=diagnostics,
        )
    # 4. Range: the shortest turn-feasible route is longer than L_max.
    shortest = found(by_length, turn=v.max_turn_deg, length=math.inf).routes[0]
    diagnostics["shortest_feasible_length_m"] = shortest.length_m
    return InfeasibleMissionError(
        "range",
        f"the shortest route that avoids the zones and respects the turn limit is "
        f"{shortest.length_m / 1000:.1f} km, more than vehicle.max_range_m "
        f"{v.max_range_m / 1000:.1f} km",
        diagnostics=diagnostics,
    )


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
    result = _search(
        graph,
        costs.total,
        mission,
        max_turn_deg=mission.vehicle.max_turn_deg,
        k=mission.options.routes,
        max_length_m=mission.vehicle.max_range_m,
        deadline=deadline,
    )
    timings["search"] = _ms(t0)
    if not result.routes:
        raise diagnose_infeasible(mission, graph, costs, deadline=deadline)

    t0 = time.perf_counter()
    routes = tuple(
        build_route(rank=i + 1, candidate=c, graph=graph, costs=costs, mission=mission)
        for i, c in enumerate(result.routes)
    )
    timings["routes"] = _ms(t0)
    timings["total"] = _ms(t_total)

    warnings = [
        {"code": code, "pointer": pointer, "detail": detail}
        for code, pointer, detail in graph.warnings
    ]
    o = mission.options
    if len(routes) < o.routes:
        warnings.append(
            {
                "code": "fewer-routes",
                "pointer": "/options/routes",
                "detail": f"options.routes asked for {o.routes} routes; only {len(routes)} "
                + ("exist" if result.exhaustive else "were found within the label bound")
                + " under the constraints",
            }
        )
    for r in routes:
        if r.waypoint_count > o.max_waypoints:
            warnings.append(
                {
                    "code": "max-waypoints-exceeded",
                    "pointer": "/options/max_waypoints",
                    "detail": f"route {r.rank} has {r.waypoint_count} waypoints, more than "
                    f"options.max_waypoints {o.max_waypoints} (N_max normalizes the waypoint "
                    "term; it is not a hard limit)",
                }
            )
    return PlanResult(
        mission=mission,
        graph=graph,
        costs=costs,
        routes=routes,
        search=result,
        timings_ms=timings,
        warnings=warnings,
    )
