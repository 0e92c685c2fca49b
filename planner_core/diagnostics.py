"""Why no route exists, in terms a mission planner understands.

:func:`diagnose_infeasible` (same signature as ``planner.diagnose_infeasible``) relaxes the
hard constraints one family at a time and names the first whose relaxation makes a route
appear, with the numbers behind the verdict:

1. ``range`` (straight line): the geodesic |IF| already exceeds ``vehicle.max_range_m``.
2. ``range`` (detour): the range ellipse removed nodes, and in the graph rebuilt without it a
   route that meets every other constraint exists, only longer than ``max_range_m``. This
   case used to be misreported as "zones seal off the end": when the ellipse removes the
   detour nodes, the range-limited graph has no obstacle-free chain at all.
3. ``zones``: even without turn, approach and range limits no obstacle-free chain of legs
   joins start and end.
4. ``approach_tolerance``: no leg into F is within the tolerance (with the closest arrival
   azimuth available), or such legs exist but none can be reached.
5. ``turn_limit``: every obstacle-free route turns more sharply than ``max_turn_deg``; gives
   the smallest turn limit that would admit a route (bisection to 0.5 deg).
6. ``range``: the shortest turn-feasible route is longer than ``max_range_m``.

``diagnostics`` always holds ``straight_line_m``, ``max_range_m``, ``max_turn_deg``,
``edges_into_end``, ``edges_into_end_within_approach_tolerance``, ``nodes_removed`` and a
``checks`` dict with one sentence per family saying whether it blocks and why.

Pure: numpy and the planner's own modules, no web imports.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .cost import CostModel, EdgeCosts
from .errors import Deadline, FieldPath, InfeasibleMissionError, PlannerError
from .geodesy import angle_difference_deg, geodesic_inverse
from .graph import Graph, build_graph
from .mission import Mission
from .search import SearchProblem, SearchResult, k_best_routes

__all__ = ["diagnose_infeasible"]

#: Range used when rebuilding the graph without the range ellipse, as a multiple of |IF|.
RELAXED_RANGE_FACTOR = 3.0

#: The mission field each blocking constraint names (a ``FieldPath``).
CONSTRAINT_FIELDS: dict[str, FieldPath] = {
    "range": ("vehicle", "max_range_m"),
    "turn_limit": ("vehicle", "max_turn_deg"),
    "zones": ("nogo_zones",),
    "approach_tolerance": ("approach_tolerance_deg",),
}


def _found(
    graph: Graph,
    cost: NDArray[np.float64],
    *,
    turn: float,
    length: float,
    deadline: Deadline | None,
) -> SearchResult:
    return k_best_routes(
        SearchProblem.from_graph(graph, cost),
        max_turn_deg=turn,
        max_length_m=length,
        k=1,
        deadline=deadline,
    )


def _km(m: float) -> str:
    return f"{m / 1000:.1f} km"


def _costs(mission: Mission, graph: Graph) -> EdgeCosts:
    aoi_values = np.array([a.value for a in mission.aois], dtype=np.float64)
    return CostModel.from_mission(mission).edge_costs(graph, aoi_values)


def diagnose_infeasible(
    mission: Mission, graph: Graph, costs: EdgeCosts, *, deadline: Deadline | None = None
) -> InfeasibleMissionError:
    """Explain why no route exists, naming the blocking constraint with numbers.

    Parameters
    ----------
    mission : Mission
    graph : Graph
        The graph the failed search ran on.
    costs : EdgeCosts
        Its edge costs (``feasible`` marks legs into F within the approach tolerance).
    deadline : Deadline, optional

    Returns
    -------
    InfeasibleMissionError
        ``constraint`` one of ``range``, ``zones``, ``approach_tolerance``, ``turn_limit``.

    Notes
    -----
    A few exact searches, O(E log E) each; the turn-limit bisection adds about 9; the range
    relaxation one graph build.
    """
    v = mission.vehicle
    _, _, d_if_arr = geodesic_inverse(
        mission.start[0], mission.start[1], mission.end[0], mission.end[1]
    )
    d_if = float(np.asarray(d_if_arr).reshape(-1)[0])
    checks: dict[str, str] = {}
    diagnostics: dict[str, Any] = {
        "straight_line_m": d_if,
        "max_range_m": v.max_range_m,
        "max_turn_deg": v.max_turn_deg,
        "node_count": graph.n_nodes,
        "edge_count": graph.n_edges,
        "nodes_removed": dict(graph.removed),
        "checks": checks,
    }
    if d_if > v.max_range_m:
        checks["range"] = f"blocks: straight line {_km(d_if)} > max_range_m {_km(v.max_range_m)}"
        return InfeasibleMissionError(
            "range",
            f"the end is {_km(d_if)} from the start in a straight line, more than "
            f"vehicle.max_range_m {_km(v.max_range_m)}",
            field=CONSTRAINT_FIELDS["range"],
            diagnostics=diagnostics,
            graph=graph,
        )

    # Range relaxation: rebuild without the ellipse when it removed nodes.
    work_mission, work_graph, work_costs = mission, graph, costs
    relaxed = False
    removed_by_ellipse = int(graph.removed.get("range_ellipse", 0))
    if removed_by_ellipse > 0:
        wide = replace(
            mission,
            vehicle=replace(v, max_range_m=max(v.max_range_m, RELAXED_RANGE_FACTOR * d_if)),
        )
        try:
            g2 = build_graph(wide, deadline=deadline)
        except PlannerError:
            g2 = None
        if g2 is not None:
            work_mission, work_graph, work_costs = wide, g2, _costs(wide, g2)
            relaxed = True

    g, c = work_graph, work_costs
    target = g.n_nodes - 1
    into = g.dst == target
    n_into = int(np.count_nonzero(into))
    n_into_ok = int(np.count_nonzero(into & c.feasible))
    diagnostics["edges_into_end"] = n_into
    diagnostics["edges_into_end_within_approach_tolerance"] = n_into_ok
    if relaxed:
        diagnostics["relaxed_range_m"] = work_mission.vehicle.max_range_m
        diagnostics["relaxed_node_count"] = g.n_nodes
    by_length = np.where(np.isfinite(c.total), g.length_m, np.inf)

    # Zones: connectivity alone.
    if not _found(g, g.length_m, turn=180.0, length=math.inf, deadline=deadline).routes:
        checks["zones"] = (
            f"blocks: no obstacle-free chain of legs from start to end ({n_into} legs reach "
            "the end, none of them reachable from the start)"
        )
        return InfeasibleMissionError(
            "zones",
            f"no-go zones seal off the end: no obstacle-free chain of legs joins start and end "
            f"({n_into} legs reach the end but none is reachable from the start; "
            f"{g.n_nodes} nodes, {g.n_edges} legs after expanding the zones)",
            field=CONSTRAINT_FIELDS["zones"],
            diagnostics=diagnostics,
            graph=graph,
        )
    checks["zones"] = "passes: an obstacle-free chain of legs joins start and end"

    # Approach tolerance, judged on the mission's own graph: legs within tolerance that exist
    # only from nodes outside the range ellipse do not make the approach feasible.
    if mission.approach_azimuth_deg is not None:
        into0 = graph.dst == graph.n_nodes - 1
        if not np.any(into0 & costs.feasible):
            g, c, into, n_into = graph, costs, into0, int(np.count_nonzero(into0))
            n_into_ok = 0
            diagnostics["edges_into_end"] = n_into
            diagnostics["edges_into_end_within_approach_tolerance"] = 0
        arrivals = g.azimuth_arrival_deg[into]
        deviation = angle_difference_deg(arrivals, mission.approach_azimuth_deg)
        best = int(np.argmin(deviation)) if deviation.size else -1
        if best >= 0:
            diagnostics["closest_arrival_azimuth_deg"] = float(arrivals[best])
            diagnostics["closest_arrival_deviation_deg"] = float(deviation[best])
        reachable = n_into_ok > 0 and bool(
            _found(g, c.total, turn=180.0, length=math.inf, deadline=deadline).routes
        )
        if not reachable:
            closest = (
                f"; the closest leg into the end arrives at {float(arrivals[best]):.1f} deg, "
                f"{float(deviation[best]):.1f} deg off"
                if best >= 0
                else ""
            )
            why = (
                f"no leg reaches the end within approach_tolerance_deg "
                f"{mission.approach_tolerance_deg:g} of approach_azimuth_deg "
                f"{mission.approach_azimuth_deg:g} ({n_into} legs reach the end, "
                f"{n_into_ok} within tolerance{closest})"
                if n_into_ok == 0
                else f"{n_into_ok} of the {n_into} legs into the end are within "
                f"approach_tolerance_deg {mission.approach_tolerance_deg:g} of "
                f"approach_azimuth_deg {mission.approach_azimuth_deg:g}, but none of them "
                "can be reached from the start without crossing a zone"
            )
            checks["approach_tolerance"] = f"blocks: {why}"
            return InfeasibleMissionError(
                "approach_tolerance",
                why,
                field=CONSTRAINT_FIELDS["approach_tolerance"],
                diagnostics=diagnostics,
                graph=graph,
            )
        checks["approach_tolerance"] = (
            f"passes: {n_into_ok} of {n_into} legs into the end within tolerance"
        )
    else:
        checks["approach_tolerance"] = "passes: no approach azimuth requested"

    # Turn limit (with the approach tolerance, without the length limit).
    if not _found(g, by_length, turn=v.max_turn_deg, length=math.inf, deadline=deadline).routes:
        lo, hi = v.max_turn_deg, 180.0
        while hi - lo > 0.5:
            mid = 0.5 * (lo + hi)
            ok = _found(g, by_length, turn=mid, length=math.inf, deadline=deadline).routes
            lo, hi = (lo, mid) if ok else (mid, hi)
        diagnostics["min_turn_limit_needed_deg"] = hi
        checks["turn_limit"] = (
            f"blocks: the gentlest obstacle-free route turns up to about {hi:.1f} deg "
            f"> max_turn_deg {v.max_turn_deg:g}"
        )
        return InfeasibleMissionError(
            "turn_limit",
            f"every obstacle-free route needs a turn sharper than vehicle.max_turn_deg "
            f"{v.max_turn_deg:g} deg; the gentlest one needs about {hi:.1f} deg "
            "(raise max_turn_deg, or add manual waypoints to smooth the turns)",
            field=CONSTRAINT_FIELDS["turn_limit"],
            diagnostics=diagnostics,
            graph=graph,
        )
    checks["turn_limit"] = f"passes: routes within max_turn_deg {v.max_turn_deg:g} exist"

    # Range: the shortest route meeting every other constraint.
    shortest = _found(g, by_length, turn=v.max_turn_deg, length=math.inf, deadline=deadline)
    length = float(shortest.routes[0].length_m)
    diagnostics["shortest_feasible_length_m"] = length
    checks["range"] = (
        f"blocks: shortest route meeting the other constraints {_km(length)} > "
        f"max_range_m {_km(v.max_range_m)}"
    )
    ellipse = (
        f"; the range ellipse removed {removed_by_ellipse} nodes that such a detour needs"
        if relaxed
        else ""
    )
    return InfeasibleMissionError(
        "range",
        "the shortest route that avoids the zones"
        + (
            ", respects the turn limit and meets the approach tolerance"
            if mission.approach_azimuth_deg is not None
            else " and respects the turn limit"
        )
        + f" "
        f"is {_km(length)}, more than vehicle.max_range_m {_km(v.max_range_m)} "
        f"(straight line {_km(d_if)}{ellipse})",
        field=CONSTRAINT_FIELDS["range"],
        diagnostics=diagnostics,
        graph=graph,
    )
