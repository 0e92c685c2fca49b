"""The paper's route planning algorithm (section VI), reproduced as written.

Forward computation: node labels ``(R, P)`` (cost from I, last edge) and edge labels
``(calR, calP)`` (cost from I through the edge, previous edge), the ``Treated`` flag and at
most N outer iterations over all n edges in index order. An edge ``j`` that does not start at
I is relaxed only when its start node has a predecessor edge ``P`` and the angle
``beta = angle b(P) b(j) e(j) = 180 - turn`` satisfies ``beta > 180 - alpha``.

Reverse computation: the same with the roles of ``b(j)``/``e(j)`` and of I/F swapped, which
labels every edge with the cost of the best path found from ``b(j)`` through ``j`` to F.

Multiple routes: the vector ``calR_I^j - E^j + calR_j^F`` over all edges, routes
``I2j + j2F``, sorted by that cost, duplicates removed, routes over ``L_max`` dropped, the
first ``k`` kept.

Implementation notes. The edges are sorted by ``(src, dst)``, so in the forward loop all
edges into a node come before the edges out of it: the inner loop is executed node by node
with numpy (same updates, same order, same tie behaviour as the edge-by-edge loop; at most one
edge per ``(src, dst)`` pair is required). In the reverse loop an edge reads the labels of its
end node, whose outgoing edges come *later* in the edge order, so each outer iteration reads
the labels of the previous iteration and is executed as one vectorized step over all edges
(again exactly the edge-by-edge semantics, including the strict ``<`` tie rule and the
running minimum within the edges of one start node).

Differences from exact
----------------------
:func:`planner_core.search.k_best_routes` is the exact search; this one is not optimal:

- **Node labels lose routes.** A node keeps only its best incoming edge ``P``; every
  continuation is checked against that edge's heading only. When the best way into a node
  arrives at a heading the next leg cannot turn from, the node's second-best arrival (which
  could turn) is never considered, so the optimum can be missed entirely, or a worse route
  returned (see the hand-made graph in ``tests/test_search_paper.py``). The exact search labels edge
  states instead.
- **Strict turn test.** ``beta > 180 - alpha`` is ``turn < alpha``: a turn of exactly
  ``alpha`` is rejected (the exact search accepts ``turn <= alpha``).
- **Multiple routes are not the k best.** Each edge contributes only the best route through
  it (as far as the labels know), so two routes that share their cheapest edge compete for
  one slot and the k-th best route overall may be absent; costs tied up to float rounding are
  kept apart, and ties are ordered by edge index, not by waypoint count or length.
- **Stale reverse costs.** Reverse labels are improved over several outer iterations; an
  edge's stored ``calR^F`` can be higher than the cost of the chain ``j2F`` later read from
  the labels. Routes are ranked by the paper's vector as written; the reported
  :attr:`~planner_core.search.RouteCandidate.cost` is the true sum of the route's edge costs.
- **Length** is only checked on the assembled routes (as in the paper), never during the
  search, and :attr:`~planner_core.search.SearchResult.exhaustive` is always False.

**Start course** (:attr:`~.problem.SearchProblem.source_course_deg`, a re-plan in flight):
the course is the "previous edge" of I: edges leaving I that fail the paper's turn test from
it are unusable. The paper's algorithm has no fillets, at I as anywhere.

Turn feasibility of ``I2j + j2F`` holds: the turn at ``b(j)`` was checked when ``calP_I^j``
was set and the turn at ``e(j)`` when ``calP_j^F`` was set; every other link was checked when
its own label was set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import Deadline
from ..geodesy import angle_difference_deg
from .problem import RouteCandidate, SearchProblem, SearchResult, check_options

__all__ = ["PaperLabels", "paper_labels", "paper_routes"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PaperLabels:
    """Labels after the paper's forward and reverse computations (edge indices 0-based).

    Attributes
    ----------
    node_cost, node_pred : ndarray, shape (N,)
        Forward node labels ``(R_I^i, P_I^i)``; ``-1`` stands for the paper's 0 (none).
    edge_cost, edge_pred : ndarray, shape (E,)
        Forward edge labels ``(calR_I^j, calP_I^j)``.
    rev_node_cost, rev_node_next : ndarray, shape (N,)
        Reverse node labels: cost from node i to F and the first edge of that path.
    rev_edge_cost, rev_edge_next : ndarray, shape (E,)
        Reverse edge labels ``(calR_j^F, calP_j^F)``: cost from ``b(j)`` through ``j`` to F
        and the edge after ``j``.
    forward_passes, reverse_passes : int
        Outer iterations run (the last one found nothing to treat, unless N were needed).
    """

    node_cost: FloatArray
    node_pred: IntArray
    edge_cost: FloatArray
    edge_pred: IntArray
    rev_node_cost: FloatArray
    rev_node_next: IntArray
    rev_edge_cost: FloatArray
    rev_edge_next: IntArray
    forward_passes: int
    reverse_passes: int


def _beta_ok(dep: FloatArray | float, arr: FloatArray | float, alpha: float) -> NDArray[np.bool_]:
    """The paper's test ``beta > 180 - alpha`` with ``beta = 180 - turn``."""
    beta = 180.0 - angle_difference_deg(dep, arr)
    res: NDArray[np.bool_] = beta > 180.0 - alpha
    return res


