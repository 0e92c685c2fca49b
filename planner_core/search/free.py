"""The free-order search: k best routes over edge states of a graph without any node order.

Where the forward order (and out and back) has no route -- zones that force a route to turn
back more than once -- the planner searches the legs of every node pair in both directions
(``options.order: "free"``). Without an order the graph has cycles, so the single pass over
a DAG does not apply; this is a label-setting search (Dijkstra's, A* with an admissible
bound) over *edge states*, which needs non-negative edge costs: the planner gives it eq. 4
without the AOI term (values are not collected on a free-order route, see
:func:`~planner_core.planner.plan`) and with the heading term shifted by its weight (the
same constant on every route, so the ranking is eq. 4's).

A label is a route prefix ending on an edge: ``(cost, length, t0)``, ``t0`` the fillet
tangent at the edge's start. A prefix is extended over a transition ``e -> f`` at node v
when the turn is within ``max_turn_deg``, and with fillets when the tangent ``t`` of the
turn fits both legs (``t0 + t <= L_e``, ``t <= L_f``) and the arc clears the zones; its
length plus the geodesic distance to the end must stay within ``max_length_m``. Labels
leave the queue in order of cost plus a consistent lower bound on the cost to go; a label
is dropped when ``k`` labels already settled on its edge dominate it (cost, length and
``t0`` all at most its own): every completion of it completes those ``k`` too, no dearer
and no less feasible. So the first ``k`` labels settled on edges into the end are the
``k`` cheapest routes (walks; a walk through a node twice is kept, the alternatives policy
drops repeats of the same path). Exact within ``max_labels``; beyond it the routes found
are returned with ``exhaustive`` False.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from .._numba import jit as _jit
from ._arc import ARC_MAX_TURN_DEG
from ._fillet import FIT_REL, _clear, _tangent
from ._start import _source_tangents
from .problem import FilletTurns, RouteCandidate

__all__ = ["FREE_MAX_LABELS", "free_routes"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]

#: Labels the free-order search may create before it stops (not exhaustive then).
FREE_MAX_LABELS = 4_000_000


def _turn_py(a_in: float, a_out: float) -> float:
    """Absolute heading change (deg) from arrival azimuth ``a_in`` to departure ``a_out``."""
    d = (a_out - a_in) % 360.0
    return 360.0 - d if d > 180.0 else d


_turn = _jit(_turn_py, inline=True)


def _dominated_py(
    e: int, ln: float, t0: float, k: int, head: IntArray, nxt: IntArray, l_len: FloatArray,
    l_t0: FloatArray,
) -> bool:  # fmt: skip
    """Whether ``k`` labels settled on edge ``e`` have length <= ``ln`` and t0 <= ``t0``."""
    count = 0
    j = head[e]
    while j >= 0:
        if l_len[j] <= ln and l_t0[j] <= t0:
            count += 1
            if count >= k:
                return True
        j = nxt[j]
    return False


_dominated = _jit(_dominated_py, inline=True)


def _step_py(
    e: int, f: int, t0: float, length: FloatArray, dep: FloatArray, arr: FloatArray,
    dst: IntArray, max_turn: float, radius: float, clearance: FloatArray, dirc: FloatArray,
    seg_ptr: IntArray, seg: FloatArray, tol: float,
) -> float:  # fmt: skip
    """The tangent at the start of ``f`` after ``e`` (0 for point turns), or -1 when the
    transition breaks the turn limit, the fit of the tangents or the arc's clearance."""
    theta = _turn(arr[e], dep[f])
    if theta > max_turn + 1e-9:
        return -1.0
    if radius <= 0.0:
        return 0.0
    if theta > ARC_MAX_TURN_DEG:
        return -1.0
    t = _tangent(theta, radius)
    if t0 + t > length[e] * (1.0 + FIT_REL) or t > length[f] * (1.0 + FIT_REL):
        return -1.0
    v = dst[e]
    if t > clearance[v] and not _clear(v, arr[e], dep[f], t, radius, dirc, seg_ptr, seg, tol):
        return -1.0
    return float(t)


_step = _jit(_step_py, inline=True)


