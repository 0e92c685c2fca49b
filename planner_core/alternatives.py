"""The alternative-route policy: the k best *distinct* routes of a mission.

The search ranks routes by cost; many of the best can fly the same corridor (they differ
by waypoints on straight legs). :func:`select_routes` walks the ranked stream of the search
(:func:`~planner_core.search.ranked_routes`) and keeps a route only when it differs enough
from the better ones kept (``options.max_share``, measured geometrically by
:func:`~planner_core.routes.shared_fraction` within a corridor of a tenth of a turn
radius). When near-identical variants flood the stream, alternatives are sought by
penalising the legs along the routes already chosen (the penalty method of
alternative-route planners).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import shapely
from numpy.typing import NDArray

from .cost import EdgeCosts
from .errors import Deadline
from .graph import Graph
from .mission import Mission
from .routes import SAME_PATH_TOLERANCE_M, shared_fraction
from .search import (
    DEFAULT_MAX_LABELS,
    FilletTurns,
    RouteCandidate,
    SearchProblem,
    SearchResult,
    k_best_routes,
    paper_routes,
    rank_key,
    ranked_routes,
)

__all__ = ["MAX_CANDIDATES", "SAME_PATH_SHARE", "select_routes"]

#: A route sharing more than this fraction of its length with a better one flies the same
#: path (it differs only by waypoints on straight legs): it is never reported twice.
SAME_PATH_SHARE = 0.999

#: Most ranked candidates examined for distinct routes before the penalty method.
MAX_CANDIDATES = 16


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


class _Searches:
    """The searches of one mission: best k on given edge costs, and the ranked stream."""

    def __init__(
        self,
        graph: Graph,
        costs: EdgeCosts,
        mission: Mission,
        *,
        turns: FilletTurns | None,
        deadline: Deadline | None,
    ) -> None:
        self.graph = graph
        self.costs = costs
        self.turns = turns
        self.problem = SearchProblem.from_graph(graph, costs, turns=turns)
        self.paper = mission.options.algorithm == "paper"
        self.turn = mission.vehicle.max_turn_deg
        self.range_m = mission.vehicle.max_range_m
        self.deadline = deadline

    def recosted(self, routes: tuple[RouteCandidate, ...]) -> list[RouteCandidate]:
        """``routes`` (found on other edge costs) with their true costs; O(route edges).

        Ranked with the quantum of the true costs' problem.
        """
        total = self.costs.total
        quantum = self.problem.quantum
        return [replace(c, cost=float(np.sum(total[c.edges])), quantum=quantum) for c in routes]

    def best(
        self, cost: NDArray[np.float64] | None, k: int, max_labels: int | None = None
    ) -> SearchResult:
        """The k best routes on edge costs ``cost`` (None: the true costs).

        ``max_labels`` None means ``k`` (no widening).
        """
        problem = (
            self.problem
            if cost is None
            else SearchProblem.from_graph(self.graph, cost, turns=self.turns)
        )
        if self.paper:
            return paper_routes(
                problem,
                max_turn_deg=self.turn,
                k=k,
                max_length_m=self.range_m,
                deadline=self.deadline,
            )
        return k_best_routes(
            problem=problem,
            max_turn_deg=self.turn,
            k=k,
            max_length_m=self.range_m,
            max_labels=k if max_labels is None else max_labels,
            deadline=self.deadline,
        )

    def more(self, n_first: int, stats: dict[str, float | int]) -> Iterator[RouteCandidate]:
        """The ranked candidates to continue after a first batch of ``n_first``.

        The exact stream starts at twice the first batch's labels and offers best-effort
        routes at each width before widening (``certify=False``: with the range limit
        binding a doubling rarely certifies more and costs two passes). It may repeat
        first-batch routes (the caller skips them).
        """
        problem = self.problem
        if self.paper:
            again = paper_routes(
                problem,
                max_turn_deg=self.turn,
                k=MAX_CANDIDATES,
                max_length_m=self.range_m,
                deadline=self.deadline,
            )
            stream: Iterator[RouteCandidate] = iter(again.routes)
        else:
            stream = ranked_routes(
                problem,
                max_turn_deg=self.turn,
                max_length_m=self.range_m,
                labels=min(2 * max(n_first, 1), MAX_CANDIDATES),
                max_labels=MAX_CANDIDATES,
                certify=False,
                deadline=self.deadline,
                stats=stats,
            )
        return stream


def _fallback(searches: _Searches, k: int) -> SearchResult:
    """When the best-effort labels all fail: widen, then the shortest feasible routes.

    Ranked by length the range pruning is exact, so a feasible route is never reported as
    missing; those routes are re-costed and ranked by :func:`rank_key` (not certified).
    """
    result = searches.best(None, k, DEFAULT_MAX_LABELS)
    if result.routes:
        return result
    usable = np.isfinite(searches.costs.total)
    by_length = np.where(usable, searches.graph.length_m, np.inf)
    shortest = searches.best(by_length, k, DEFAULT_MAX_LABELS)
    routes = sorted(searches.recosted(shortest.routes), key=rank_key)
    return replace(shortest, routes=tuple(routes), exhaustive=False)


def select_routes(
    graph: Graph,
    costs: EdgeCosts,
    mission: Mission,
    *,
    turns: FilletTurns | None = None,
    deadline: Deadline | None = None,
) -> tuple[list[RouteCandidate], SearchResult, bool]:
    """The k best distinct routes (k = ``options.routes``) of a mission.

    The first k candidates come from :func:`~planner_core.search.k_best_routes` (the exact
    search without widening) or the paper's algorithm; when they hold fewer than k distinct
    routes the ranked stream continues (:func:`~planner_core.search.ranked_routes`,
    doubling its labels) until k
    distinct routes are found, the candidates run out or :data:`MAX_CANDIDATES` were
    examined. If that still leaves fewer than k, the penalty method adds alternatives (true
    costs, not certified). The routes come sorted by :func:`~planner_core.search.rank_key`.

    Parameters
    ----------
    graph : Graph
    costs : EdgeCosts
    mission : Mission
        ``options.routes``, ``options.max_share``, ``options.algorithm`` and the vehicle's
        turn limit and range are used.
    turns : FilletTurns, optional
        Fillet constraints of every search (None: point turns).
    deadline : Deadline, optional
        Checked by every search (phase ``"search"``).

    Returns
    -------
    routes : list of RouteCandidate
        Best first; empty when no feasible route exists.
    search : SearchResult
        The candidates examined, with the stats of the last search (``pruned_by_length``...).
    exhaustive : bool
        True when the routes are provably the best distinct feasible ones.

    Notes
    -----
    Complexity: the searches (O(E K log E) per pass) plus O(c k) route overlap tests for c
    candidates examined.
    """
    o = mission.options
    k = o.routes
    tol = _same_corridor_m(mission)
    searches = _Searches(graph, costs, mission, turns=turns, deadline=deadline)
    result = searches.best(None, k)
    fallback = not result.routes and not result.exhaustive
    if fallback:
        result = _fallback(searches, k)
    chosen = _distinct(result.routes, graph, k=k, max_share=o.max_share, tolerance_m=tol)
    ran_out = len(result.routes) < k
    if len(chosen) < k and not ran_out and not fallback and len(result.routes) < MAX_CANDIDATES:
        result, chosen, ran_out = _continue(searches, result, chosen, mission)
    exhaustive = bool(result.exhaustive) and (len(chosen) == k or ran_out)
    if not chosen or len(chosen) == k or ran_out:
        return chosen, result, exhaustive
    chosen = _penalised(searches, chosen, k=k, max_share=o.max_share, tol=tol)
    chosen.sort(key=rank_key)
    return chosen, result, False


def _continue(
    searches: _Searches,
    first: SearchResult,
    chosen: list[RouteCandidate],
    mission: Mission,
) -> tuple[SearchResult, list[RouteCandidate], bool]:
    """Walk the ranked stream after the first batch: ``(candidates, chosen, ran_out)``.

    Stops at k distinct routes, at :data:`MAX_CANDIDATES` candidates, or when the stream
    ends (``ran_out``). The candidates are certified when every one of them is, including
    a first-batch route the wider stream certifies later. O(candidates) overlap tests.
    """
    o = mission.options
    tol = _same_corridor_m(mission)
    stats: dict[str, float | int] = dict(first.stats)
    graph = searches.graph
    examined = list(first.routes)
    uncertified = {tuple(c.edges.tolist()) for c in examined if not c.certified}
    seen = {tuple(c.edges.tolist()) for c in examined}
    ran_out = True
    for cand in searches.more(len(examined), stats):
        edges = tuple(cand.edges.tolist())
        if edges in seen:
            if cand.certified:
                uncertified.discard(edges)
            continue
        seen.add(edges)
        examined.append(cand)
        if not cand.certified:
            uncertified.add(edges)
        chosen = _distinct(
            [cand], graph, k=o.routes, max_share=o.max_share, tolerance_m=tol, kept=chosen
        )
        if len(chosen) == o.routes or len(examined) >= MAX_CANDIDATES:
            ran_out = False
            break
    result = SearchResult(
        routes=tuple(examined),
        exhaustive=not uncertified,
        labels_per_edge=int(stats.get("labels_per_edge", first.labels_per_edge)),
        stats=stats,
    )
    return result, chosen, ran_out


def _penalised(
    searches: _Searches,
    chosen: list[RouteCandidate],
    *,
    k: int,
    max_share: float,
    tol: float,
) -> list[RouteCandidate]:
    """Add alternatives found with the legs along the chosen routes penalised (O(k) searches)."""
    graph, total = searches.graph, searches.costs.total
    finite = total[np.isfinite(total)]
    penalty = float(np.ptp(finite)) + 1.0 if finite.size else 1.0
    for _ in range(2 * k):
        along = _corridor_edges(graph, chosen, tolerance_m=tol)
        penalised = np.where(along, total + penalty, total)
        # true costs of the alternatives, from the unpenalised edge costs
        alternatives = searches.recosted(searches.best(penalised, k).routes)
        before = len(chosen)
        chosen = _distinct(
            alternatives, graph, k=before + 1, max_share=max_share, tolerance_m=tol, kept=chosen
        )
        if len(chosen) == before or len(chosen) == k:
            break
    return chosen