def _forward(
    p: SearchProblem, alpha: float, deadline: Deadline | None
) -> tuple[FloatArray, IntArray, FloatArray, IntArray, int]:
    """Forward computation; each outer iteration O(E) numpy work over N node groups."""
    n, n_edges = p.n_nodes, p.n_edges
    big_r = np.full(n, np.inf)
    big_p = np.full(n, -1, dtype=np.int64)
    cal_r = np.full(n_edges, np.inf)
    cal_p = np.full(n_edges, -1, dtype=np.int64)
    big_r[p.source] = 0.0
    passes = 0
    for _ in range(n):
        passes += 1
        treated = False
        for u in range(n):
            j0, j1 = int(p.out_ptr[u]), int(p.out_ptr[u + 1])
            if j0 == j1:
                continue
            if deadline is not None:
                deadline.check("search")
            w = p.dst[j0:j1]
            c = p.cost[j0:j1]
            if u == p.source:
                upd = c < big_r[w]
                if upd.any():
                    j = j0 + np.flatnonzero(upd)
                    big_r[w[upd]] = c[upd]
                    big_p[w[upd]] = j
                    cal_r[j] = c[upd]
                    treated = True
            elif big_p[u] >= 0:
                ok = _beta_ok(
                    p.azimuth_departure_deg[j0:j1], p.azimuth_arrival_deg[big_p[u]], alpha
                )
                cand = big_r[u] + c
                node = ok & (cand < big_r[w])
                edge = ok & ~node & (cand < cal_r[j0:j1])
                if node.any():
                    j = j0 + np.flatnonzero(node)
                    big_r[w[node]] = cand[node]
                    big_p[w[node]] = j
                    cal_r[j] = cand[node]
                    cal_p[j] = big_p[u]
                    treated = True
                if edge.any():
                    j = j0 + np.flatnonzero(edge)
                    cal_r[j] = cand[edge]
                    cal_p[j] = big_p[u]
                    treated = True
        if not treated:
            break
    return big_r, big_p, cal_r, cal_p, passes