def _free_py(
    out_ptr: IntArray, dst: IntArray, cost: FloatArray, length: FloatArray, dep: FloatArray,
    arr: FloatArray, source: int, target: int, h_cost: FloatArray, h_len: FloatArray,
    max_turn: float, max_length: float, k: int, max_labels: int, radius: float,
    clearance: FloatArray, dirc: FloatArray, seg_ptr: IntArray, seg: FloatArray, tol: float,
    start_t: FloatArray,
) -> tuple[IntArray, IntArray, IntArray, int, bool]:  # fmt: skip
    """The search of the module docstring: ``(label edge, label predecessor, the labels
    settled into the target in order, labels created, exhaustive)``; ``start_t[b - s0]``
    is the tangent of the source's edge ``b`` (``inf``: not a first leg)."""
    n_edges = dst.shape[0]
    l_edge = np.empty(max_labels, dtype=np.int64)
    l_pred = np.empty(max_labels, dtype=np.int64)
    l_cost = np.empty(max_labels, dtype=np.float64)
    l_len = np.empty(max_labels, dtype=np.float64)
    l_t0 = np.empty(max_labels, dtype=np.float64)
    nxt = np.full(max_labels, -1, dtype=np.int64)
    head = np.full(n_edges, -1, dtype=np.int64)
    done = np.empty(k, dtype=np.int64)
    n_done = 0
    n = 0
    heap = [(0.0, 0)]
    heap.pop()
    s0 = out_ptr[source]
    for f in range(s0, out_ptr[source + 1]):
        t = start_t[f - s0]
        ok = math.isfinite(cost[f]) and t < math.inf and n < max_labels
        if ok and length[f] + h_len[dst[f]] <= max_length:
            l_edge[n], l_pred[n], l_cost[n], l_len[n], l_t0[n] = f, -1, cost[f], length[f], t
            heapq.heappush(heap, (cost[f] + h_cost[dst[f]], n))
            n += 1
    exhaustive = True
    while len(heap) > 0 and n_done < k:
        _, i = heapq.heappop(heap)
        e = l_edge[i]
        if _dominated(e, l_len[i], l_t0[i], k, head, nxt, l_len, l_t0):
            continue
        nxt[i] = head[e]
        head[e] = i
        v = dst[e]
        if v == target:
            done[n_done] = i
            n_done += 1
            continue
        for f in range(out_ptr[v], out_ptr[v + 1]):
            w = dst[f]
            ln = l_len[i] + length[f]
            if not math.isfinite(cost[f]) or ln + h_len[w] > max_length:
                continue
            t = _step(e, f, l_t0[i], length, dep, arr, dst, max_turn, radius, clearance,
                      dirc, seg_ptr, seg, tol)  # fmt: skip
            if t < 0.0 or _dominated(f, ln, t, k, head, nxt, l_len, l_t0):
                continue
            if n >= max_labels:
                exhaustive = False
                break
            c = l_cost[i] + cost[f]
            l_edge[n], l_pred[n], l_cost[n], l_len[n], l_t0[n] = f, i, c, ln, t
            heapq.heappush(heap, (c + h_cost[w], n))
            n += 1
        if not exhaustive:
            break
    return l_edge[:n], l_pred[:n], done[:n_done], n, exhaustive


_free = _jit(_free_py)


