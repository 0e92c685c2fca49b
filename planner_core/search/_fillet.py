"""Compiled kernel of the exact search in fillet mode (:attr:`SearchProblem.turns`).

The dynamic programme of :mod:`planner_core.search._kernels` labels edge states with their
``K`` best routes. With fillets a label also carries the tangent length ``s`` its leg
spends on the turn at its start: the turn ``theta`` at the leg's end fits only if
``s + R tan(theta / 2) <= L``, so two routes into the same edge differ by more than cost.

Per node ``v``, for each outgoing edge ``b``:

- the window of incoming arrivals within ``min(alpha, 2 atan(L_b / R))`` of ``b``'s
  departure (a larger turn cannot fit ``b`` itself), as an index range of the doubled,
  sorted arrivals;
- the incoming edges of the window in order of their best label, by range-minimum-and-split
  on a sparse table of the node (as the point-mode kernel's picks), each popped edge
  checked once for the transition: its fillet is clear when its tangent is at most the
  node's clearance, or at most the clearance of every direction the arc can take
  (:func:`~._arc._dir_safe`), otherwise by the exact arc-segment distance
  (:func:`~._arc._arc_clearance`); then its labels whose ``s`` leaves room for the turn
  enter a bounded list of the ``K`` best candidates;
- the pops stop when ``K`` candidates are held and the next edge's best label ranks after
  the ``K``-th.

Exactness. Keeping the ``K`` best keys is exact unless a dropped candidate had a smaller
*effective* tangent than a kept one (``s`` below ``L_b - R tan(alpha / 2)`` all fit every
turn, so they are equal): then ``lost[b]`` records the least key of a dropped candidate
(where the pops stopped, the next edge's best label: a lower bound of all it holds), and
:mod:`.exact` certifies only routes ranking before ``lost[b]`` plus a lower bound of the
cost from ``b`` to the target. Per node
O(m log m + o (K + p)(p + K)) for ``m`` incoming and ``o`` outgoing edges and ``p`` pops
per outgoing edge (``K`` plus the rejected ones).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._numba import jit as _jit
from ._arc import _arc_clearance, _dir_safe
from ._kernels import (
    BIG,
    BOUND_EPS_DEG,
    SENT,
    _before,
    _bit_length,
    _bucket,
    _bucket_index,
    _build_table,
    _fix_window,
    _gather_live,
    _lower_bound_from,
    _out_end,
    _rank_labels,
    _rmq,
    _top_labels,
    _turn,
    _window_scan,
)

if TYPE_CHECKING:
    from .problem import SearchProblem

__all__ = ["dp_nodes_fillet", "remaining_key_bound", "tangent_m"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative slack of the fit test ``s + t <= L`` (rounding of the tangents).
FIT_REL = 1e-12


def _tangent_py(theta_deg: float, radius_m: float) -> float:
    """``R tan(theta / 2)`` (m); 0 for no turn."""
    if theta_deg <= 0.0:
        return 0.0
    return radius_m * math.tan(math.radians(min(theta_deg, 180.0)) * 0.5)


_tangent = _jit(_tangent_py, inline=True)


def _fit_deg_py(length_m: float, radius_m: float) -> float:
    """Largest turn (deg) whose tangent ``R tan(theta / 2)`` is at most ``length_m``."""
    if radius_m <= 0.0:
        return 180.0
    return 2.0 * math.degrees(math.atan(length_m / radius_m))


_fit_deg = _jit(_fit_deg_py, inline=True)


def _window_one_py(
    dbl: FloatArray,
    bstart: IntArray,
    base: float,
    scale: float,
    a_s: FloatArray,
    m: int,
    d_b: float,
    alpha: float,
) -> tuple[int, int]:
    """Index range ``[lo, hi)`` of the doubled arrivals within ``alpha`` of ``d_b``.

    As the point-mode ``_windows`` for one edge and its own ``alpha``: binary search with
    guard bands of :data:`BOUND_EPS_DEG`, corrected by the turn formula near a bound.
    """
    eps = BOUND_EPS_DEG
    if alpha >= 180.0:
        return 0, m
    if alpha > 180.0 - 2.0 * eps:
        return _window_scan(a_s, m, d_b, alpha)  # type: ignore[no-any-return]
    n2 = 2 * m
    centre = d_b if d_b >= 180.0 else d_b + 360.0
    x_lo = centre - (alpha + eps)
    x_hi = centre + (alpha + eps)
    lo = _lower_bound_from(dbl, bstart[_bucket(x_lo, base, scale, n2)], n2, x_lo)
    hi = _lower_bound_from(dbl, bstart[_bucket(x_hi, base, scale, n2)], n2, x_hi)
    close = (lo < n2 and dbl[lo] < centre - (alpha - eps)) or (
        hi > 0 and dbl[hi - 1] >= centre + (alpha - eps)
    )
    if close:
        lo, hi = _fix_window(a_s, m, d_b, alpha, lo, hi)
    return lo, hi


_window_one = _jit(_window_one_py, inline=True)


def _clear_py(
    v: int,
    a_in: float,
    a_out: float,
    t: float,
    radius_m: float,
    dirc: FloatArray,
    seg_ptr: IntArray,
    seg: FloatArray,
    tol: float,
) -> bool:
    """Whether the fillet at node ``v`` (arrival ``a_in``, departure ``a_out``, tangent
    ``t`` beyond the node's clearance) stays out of the obstacles: by the clearance of the
    directions the arc can take, else exactly."""
    if _dir_safe(dirc[v], a_in, a_out, t):
        return True
    d = _arc_clearance(a_in, a_out, radius_m, seg, seg_ptr[v], seg_ptr[v + 1])
    return bool(d > tol)


_clear = _jit(_clear_py)  # not inlined: called only near obstacles


def _drop_long_t_py(
    key: IntArray,
    lenl: FloatArray,
    pred: Any,
    tang: FloatArray,
    e: int,
    k: int,
    limit: float,
) -> None:
    """Invalidate the labels of edge ``e`` longer than ``limit``, keeping the others first
    (stable), their lengths, links and tangents with them. O(K^2) at most."""
    w = 0
    for j in range(k):
        if key[e, j] < BIG and lenl[e, j] > limit:
            continue
        if w != j:
            key[e, w] = key[e, j]
            lenl[e, w] = lenl[e, j]
            pred[e, w] = pred[e, j]
            tang[e, w] = tang[e, j]
        w += 1
    for j in range(w, k):
        key[e, j] = BIG


_drop_long_t = _jit(_drop_long_t_py, inline=True)


def _next_ranked_py(
    by_rank: IntArray, r: int, n_top: int, lo: int, hi: int, m: int
) -> tuple[int, int]:
    """The next of the node's ``n_top`` best live edges (from position ``r``) whose arrival
    lies in the doubled window ``[lo, hi)``: ``(edge, next r)``, ``(-1, n_top)`` if none."""
    while r < n_top:
        j = by_rank[r]
        r += 1
        jj = j + m
        if ((lo <= j) & (j < hi)) | ((lo <= jj) & (jj < hi)):
            return j, r
    return -1, r


_next_ranked = _jit(_next_ranked_py, inline=True)


def _start_table_py(
    live: tuple[IntArray, IntArray, FloatArray, FloatArray, IntArray, int],
    m: int,
    table: IntArray,
    floor_log2: IntArray,
    sort_scr: IntArray,
    ivals: IntArray,
    window: tuple[int, int],
    built: bool,
) -> None:
    """The node's sparse table of its ``m`` live edges' ranks (unless ``built``) and one
    interval ``window = [lo, hi)`` to pop from (:func:`_pop_table`). O(m log m) once per
    node, then O(1)."""
    ie, k0, l0 = live[0], live[1], live[2]
    if not built:
        _rank_labels(k0, l0, ie, m, sort_scr[0], sort_scr[1], sort_scr[2])
        _build_table(table, sort_scr[0], m, _bit_length(2 * m), _bit_length(m))
    lo, hi = window
    ivals[0, 0] = lo
    ivals[1, 0] = hi
    ivals[2, 0] = _rmq(table, floor_log2, lo, hi)


_start_table = _jit(_start_table_py, inline=True)


def _pop_table_py(
    table: IntArray, floor_log2: IntArray, ivals: IntArray, n_int: int, mask: int, m: int
) -> tuple[int, int]:
    """Range-minimum-and-split: the best live edge (index into the live arrays) of the
    ``n_int`` intervals ``ivals[0..2]`` (lo, hi, min), its interval split around it;
    ``(-1, n_int)`` when all are empty. O(n_int)."""
    i_lo, i_hi, i_min = ivals[0], ivals[1], ivals[2]
    best = 0
    for q in range(1, n_int):
        if i_min[q] < i_min[best]:
            best = q
    mv = i_min[best]
    if mv == SENT:
        return -1, n_int
    pos = mv & mask
    end = i_hi[best]
    i_hi[best] = pos
    i_min[best] = _rmq(table, floor_log2, i_lo[best], pos)
    i_lo[n_int] = pos + 1
    i_hi[n_int] = end
    i_min[n_int] = _rmq(table, floor_log2, pos + 1, end)
    return pos % m, n_int + 1


_pop_table = _jit(_pop_table_py, inline=True)


def _write_labels_py(
    b: int, k: int, n_c: int, drop: int, cand: IntArray, cand_f: FloatArray, p: tuple[Any, ...]
) -> None:
    """Edge ``b``'s labels: the ``n_c`` candidates extended by it, with their tangents;
    ``lost[b]`` when a dropped candidate (least key ``drop``) may have had room the kept
    ones lack (a larger effective tangent than ``L_b - R tan(alpha / 2)`` among them)."""
    (ekey, _, length, _, _, key, lenl, pred, tang, lost) = p[:10]
    t_alpha = p[12]
    kb = ekey[b]
    lnb = length[b]
    floor = max(0.0, lnb - t_alpha)
    worst = floor
    for q in range(n_c):
        key[b, q] = cand[0, q] + kb
        lenl[b, q] = cand_f[0, q] + lnb
        pred[b, q] = cand[1, q] * k + cand[2, q]
        tang[b, q] = cand_f[1, q]
        worst = max(worst, cand_f[1, q])
    if drop < BIG and worst > floor:
        lost[b] = drop + kb


_write_labels = _jit(_write_labels_py, inline=True)


def _insert_py(
    cand: IntArray, cand_f: FloatArray, n_c: int, k: int, label: tuple[int, float, int, int, float]
) -> int:
    """Insert ``label = (key, length, edge, rank, tangent)`` into the ``n_c`` best
    candidates (rows of ``cand``: key, edge, rank; of ``cand_f``: length, tangent), the
    ``K``-th dropped when full; the new count. O(K)."""
    kk, ll, a, r2, t = label
    w = n_c - 1 if n_c < k else k - 2
    while w >= 0 and _before(kk, ll, a, cand[0, w], cand_f[0, w], cand[1, w]):
        cand[0, w + 1] = cand[0, w]
        cand_f[0, w + 1] = cand_f[0, w]
        cand[1, w + 1] = cand[1, w]
        cand[2, w + 1] = cand[2, w]
        cand_f[1, w + 1] = cand_f[1, w]
        w -= 1
    cand[0, w + 1] = kk
    cand_f[0, w + 1] = ll
    cand[1, w + 1] = a
    cand[2, w + 1] = r2
    cand_f[1, w + 1] = t
    return min(n_c + 1, k)


_insert = _jit(_insert_py, inline=True)


def _outs_fillet_py(
    v: int,
    o0: int,
    o1: int,
    k: int,
    m: int,
    live: tuple[IntArray, IntArray, FloatArray, FloatArray, IntArray, int],
    index: tuple[FloatArray, IntArray, float, float],
    table: IntArray,
    floor_log2: IntArray,
    scratch: tuple[IntArray, IntArray, IntArray, FloatArray],
    p: tuple[Any, ...],
) -> None:
    """Labels of node ``v``'s outgoing edges ``o0 .. o1 - 1`` (see the module docstring).

    ``live = (ie, k0, l0, a_s, by_rank, n_top)``: the live incoming edges (sorted by
    arrival) and the ``n_top`` best of them in rank order; ``index = (dbl, bstart, base,
    scale)`` their doubled arrivals; ``p`` the problem's arrays (:func:`dp_nodes_fillet`).
    A window's edges come in rank order from the best ``n_top`` (:func:`_next_ranked`),
    else from the sparse table (:func:`_start_table`, :func:`_pop_table`); labels kept go
    into the K best by :func:`_insert`. The scan and the label reads stay here: as inlined
    helpers they made the kernel 1.5-2x slower (drone K=3 pass 9 -> 20 ms).
    """
    (_, usable, length, dep, arr, key, lenl, _, tang, _) = p[:10]
    (radius, alpha, _, clear, dirc, seg_ptr, seg, tol) = p[10:]
    ie, k0, l0, a_s, by_rank, n_top = live
    dbl, bstart, base, scale = index
    sort_scr, ivals, cand, cand_f = scratch
    c_key, c_e, c_len = cand[0], cand[1], cand_f[0]
    mask = (1 << _bit_length(2 * m)) - 1
    built = False
    for b in range(o0, o1):
        if not usable[b]:
            continue
        d_b = dep[b]
        alpha_b = min(alpha, _fit_deg(length[b], radius))
        lo, hi = _window_one(dbl, bstart, base, scale, a_s, m, d_b, alpha_b)
        if hi <= lo:
            continue
        n_c = 0
        drop = BIG  # least key of a candidate dropped (or not looked at)
        by_table, r, n_int = False, 0, 0  # scanning the best n_top, not the table
        while True:
            j = -1
            if not by_table:
                j, r = _next_ranked(by_rank, r, n_top, lo, hi, m)
                if j < 0 and n_top < m:  # the scan cannot settle it: start over by table
                    _start_table(live, m, table, floor_log2, sort_scr, ivals, (lo, hi), built)
                    built = by_table = True
                    n_c, drop, n_int = 0, BIG, 1
            if by_table:
                j, n_int = _pop_table(table, floor_log2, ivals, n_int, mask, m)
            if j < 0:
                break
            if n_c == k and not _before(
                k0[j], l0[j], ie[j], c_key[k - 1], c_len[k - 1], c_e[k - 1]
            ):
                drop = min(drop, k0[j])
                break  # this edge's labels, and every later one's, rank after the K-th
            a = ie[j]
            t = _tangent(_turn(d_b, arr[a]), radius)
            if t > clear[v] and not _clear(v, arr[a], d_b, t, radius, dirc, seg_ptr, seg, tol):
                continue
            cap = length[a] * (1.0 + FIT_REL) - t
            for r2 in range(k):
                kk = key[a, r2]
                ll = lenl[a, r2]
                if kk == BIG or (
                    n_c == k and not _before(kk, ll, a, c_key[k - 1], c_len[k - 1], c_e[k - 1])
                ):
                    if kk != BIG:
                        drop = min(drop, kk)
                    break
                if tang[a, r2] > cap:
                    continue
                if n_c == k:
                    drop = min(drop, c_key[k - 1])
                n_c = _insert(cand, cand_f, n_c, k, (kk, ll, a, r2, t))
        _write_labels(b, k, n_c, drop, cand, cand_f, p)


_outs_fillet = _jit(_outs_fillet_py, inline=True)


def _dp_nodes_fillet_py(
    v_begin: int,
    v_end: int,
    k: int,
    target: int,
    dst: IntArray,
    out_ptr: IntArray,
    in_by_arr: IntArray,
    in_ptr: IntArray,
    floor_log2: IntArray,
    lb: FloatArray,
    max_length_m: float,
    p: tuple[Any, ...],
) -> None:
    """Labels of the edges leaving nodes ``v_begin .. v_end - 1`` in fillet mode (in place).

    Per node: prune (finite ``max_length_m``), gather the live incoming edges, index their
    doubled arrivals, rank them and build the node's sparse table, then
    :func:`_outs_fillet` for all outgoing edges.
    """
    usable, arr, key, lenl, pred, tang = p[1], p[4], p[5], p[6], p[7], p[8]
    max_in = 1
    max_out = 1
    for v in range(v_begin, v_end):
        max_in = max(max_in, in_ptr[v + 1] - in_ptr[v])
        max_out = max(max_out, out_ptr[v + 1] - out_ptr[v])
    n = 2 * max_in + 1
    ints = np.empty((4, n), dtype=np.int64)
    floats = np.empty((3, n), dtype=np.float64)
    table = np.empty((_bit_length(2 * max_in), 2 * max_in), dtype=np.int64)
    sort_scr = np.empty((3, n), dtype=np.int64)
    ivals = np.empty((3, max_in + 2), dtype=np.int64)
    cand = np.empty((3, k), dtype=np.int64)
    cand_f = np.empty((2, k), dtype=np.float64)
    scratch = (sort_scr, ivals, cand, cand_f)
    ie, k0, bstart, by_rank = ints[0], ints[1], ints[2], ints[3]
    l0, a_s, dbl = floats[0], floats[1], floats[2]
    scan_cap = 8 * k + 16  # rank-order scan length before the sparse table takes over
    for v in range(v_begin, v_end):
        o0 = out_ptr[v]
        o1 = _out_end(dst, usable, out_ptr, v, target)
        if o1 == o0:
            continue
        i0 = in_ptr[v]
        i1 = in_ptr[v + 1]
        if max_length_m < np.inf:
            limit = max_length_m - lb[v]
            for t in range(i0, i1):
                _drop_long_t(key, lenl, pred, tang, in_by_arr[t], k, limit)
        m = _gather_live(key, lenl, arr, in_by_arr, i0, i1, ie, k0, l0, a_s)
        if m == 0:
            continue
        n_top = _top_labels(k0, l0, ie, m, scan_cap, by_rank)
        base, scale = _bucket_index(a_s, m, dbl, bstart)
        live = (ie, k0, l0, a_s, by_rank, n_top)
        index = (dbl, bstart, base, scale)
        _outs_fillet(v, o0, o1, k, m, live, index, table, floor_log2, scratch, p)


_dp_nodes_fillet = _jit(_dp_nodes_fillet_py)


def _remaining_key_bound_py(
    source: int,
    target: int,
    dst: IntArray,
    usable: BoolArray,
    ekey: IntArray,
    out_ptr: IntArray,
    lbk: IntArray,
) -> None:
    lbk[target] = 0
    for v in range(target - 1, source - 1, -1):
        best = BIG
        for b in range(out_ptr[v], out_ptr[v + 1]):
            if usable[b] and dst[b] <= target and lbk[dst[b]] < BIG:
                via = ekey[b] + lbk[dst[b]]
                if via < best:
                    best = via
        lbk[v] = best


_remaining_key_bound = _jit(_remaining_key_bound_py)


# --------------------------------------------------------------------------------------------
# typed wrappers


def tangent_m(theta_deg: FloatArray | float, radius_m: float) -> Any:
    """``R tan(theta / 2)`` (m), the tangent of a fillet, for scalars or arrays."""
    th = np.minimum(np.asarray(theta_deg, dtype=np.float64), 180.0)
    return radius_m * np.tan(np.radians(np.maximum(th, 0.0)) * 0.5)


def dp_nodes_fillet(
    problem: SearchProblem,
    v_begin: int,
    v_end: int,
    alpha: float,
    labels: tuple[IntArray, FloatArray, NDArray[np.signedinteger[Any]], FloatArray, IntArray],
    prune: tuple[FloatArray, float] | None,
) -> None:
    """Compute (in place) the fillet-mode labels of the edges leaving ``v_begin .. v_end - 1``.

    ``labels = (key, length, pred, tangent, lost)``: the (E, K) label arrays, the (E, K)
    tangent length (m) each label spends at its edge's start, and the (E,) keys below which
    an edge's kept labels are exact (``BIG``: all). ``prune`` as the point-mode kernel.
    """
    p = problem
    turns = p.turns
    if turns is None:
        raise ValueError("dp_nodes_fillet needs problem.turns")
    key, lenl, pred, tang, lost = labels
    lb, limit = (np.zeros(1), math.inf) if prune is None else prune
    radius = float(turns.turn_radius_m)
    arrays = (
        p.ekey, p.usable, p.length_m, p.azimuth_departure_deg, p.azimuth_arrival_deg,
        key, lenl, pred, tang, lost,
        radius, float(alpha), float(tangent_m(min(float(alpha), 180.0), radius)),
        turns.clearance_m, turns.dir_clearance_m, turns.seg_ptr, turns.seg,
        float(turns.tolerance_m),
    )  # fmt: skip
    _dp_nodes_fillet(
        int(v_begin), int(v_end), int(key.shape[1]), int(p.target), p.dst, p.out_ptr,
        p.in_by_arrival, p.in_ptr, p.floor_log2, lb, float(limit), arrays,
    )  # fmt: skip


def remaining_key_bound(problem: SearchProblem) -> IntArray:
    """Least key sum (the ranking keys of the edges) from every node to the target, turns
    and fillets ignored; ``BIG`` where the target is out of reach. O(E)."""
    p = problem
    lbk = np.full(p.n_nodes, BIG, dtype=np.int64)
    _remaining_key_bound(int(p.source), int(p.target), p.dst, p.usable, p.ekey, p.out_ptr, lbk)
    return lbk