def _reverse(
    p: SearchProblem, alpha: float, deadline: Deadline | None
) -> tuple[FloatArray, IntArray, FloatArray, IntArray, int]:
    """Reverse computation; each outer iteration is one O(E) vectorized step."""
    n, n_edges = p.n_nodes, p.n_edges
    rr = np.full(n, np.inf)
    rp = np.full(n, -1, dtype=np.int64)
    cal_r = np.full(n_edges, np.inf)
    cal_p = np.full(n_edges, -1, dtype=np.int64)
    rr[p.target] = 0.0
    passes = 0
    if n_edges == 0:
        return rr, rp, cal_r, cal_p, passes
    into_f = p.dst == p.target
    starts = p.out_ptr[p.src]  # first edge of each edge's start node
    groups = np.flatnonzero(np.diff(p.out_ptr) > 0)  # nodes with outgoing edges
    g_start = p.out_ptr[groups]
    a_edges = np.flatnonzero(into_f)
    a_start = starts[a_edges]
    pairs = np.empty(2 * a_edges.size, dtype=np.int64)
    pairs[0::2] = a_start
    pairs[1::2] = a_edges
    edge_ids = np.arange(n_edges, dtype=np.int64)
    for _ in range(n):
        passes += 1
        if deadline is not None:
            deadline.check("search")
        nxt = rp[p.dst]  # labels of e(j) as of the previous iteration
        has_b = ~into_f & (nxt >= 0)
        ok_b = has_b & _beta_ok(
            p.azimuth_departure_deg[np.where(has_b, nxt, 0)], p.azimuth_arrival_deg, alpha
        )
        cand_b = np.where(ok_b, rr[p.dst] + p.cost, np.inf)
        cand = np.where(into_f, p.cost, cand_b)
        # edges into F: updated iff E^j beats the running minimum of the start node's label
        if a_edges.size:
            before = np.minimum.reduceat(cand, pairs)[0::2]
            before = np.where(a_start < a_edges, before, np.inf)
            cond_a = p.cost[a_edges] < np.minimum(rr[p.src[a_edges]], before)
        else:
            cond_a = np.zeros(0, dtype=bool)
        edge_b = ok_b & (cand_b < cal_r)
        # node labels: running minimum over the start node's edges, first edge attaining it
        g_min = np.minimum.reduceat(cand, g_start)
        improved = g_min < rr[groups]
        treated = bool(cond_a.any() or edge_b.any())
        if improved.any():
            hit = cand == np.repeat(np.where(improved, g_min, np.nan), np.diff(p.out_ptr)[groups])
            hit_edges = edge_ids[hit]
            first_of_node = np.unique(p.src[hit_edges], return_index=True)
            rr[first_of_node[0]] = cand[hit_edges[first_of_node[1]]]
            rp[first_of_node[0]] = hit_edges[first_of_node[1]]
        cal_r[a_edges[cond_a]] = p.cost[a_edges[cond_a]]
        cal_r[edge_b] = cand_b[edge_b]
        cal_p[edge_b] = nxt[edge_b]
        if not treated:
            break
    return rr, rp, cal_r, cal_p, passes


def _check_paper(problem: SearchProblem, *, max_turn_deg: float, k: int) -> None:
    """Raise ``ValueError`` on bad options or parallel edges (the paper labels by pair)."""
    check_options(max_turn_deg=max_turn_deg, k=k)
    if problem.n_edges > 1:
        same = (np.diff(problem.src) == 0) & (np.diff(problem.dst) == 0)
        if same.any():
            raise ValueError("the paper's algorithm needs at most one edge per (src, dst) pair")


def _with_course(problem: SearchProblem, alpha: float) -> SearchProblem:
    """The problem with the source's edges outside the paper's turn test from the source
    course made unusable (``+inf`` cost); the problem itself without a course. O(E)."""
    course = problem.source_course_deg
    if course is None:
        return problem
    s0, s1 = int(problem.out_ptr[problem.source]), int(problem.out_ptr[problem.source + 1])
    cost = problem.cost.copy()
    bad = ~_beta_ok(problem.azimuth_departure_deg[s0:s1], course, alpha)
    cost[s0:s1][bad] = np.inf
    return replace(problem, cost=cost)


def paper_labels(
    problem: SearchProblem, *, max_turn_deg: float, deadline: Deadline | None = None
) -> PaperLabels:
    """Run the paper's forward and reverse computations and return all labels.

    Parameters are those of :func:`paper_routes`. Complexity: O(passes x E) with numpy; the
    forward computation needs 2 outer iterations on a DAG sorted this way, the reverse one
    about (edges on the longest labelled path) + 1.
    """
    _check_paper(problem, max_turn_deg=max_turn_deg, k=1)
    alpha = float(max_turn_deg)
    return _labels(_with_course(problem, alpha), alpha, deadline)


