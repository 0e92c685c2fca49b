"""Compiled kernel of the range-constrained exact search: labels with cost *and* length.

When ``max_length_m`` binds, the ``K`` cheapest labels of an edge may all be too long to
finish while a dearer, shorter one would: keeping ``K`` labels by cost is then best effort.
This pass keeps, per edge, every label that fewer than ``K`` others dominate (cheaper or
equal in key, no longer, and in fillet mode no larger effective start tangent), so the
``K`` best routes within the range are exact. Labels are pruned when they cannot finish
within the range (length plus the turn-free remaining length ``lb_m`` of their end node) or
cannot beat a known ``K``-th best feasible route (key plus the least key sum ``lbk`` to the
target above the bound ``ub``).

Side resources generalise it (:func:`~.exact.best_constrained_route`): rows of per-edge
values whose route sums must end at most 0 (a route's share of a better route's corridor
over the allowed fraction; a required waypoint's ``1 - visits``). Labels carry the sums and
dominate on them too; they are pruned when a sum plus its least remaining sum is above 0,
and by turn-aware key bounds, with the range relaxed by Lagrangian multipliers
(:func:`key_bounds`).

All labels of an edge are made while its tail node is processed (nodes in topological
order), so each edge's labels are one contiguous run of a pool. Per node every incoming
edge that holds labels is checked against every outgoing one (the turn window and, in
fillet mode, the fit and the arc clearance as in :mod:`._fillet`), then each outgoing
edge's candidates are sorted and filtered by ``K``-dominance: O(E + sum over nodes of
labelled in x out x labels) time (the bounds leave most edges without labels: on the
paper scenario re-planned in flight 959 of 28,904, so 27 ms became 6). The pass stops
(returns -1) when the pool is full; the caller then falls back to best effort.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._numba import jit as _jit
from ._fillet import FIT_REL, _clear, _fit_deg, _tangent, remaining_key_bound
from ._kernels import BIG, _turn, remaining_length_bound
from .problem import DIR_BINS

if TYPE_CHECKING:
    from .problem import SearchProblem

__all__ = ["KeyBounds", "constrained_routes", "key_bounds", "side_key_bounds"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: A route's side-resource sums count as at most 0 up to this (m): floating-point sums of
#: edge values, never a margin a constraint relies on.
SIDE_TOL = 1e-6

#: Relative slack of the turn-aware key bound against ``ub`` (float sums of integer keys).
KEY_TOL = 1e-12

#: Most label-dominance tests of one pass by default: no limit (the label capacity bounds
#: the range pass); side-constrained passes are given a budget by their caller.
WORK_LIMIT = 2**62


def _dominated_py(kept: FloatArray, n_kept: int, cf: FloatArray, c: int, k: int) -> bool:
    """Whether ``k`` of the kept labels (all ranking before) are no longer, no larger in
    effective tangent and no larger in any side resource than candidate ``c``.

    ``kept`` rows: length, effective tangent, side resources; ``cf`` rows: length,
    effective tangent, tangent, side resources. O(n_kept x resources).
    """
    count = 0
    n_side = kept.shape[0] - 2
    for i in range(n_kept):
        if kept[0, i] > cf[0, c] or kept[1, i] > cf[1, c]:
            continue
        worse = False
        for j in range(n_side):
            if kept[2 + j, i] > cf[3 + j, c]:
                worse = True
                break
        if not worse:
            count += 1
            if count >= k:
                return True
    return False


_dominated = _jit(_dominated_py, inline=True)


def _sort_candidates_py(c_key: IntArray, c_len: FloatArray, n: int, order: IntArray) -> None:
    """``order[:n]`` = candidate indices by (key, length); insertion sort (small n) or two
    stable merge sorts. O(n log n)."""
    if n > 32:
        by_len = np.argsort(c_len[:n], kind="mergesort")
        by_key = np.argsort(c_key[:n][by_len], kind="mergesort")
        for i in range(n):
            order[i] = by_len[by_key[i]]
        return
    for i in range(n):
        order[i] = i
    for i in range(1, n):
        x = order[i]
        j = i - 1
        while j >= 0 and (
            c_key[order[j]] > c_key[x]
            or (c_key[order[j]] == c_key[x] and c_len[order[j]] > c_len[x])
        ):
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = x


_sort_candidates = _jit(_sort_candidates_py, inline=True)


def _side_prunes_py(
    p_h: FloatArray, i: int, side: tuple[Any, ...], b: int, nk: int, ub: int, left_m: float
) -> bool:
    """Whether label ``i`` (-1: none) extended by edge ``b`` (key ``nk``) cannot end
    feasible and within ``ub``.

    Infeasible: a side sum plus its least remaining sum above :data:`SIDE_TOL`. Beyond
    ``ub``: for a row of :class:`KeyBounds`, ``nk`` plus its bound of the continuations
    after ``b`` with ``left_m`` of range left and the label's side sums above ``ub``.
    O(resources + bound rows).
    """
    h, lb_h, dst, lag, lam, mu = side[0], side[1], side[2], side[3], side[5], side[6]
    w = dst[b]
    total = -h.shape[0] * SIDE_TOL  # the side sums, less what they may exceed 0 by
    for j in range(h.shape[0]):
        sj = (p_h[j, i] if i >= 0 else 0.0) + h[j, b]
        if sj + lb_h[j, w] > SIDE_TOL:
            return True
        total += sj
    tol = KEY_TOL * (abs(ub) + 1.0)
    for m in range(lag.shape[0]):  # lag[m, b]: see KeyBounds
        bound = nk + lag[m, b] + mu[m] * total
        if lam[m] > 0.0:  # (0 x an infinite range left would be nan: no pruning at all)
            bound -= lam[m] * max(left_m, 0.0)
        if bound > ub + tol:
            return True
    return False


_side_prunes = _jit(_side_prunes_py, inline=True)


def _source_labels_py(
    source: int,
    target: int,
    max_length: float,
    ub: int,
    lb_len: FloatArray,
    lbk: IntArray,
    g: tuple[Any, ...],
    side: tuple[Any, ...],
    pool: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray],
    e_start: IntArray,
    e_count: IntArray,
    t0: FloatArray,
) -> int:
    """The source's outgoing edges' labels (one each, if it can finish); the count.

    ``t0``: per source edge its tangent (m) from the source course, ``inf`` for an edge
    that cannot be the first leg (:meth:`~.problem.SearchProblem.source_tangents`)."""
    (_, dst, ekey, usable, length, _, _, out_ptr, _, _) = g
    p_key, p_len, p_s, p_pred, p_edge, p_h = pool
    cap = p_key.size
    used = 0
    s0 = out_ptr[source]
    for b in range(s0, out_ptr[source + 1]):
        e_start[b] = used
        e_count[b] = 0
        ok = usable[b] and t0[b - s0] < np.inf and dst[b] <= target and used < cap
        ok = ok and length[b] + lb_len[dst[b]] <= max_length and ekey[b] + lbk[dst[b]] <= ub
        if ok and not _side_prunes(p_h, -1, side, b, ekey[b], ub, max_length - length[b]):
            p_key[used] = ekey[b]
            p_len[used] = length[b]
            p_s[used] = t0[b - s0]
            p_pred[used] = -1
            p_edge[used] = b
            p_h[:, used] = side[0][:, b]
            used += 1
            e_count[b] = 1
    return used


_source_labels = _jit(_source_labels_py)


def _grown_py(ci: IntArray, cf: FloatArray) -> tuple[IntArray, FloatArray]:
    """The candidate buffers ``ci`` (key, pred) and ``cf`` (length, effective tangent,
    tangent, side resources) with twice the room, their contents kept."""
    n = ci.shape[1]
    ci2 = np.empty((2, 2 * n), dtype=np.int64)
    cf2 = np.empty((cf.shape[0], 2 * n), dtype=np.float64)
    ci2[:, :n] = ci
    cf2[:, :n] = cf
    return ci2, cf2


_grown = _jit(_grown_py)


def _keep_py(
    b: int,
    n_c: int,
    k: int,
    used: int,
    ci: IntArray,
    cf: FloatArray,
    pool: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray],
    work: IntArray,
) -> tuple[int, int]:
    """Append to the pool, as edge ``b``'s labels, the ``n_c`` candidates that fewer than
    ``k`` others dominate (the ``work[2]`` cheapest of them at most): ``(labels used,
    labels kept)``, ``(-1, 0)`` when the pool is full or the dominance tests counted in
    ``work[0]`` pass ``work[1]``. O(n_c log n_c + n_c kept)."""
    p_key, p_len, p_s, p_pred, p_edge, p_h = pool
    n_side = p_h.shape[0]
    order = np.empty(n_c, dtype=np.int64)
    kept = np.empty((2 + n_side, n_c), dtype=np.float64)  # length, eff. tangent, sides
    _sort_candidates(ci[0], cf[0], n_c, order)
    n_kept = 0
    for r in range(n_c):
        if n_kept >= work[2]:
            break
        c = order[r]
        work[0] += n_kept
        if work[0] > work[1]:
            return -1, 0
        if _dominated(kept, n_kept, cf, c, k):
            continue
        if used >= p_key.size:
            return -1, 0
        kept[0, n_kept] = cf[0, c]
        kept[1, n_kept] = cf[1, c]
        for j in range(n_side):
            kept[2 + j, n_kept] = cf[3 + j, c]
            p_h[j, used] = cf[3 + j, c]
        n_kept += 1
        p_key[used] = ci[0, c]
        p_len[used] = cf[0, c]
        p_s[used] = cf[2, c]
        p_pred[used] = ci[1, c]
        p_edge[used] = b
        used += 1
    return used, n_kept


_keep = _jit(_keep_py, inline=True)


def _labelled_in_py(
    v: int, in_order: IntArray, in_ptr: IntArray, e_count: IntArray, live: IntArray
) -> int:
    """Write the incoming edges of ``v`` that hold labels to ``live``; their count. Most
    edges hold none (the bounds prune them), so the pairs of the rest are never tested:
    O(in-degree)."""
    n = 0
    for q in range(in_ptr[v], in_ptr[v + 1]):
        a = in_order[q]
        if e_count[a] > 0:
            live[n] = a
            n += 1
    return n


_labelled_in = _jit(_labelled_in_py, inline=True)


def _constrained_py(
    v_begin: int,
    v_end: int,
    used: int,
    k: int,
    target: int,
    max_length: float,
    ub: int,
    lb_len: FloatArray,
    lbk: IntArray,
    g: tuple[Any, ...],
    side: tuple[Any, ...],
    f: tuple[Any, ...],
    pool: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray],
    e_start: IntArray,
    e_count: IntArray,
) -> int:
    """The labels of the edges leaving nodes ``v_begin .. v_end - 1``, appended to the
    pool after its first ``used``; returns the labels used, -1 when the pool is full.

    ``g = (src, dst, ekey, usable, length, dep, arr, out_ptr, in_order, in_ptr)``;
    ``side = (h, lb_h, dst, lag, work, lam, mu)``: side resources (J, E) whose route sums
    must end <= 0, their least remaining sums (J, N), the :class:`KeyBounds` rows and the
    work counters of :func:`_keep`;
    ``f = (radius, alpha, t_alpha, clear, dirc, seg_ptr, seg, tol, fillet)``;
    ``pool = (key, length, tangent, pred, edge, side sums)`` with capacity ``key.size``.
    """
    (_, dst, ekey, usable, length, dep, arr, out_ptr, in_order, in_ptr) = g
    (radius, alpha, t_alpha, clear, dirc, seg_ptr, seg, tol, fillet) = f
    p_key, p_len, p_s, p_h = pool[0], pool[1], pool[2], pool[5]
    h = side[0]
    ci = np.empty((2, 1024), dtype=np.int64)
    cf = np.empty((3 + h.shape[0], 1024), dtype=np.float64)
    live = np.empty(in_order.size, dtype=np.int64)
    for v in range(v_begin, v_end):
        n_live = _labelled_in(v, in_order, in_ptr, e_count, live)
        for b in range(out_ptr[v], out_ptr[v + 1]):
            e_start[b] = used
            e_count[b] = 0
            if n_live == 0 or not usable[b] or dst[b] > target:
                continue
            w = dst[b]
            lnb = length[b]
            alpha_b = min(alpha, _fit_deg(lnb, radius)) if fillet else alpha
            floor = max(0.0, lnb - t_alpha) if w != target else np.inf  # s is free into F
            n_c = 0
            for q in range(n_live):
                a = live[q]
                theta = _turn(dep[b], arr[a])
                if theta > alpha_b:
                    continue
                t = _tangent(theta, radius) if fillet else 0.0
                if t > clear[v] and not _clear(
                    v, arr[a], dep[b], t, radius, dirc, seg_ptr, seg, tol
                ):
                    continue
                room = length[a] * (1.0 + FIT_REL) - t
                for i in range(e_start[a], e_start[a] + e_count[a]):
                    nk = p_key[i] + ekey[b]
                    nl = p_len[i] + lnb
                    if p_s[i] > room or nl + lb_len[w] > max_length or nk + lbk[w] > ub:
                        continue
                    if _side_prunes(p_h, i, side, b, nk, ub, max_length - nl):
                        continue
                    if n_c == ci.shape[1]:
                        ci, cf = _grown(ci, cf)
                    ci[0, n_c] = nk
                    ci[1, n_c] = i
                    cf[0, n_c] = nl
                    cf[1, n_c] = max(t, floor) if fillet else 0.0
                    cf[2, n_c] = t
                    for j in range(h.shape[0]):
                        cf[3 + j, n_c] = p_h[j, i] + h[j, b]
                    n_c += 1
            if n_c:
                used, e_count[b] = _keep(b, n_c, k, used, ci, cf, pool, side[4])
                if used < 0:
                    return -1
    return used


_constrained = _jit(_constrained_py)


def _fillet_args(p: SearchProblem, alpha: float) -> tuple[Any, ...]:
    """``(radius, alpha, t_alpha, clear, dirc, seg_ptr, seg, tol, fillet)`` of the kernel:
    the fillet constraints of ``p.turns``, or neutral ones in point mode."""
    turns, n = p.turns, p.n_nodes
    radius = 0.0 if turns is None else float(turns.turn_radius_m)
    return (
        radius,
        alpha,
        float(radius * np.tan(np.radians(min(alpha, 180.0)) * 0.5)),
        np.full(n, np.inf) if turns is None else turns.clearance_m,
        np.full((n, DIR_BINS), np.inf) if turns is None else turns.dir_clearance_m,
        np.zeros(n + 1, dtype=np.int64) if turns is None else turns.seg_ptr,
        np.zeros((0, 4)) if turns is None else turns.seg,
        1e-3 if turns is None else float(turns.tolerance_m),
        turns is not None,
    )


def constrained_routes(
    problem: SearchProblem,
    *,
    alpha: float,
    k: int,
    max_length_m: float,
    ub: int,
    lb_len: FloatArray,
    lbk: IntArray,
    capacity: int,
    chunks: list[tuple[int, int]],
    check: Callable[[], None] | None = None,
    side: FloatArray | None = None,
    work_limit: int | None = None,
    bounds: KeyBounds | None = None,
    stats: dict[str, float | int] | None = None,
    labels_per_edge: int | None = None,
) -> list[IntArray] | None:
    """The ``k`` best routes within ``max_length_m`` (edge sequences, best first), exact;
    None when more than ``capacity`` labels would be needed.

    ``ub``: the key of a known ``k``-th best feasible route (``BIG``: none known);
    ``lb_len``, ``lbk``: turn-free lower bounds of the remaining length and key sum;
    ``chunks``: node ranges processed between calls of ``check`` (the deadline);
    ``side``: optional side resources, shape (J, E): only routes whose sum of every row
    is at most 0 (:data:`SIDE_TOL`) count; labels carry the sums and dominate on them too,
    and are pruned with their least remaining sums (turn-free, a reverse pass per row) and
    with the key bounds ``bounds`` (:func:`key_bounds`, computed when None). Also None
    after ``work_limit`` (default :data:`WORK_LIMIT`) dominance tests; ``stats["work"]``
    (when given) receives the tests made. ``labels_per_edge``: keep at most that many
    labels an edge (the cheapest undominated ones), a heuristic: the routes are feasible
    but not proven the best.
    """
    p = problem
    f = _fillet_args(p, float(alpha))
    g = (
        p.src, p.dst, p.ekey, p.usable, p.length_m, p.azimuth_departure_deg,
        p.azimuth_arrival_deg, p.out_ptr, p.in_order, p.in_ptr,
    )  # fmt: skip
    h = np.zeros((0, p.n_edges)) if side is None else np.ascontiguousarray(side, np.float64)
    # dominance tests made, their limit, labels kept an edge
    limits = [WORK_LIMIT if x is None else x for x in (work_limit, labels_per_edge)]
    work = np.array([0, *limits], dtype=np.int64)
    if h.shape[0] == 0:  # the range pass: the turn-free bound only
        kb = KeyBounds(np.zeros((0, p.n_edges)), np.zeros(0), np.zeros(0))
    else:
        kb = key_bounds(p, float(alpha), float(max_length_m)) if bounds is None else bounds
    sides = (h, _side_bounds(p, h), p.dst, kb.lag, work, kb.lam, kb.mu)
    pool = (
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.float64),
        np.empty(capacity, dtype=np.float64),
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.int64),
        np.empty((h.shape[0], capacity), dtype=np.float64),
    )
    e_start = np.zeros(p.n_edges, dtype=np.int64)
    e_count = np.zeros(p.n_edges, dtype=np.int64)
    args = (float(max_length_m), int(ub), lb_len, lbk, g, sides)
    t0 = p.source_tangents(float(alpha))
    used = _source_labels(int(p.source), int(p.target), *args, pool, e_start, e_count, t0)
    for v0, v1 in chunks:
        if check is not None:
            check()
        used = _constrained(v0, v1, used, int(k), int(p.target), *args, f, pool, e_start, e_count)
        if stats is not None:
            stats["work"] = int(work[0])
        if used < 0:
            return None
    return _best_at_target(p, pool, e_start, e_count, k)


def _turn_to_go_py(
    source: int,
    target: int,
    dst: IntArray,
    usable: BoolArray,
    w: FloatArray,
    dep: FloatArray,
    arr: FloatArray,
    out_ptr: IntArray,
    alpha: float,
    togo: FloatArray,
) -> None:
    """``togo[m, b]``: least sum of row ``m`` of ``w`` (shape (M, E)) over the
    turn-feasible paths from edge ``b`` (its own ``w`` included) to the target, point turns
    (a relaxation of fillet mode); inf where none. Nodes in reverse order, every row in
    the same pass; O(M x sum over nodes of in x out)."""
    n_rows = w.shape[0]
    best = np.empty(n_rows)
    for v in range(target - 1, source - 1, -1):
        for b in range(out_ptr[v], out_ptr[v + 1]):
            x = dst[b]
            if not usable[b] or x > target:
                continue
            if x == target:
                togo[:, b] = w[:, b]
                continue
            best[:] = np.inf
            for c in range(out_ptr[x], out_ptr[x + 1]):
                better = False  # the turn test only where some row would improve
                for m in range(n_rows):
                    if togo[m, c] < best[m]:
                        better = True
                        break
                if better and _turn(dep[c], arr[b]) <= alpha:
                    for m in range(n_rows):
                        best[m] = min(best[m], togo[m, c])
            for m in range(n_rows):
                togo[m, b] = w[m, b] + best[m]


_turn_to_go = _jit(_turn_to_go_py)


@dataclass(frozen=True)
class KeyBounds:
    """Lower bounds of the key of every continuation of a label, for the side passes.

    Row ``m`` holds, per edge ``b``, the least ``key + lam[m] length + mu[m] side`` over
    the turn-feasible paths from ``b``'s head to the target (``side``: the sum of the side
    rows; point turns, a relaxation of fillet mode; ``b`` itself excluded). A label of key
    ``nk``, length ``nl`` and side sums ``s`` on ``b``, with ``left_m = max_length_m - nl``
    of range left, ends feasible only with a key of at least ``nk + lag[m, b] - lam[m]
    left_m + mu[m] sum(s)`` (the Lagrangian relaxation of the range and of the side
    constraints; row 0, all multipliers 0, is the turn-aware key bound). Where the range
    binds, the rows with ``lam`` > 0 prune the labels that spent range the best routes
    need (on the paper scenario's third distinct route: 186,000 labels, 710 ms -> 47,000,
    61 ms); those with ``mu`` > 0 the labels that flew a better route's corridor.
    """

    lag: FloatArray  # shape (M, E)
    lam: FloatArray  # shape (M,), key units per metre of length
    mu: FloatArray  # shape (M,), key units per unit of side sum


#: Multipliers of the range tried: ``scale * 2**i`` for ``|i| <= LAMBDA_SPAN`` ...
LAMBDA_SPAN = 4
#: ... of which the rows of this many (the best bounds at the source) are kept.
LAMBDA_ROWS = 3


def key_bounds(p: SearchProblem, alpha: float, max_length_m: float) -> KeyBounds:
    """The :class:`KeyBounds` of a problem: row 0 without the range, then (finite range)
    the :data:`LAMBDA_ROWS` multipliers of the grid ``scale * 2**i``, ``|i| <=``
    :data:`LAMBDA_SPAN` (``scale``: the least key to the target, turns ignored, over
    ``max_length_m``), whose Lagrangian bound at the source (``min over routes of key +
    lam length, less lam max_length_m``) is best. One reverse pass over the transitions
    for all rows, once per problem and range (the caller keeps it for all its passes):
    O(grid x sum over nodes of in x out)."""
    w0 = p.ekey.astype(np.float64)
    lams = np.zeros(1)
    if np.isfinite(max_length_m) and max_length_m > 0.0:
        lams = np.concatenate([lams, _grid(p, max_length_m)])
    w = w0[None] + lams[:, None] * p.length_m[None]
    rows = _continuation(p, alpha, w)
    if lams.size == 1:
        return KeyBounds(rows, lams, np.zeros(1))
    keep = np.r_[0, 1 + _best_duals(p, w[1:], rows[1:], lams[1:] * max_length_m)]
    return KeyBounds(rows[keep], lams[keep], np.zeros(keep.size))


def side_key_bounds(
    p: SearchProblem, alpha: float, max_length_m: float, side: FloatArray, base: KeyBounds
) -> KeyBounds:
    """``base`` (:func:`key_bounds`) and :data:`LAMBDA_ROWS` rows with side multipliers
    ``mu``: the grid ``scale * 2**i``, ``|i| <=`` :data:`LAMBDA_SPAN`, with the range
    multiplier of ``base``'s best row, the best bounds at the source kept. For the series
    of searches under the same side rows ``side`` (J, E). One reverse pass."""
    if side.shape[0] == 0:
        return base
    lam = float(base.lam[1]) if base.lam.size > 1 else 0.0
    reach = max_length_m if np.isfinite(max_length_m) else float(np.sum(p.length_m))
    mus = _grid(p, reach)
    w0 = p.ekey.astype(np.float64) + lam * p.length_m
    w = w0[None] + mus[:, None] * np.sum(side, axis=0)[None]
    rows = _continuation(p, alpha, w)
    left = lam * max_length_m if lam > 0.0 else 0.0
    keep = _best_duals(p, w, rows, np.full(mus.size, left))
    return KeyBounds(
        np.vstack([base.lag, rows[keep]]),
        np.concatenate([base.lam, np.full(keep.size, lam)]),
        np.concatenate([base.mu, mus[keep]]),
    )


def _grid(p: SearchProblem, reach_m: float) -> FloatArray:
    """The multipliers ``scale * 2**i``, ``|i| <=`` :data:`LAMBDA_SPAN` (key units per
    metre): ``scale`` is the least key to the target (turns ignored; at least one cost
    quantum) over ``reach_m``."""
    least = float(remaining_key_bound(p)[p.source])
    scale = max(abs(least) if least < BIG else 0.0, float(1 << p.shift)) / max(reach_m, 1.0)
    out: FloatArray = scale * 2.0 ** np.arange(-LAMBDA_SPAN, LAMBDA_SPAN + 1, dtype=np.float64)
    return out


def _best_duals(p: SearchProblem, w: FloatArray, rows: FloatArray, less: FloatArray) -> IntArray:
    """Indices of the :data:`LAMBDA_ROWS` rows whose bound at the source (least route sum
    of the row, less ``less``) is highest."""
    o0, o1 = p.out_ptr[p.source], p.out_ptr[p.source + 1]
    dual = np.min(w[:, o0:o1] + rows[:, o0:o1], axis=1, initial=np.inf) - less
    out: IntArray = np.argsort(-dual, kind="stable")[:LAMBDA_ROWS]
    return out


def _continuation(p: SearchProblem, alpha: float, w: FloatArray) -> FloatArray:
    """Per row of ``w`` (M, E) and edge the least sum of the row over the turn-feasible
    continuations after the edge (:func:`_turn_to_go` less the edge's own value)."""
    togo = np.full(w.shape, np.inf)
    _turn_to_go(
        int(p.source), int(p.target), p.dst, p.usable, np.ascontiguousarray(w),
        p.azimuth_departure_deg, p.azimuth_arrival_deg, p.out_ptr, float(alpha), togo,
    )  # fmt: skip
    out: FloatArray = togo - w
    return out


def _side_bounds(p: SearchProblem, h: FloatArray) -> FloatArray:
    """Least remaining sum of every side-resource row from each node to the target
    (turn-free; ``inf`` where the target is out of reach), shape (J, N). O(J E)."""
    out = np.empty((h.shape[0], p.n_nodes))
    for j in range(h.shape[0]):
        out[j] = remaining_length_bound(
            p.n_nodes, p.source, p.target, p.dst, p.usable, np.ascontiguousarray(h[j]), p.out_ptr
        )
    return out


def _best_at_target(
    p: SearchProblem,
    pool: tuple[IntArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray],
    e_start: IntArray,
    e_count: IntArray,
    k: int,
) -> list[IntArray]:
    """The ``k`` best labels on the edges into the target, traced back to the source."""
    key, length, _, pred, edge, _ = pool
    into = p.in_order[p.in_ptr[p.target] : p.in_ptr[p.target + 1]]
    labels = np.concatenate(
        [np.arange(e_start[b], e_start[b] + e_count[b]) for b in into] or [np.zeros(0, np.int64)]
    ).astype(np.int64)
    labels = labels[np.lexsort((length[labels], key[labels]))][:k]
    routes = []
    for i in labels.tolist():
        edges = []
        while i >= 0:
            edges.append(int(edge[i]))
            i = int(pred[i])
        routes.append(np.array(edges[::-1], dtype=np.int64))
    return routes