def free_routes(
    n_nodes: int,
    src: IntArray,
    dst: IntArray,
    cost: FloatArray,
    length_m: FloatArray,
    azimuth_departure_deg: FloatArray,
    azimuth_arrival_deg: FloatArray,
    *,
    to_go_m: FloatArray,
    max_turn_deg: float,
    max_length_m: float,
    k: int,
    turns: FilletTurns | None = None,
    source_course_deg: float | None = None,
    source_lead_m: float = 0.0,
    max_labels: int = FREE_MAX_LABELS,
) -> tuple[list[RouteCandidate], bool]:
    """The ``k`` cheapest routes from node 0 to node ``n_nodes - 1`` of a directed graph
    (edges sorted by ``(src, dst)``, any direction), and whether that is proven.

    Parameters
    ----------
    n_nodes : int
    src, dst : ndarray of int64, shape (E,)
        Sorted by ``(src, dst)``.
    cost : ndarray, shape (E,)
        Non-negative edge costs; ``+inf`` unusable.
    length_m, azimuth_departure_deg, azimuth_arrival_deg : ndarray, shape (E,)
        Geodesic legs (m; deg).
    to_go_m : ndarray, shape (N,)
        A lower bound of the length from each node to the end (m): the geodesic distance.
    max_turn_deg, max_length_m : float
        Turn limit at every intermediate node; range.
    k : int
    turns : FilletTurns, optional
        Fillet constraints (None: point turns).
    source_course_deg, source_lead_m : float or None, float
        A re-plan in flight: the course at the start and the room before it (m); the first
        leg is then a turn like any other (:mod:`._start`, the tests of the DAG searches).
    max_labels : int
        Label budget.

    Returns
    -------
    routes : list of RouteCandidate
        Cheapest first (ties in the order the search settles them).
    exhaustive : bool
        False when the label budget ran out first.

    Notes
    -----
    O(L log L) for L labels, L at most ``k`` per edge and (length, t0) trade-off; the A*
    bound is ``min(cost / length) x to_go_m`` (consistent by the triangle inequality).
    """
    if k < 1 or np.any(cost < 0.0):
        raise ValueError("k must be >= 1 and every cost >= 0")
    usable = np.isfinite(cost) & (length_m > 0.0)
    per_m = float(np.min(cost[usable] / length_m[usable])) if np.any(usable) else 0.0
    h_len = np.ascontiguousarray(to_go_m, dtype=np.float64)
    out_ptr = np.searchsorted(src, np.arange(n_nodes + 1)).astype(np.int64)
    t = turns if turns is not None else FilletTurns.without_obstacles(n_nodes, 0.0)
    s0, s1 = int(out_ptr[0]), int(out_ptr[1])
    start_t = np.zeros(s1 - s0)
    if source_course_deg is not None:
        fillet = (float(t.turn_radius_m), float(t.tolerance_m), t.clearance_m,
                  t.dir_clearance_m, t.seg_ptr, t.seg)  # fmt: skip
        edges = (np.isfinite(cost), length_m, azimuth_departure_deg)
        _source_tangents(
            s0, s1, 0, float(source_course_deg), float(max_turn_deg), float(source_lead_m),
            edges, fillet, start_t,
        )  # fmt: skip
    l_edge, l_pred, done, _, exhaustive = _free(
        out_ptr, dst, cost, length_m, azimuth_departure_deg, azimuth_arrival_deg,
        0, n_nodes - 1, per_m * h_len, h_len, float(max_turn_deg), float(max_length_m),
        int(k), int(max_labels), float(t.turn_radius_m), t.clearance_m, t.dir_clearance_m,
        t.seg_ptr, t.seg, float(t.tolerance_m), start_t,
    )  # fmt: skip
    return [_route(int(i), l_edge, l_pred, src, dst, cost, length_m) for i in done], exhaustive


def _route(
    i: int, l_edge: IntArray, l_pred: IntArray, src: IntArray, dst: IntArray,
    cost: FloatArray, length_m: FloatArray,
) -> RouteCandidate:  # fmt: skip
    """The route of settled label ``i`` (its predecessors, reversed). O(route edges)."""
    edges: list[int] = []
    while i >= 0:
        edges.append(int(l_edge[i]))
        i = int(l_pred[i])
    e = np.array(edges[::-1], dtype=np.int64)
    nodes = np.concatenate([[src[e[0]]], dst[e]]).astype(np.int64)
    return RouteCandidate(
        edges=e,
        nodes=nodes,
        cost=float(np.sum(cost[e])),
        length_m=float(np.sum(length_m[e])),
        certified=False,
    )


def warm_up() -> None:
    """Compile the kernel on a two-node graph (or load it from numba's cache)."""
    one = np.zeros(1)
    free_routes(
        2, np.zeros(1, np.int64), np.ones(1, np.int64), one, one + 1.0, one, one,
        to_go_m=np.zeros(2), max_turn_deg=90.0, max_length_m=10.0, k=1,
    )  # fmt: skip