def _labels(p: SearchProblem, alpha: float, deadline: Deadline | None) -> PaperLabels:
    fr, fp, fcr, fcp, f_passes = _forward(p, alpha, deadline)
    rr, rp, rcr, rcp, r_passes = _reverse(p, alpha, deadline)
    return PaperLabels(
        node_cost=fr,
        node_pred=fp,
        edge_cost=fcr,
        edge_pred=fcp,
        rev_node_cost=rr,
        rev_node_next=rp,
        rev_edge_cost=rcr,
        rev_edge_next=rcp,
        forward_passes=f_passes,
        reverse_passes=r_passes,
    )


def _route_through(p: SearchProblem, lab: PaperLabels, j: int) -> IntArray:
    """Edges of ``I2j`` followed by ``j2F`` without ``j`` repeated; O(route edges)."""
    back: list[int] = []
    e = j
    while e >= 0:
        back.append(e)
        e = int(lab.edge_pred[e])
    ahead: list[int] = []
    e = int(lab.rev_edge_next[j])
    while e >= 0:
        ahead.append(e)
        e = int(lab.rev_edge_next[e])
    return np.array(back[::-1] + ahead, dtype=np.int64)


def paper_routes(
    problem: SearchProblem,
    *,
    max_turn_deg: float,
    k: int,
    max_length_m: float = math.inf,
    deadline: Deadline | None = None,
) -> SearchResult:
    """The paper's k routes: forward, reverse and multiple-route computation (section VI).

    Parameters
    ----------
    problem : SearchProblem
        The DAG (at most one edge per ``(src, dst)`` pair; ``cost`` ``+inf`` marks unusable
        edges); its source and target are I and F.
    max_turn_deg : float
        alpha (deg); a continuation needs ``beta = 180 - turn > 180 - alpha``.
    k : int
        Number of routes wanted.
    max_length_m : float, optional
        L_max (m); assembled routes longer than this are deleted.
    deadline : Deadline, optional
        Checked per node of each forward iteration and per reverse iteration.

    Returns
    -------
    SearchResult
        Routes in the order of the paper's cost vector; ``exhaustive`` is False,
        ``labels_per_edge`` is 1. ``stats`` holds ``forward_passes``, ``reverse_passes``,
        ``forward_cost`` (``R_I^F``), ``candidates``, ``duplicates``, ``rejected_length``.

    Notes
    -----
    Complexity O(passes x E) numpy work plus O(E log E) for the sort and O(route edges)
    Python work per candidate examined. See the module docstring, "Differences from exact".
    """
    _check_paper(problem, max_turn_deg=max_turn_deg, k=k)
    p = _with_course(problem, float(max_turn_deg))
    lab = _labels(p, float(max_turn_deg), deadline)
    with np.errstate(invalid="ignore"):
        vector = lab.edge_cost - p.cost + lab.rev_edge_cost
    finite = np.flatnonzero(np.isfinite(vector))
    order = finite[np.argsort(vector[finite], kind="stable")]
    seen: set[tuple[int, ...]] = set()
    routes: list[RouteCandidate] = []
    duplicates = 0
    rejected_length = 0
    for j in order.tolist():
        if len(routes) == k:
            break
        edges = _route_through(p, lab, j)
        key = tuple(edges.tolist())
        if key in seen:
            duplicates += 1
            continue
        seen.add(key)
        route = p.route(edges, certified=False)
        if route.length_m > max_length_m:
            rejected_length += 1
            continue
        routes.append(route)
    stats: dict[str, float | int] = {
        "forward_passes": lab.forward_passes,
        "reverse_passes": lab.reverse_passes,
        "forward_cost": float(lab.node_cost[p.target]),
        "candidates": int(finite.size),
        "duplicates": duplicates,
        "rejected_length": rejected_length,
    }
    return SearchResult(routes=tuple(routes), exhaustive=False, labels_per_edge=1, stats=stats)
