"""Compiled (numba) kernels of the exact search (:mod:`planner_core.search.exact`).

Per node of the dynamic programme (one call of :func:`dp_nodes` per chunk of nodes), each
step a small inlined helper whose Python form (``_name_py``) runs without numba; the steps
over the outgoing edges handle all of a node's edges in one call, because every inlined
call pays reference counting on its array arguments:

- :func:`_out_end_py`: the outgoing edges to handle (up to the target, any usable);
- :func:`_drop_long_py`: with a length limit, labels that cannot finish are dropped;
- :func:`_gather_live_py`: the live incoming edges (sorted by arrival azimuth beforehand,
  :func:`arrival_order`) with their best label;
- :func:`_top_labels_py` / :func:`_rank_labels_py`: their order by best label
  ``(key, length, edge index)``, the few best or all;
- :func:`_bucket_index_py`: the arrivals doubled (shifted by 360 deg, for the wrap) and a
  bucket index over them;
- :func:`_windows_py`: each outgoing edge's window ``[dep - alpha, dep + alpha]`` as an index
  range, exact at the bounds (:data:`BOUND_EPS_DEG` guard bands, then the turn formula in
  :func:`_fix_window_py`; :func:`_window_scan_py` when alpha is within 2e-9 of 180);
- :func:`_picks_py`: the K best incoming edges in each window, by scanning the best ranks
  or by K rounds of range-minimum-and-split on a sparse table of
  ``(rank << shift) | position`` (:func:`_build_table_py`, :func:`_k_best_in_range_py`);
- :func:`_merges_py`: the K best labels of those edges (:func:`_merge_labels_py`: closed
  forms for K <= 3, a merge by rank otherwise), reused for repeated picks;
- :func:`_extends_py`: those labels extended by the outgoing edge.

Per node O((m + o K) log m + o K^2) for m incoming and o outgoing edges.

The constants below are shared by the kernels and the Python code of the search. Compiled
with :func:`planner_core._numba.jit`; the typed wrappers at the end are what the search
calls, so mypy sees their signatures (numba itself is untyped).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._numba import jit as _jit

if TYPE_CHECKING:
    from .problem import SearchProblem

__all__ = ["BIG", "BOUND_EPS_DEG", "SENT", "arrival_order", "dp_nodes", "remaining_length_bound"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Label key of "no label"; valid keys are below 2**61 in magnitude.
BIG = 2**62
#: Rank / sparse-table value of "no incoming edge" (larger than every valid value).
SENT = 2**63 - 1
#: Arrivals this close (deg) to a window bound are checked with the turn formula.
BOUND_EPS_DEG = 1e-9

# --------------------------------------------------------------------------------------------
# scalar helpers (compiled and inlined into the kernels)


def _turn_py(dep: float, arr: float) -> float:
    """``|((dep - arr + 180) mod 360) - 180|`` with numpy's ``remainder`` semantics."""
    x = (dep - arr) + 180.0
    r: float = np.fmod(x, 360.0)
    if r != 0.0:
        if r < 0.0:
            r += 360.0
    else:
        r = 0.0
    return abs(r - 180.0)


_turn = _jit(_turn_py, inline=True)


def _lower_bound_py(a: FloatArray, n: int, x: float) -> int:
    """First index ``i < n`` with ``a[i] >= x`` (``n`` if none): ``searchsorted`` left.

    Branch-free halving (the comparison feeds a conditional move).
    """
    if n == 0:
        return 0
    base = 0
    while n > 1:
        half = n >> 1
        if a[base + half - 1] < x:
            base += half
        n -= half
    return base + 1 if a[base] < x else base


_lower_bound = _jit(_lower_bound_py, inline=True)


def _bucket_py(x: float, base: float, scale: float, n_buckets: int) -> int:
    """Monotone bucket of ``x`` in ``0 .. n_buckets - 1`` (the window-bound index)."""
    t = (x - base) * scale
    if not t > 0.0:
        return 0
    if t >= n_buckets - 1:
        return n_buckets - 1
    return int(t)


_bucket = _jit(_bucket_py, inline=True)


def _lower_bound_from_py(a: FloatArray, start: int, n: int, x: float) -> int:
    """``searchsorted(a[:n], x)`` knowing that every ``a[i]`` with ``i < start`` is ``< x``.

    A few linear steps from ``start`` (the bucket index puts it next to the answer), then
    binary search of the rest.
    """
    i = start
    stop = min(n, start + 8)
    while i < stop:
        if a[i] >= x:
            return i
        i += 1
    if i >= n:
        return n
    return i + _lower_bound(a[i:], n - i, x)  # type: ignore[no-any-return]


_lower_bound_from = _jit(_lower_bound_from_py, inline=True)


def _label_less_py(k0: IntArray, l0: FloatArray, ie: IntArray, i: int, j: int) -> bool:
    """Whether label ``i`` ranks before label ``j`` by ``(key, length, edge index)``."""
    if k0[i] != k0[j]:
        return bool(k0[i] < k0[j])
    if l0[i] != l0[j]:
        return bool(l0[i] < l0[j])
    return bool(ie[i] < ie[j])


_label_less = _jit(_label_less_py, inline=True)


def _rank_labels_py(
    k0: IntArray, l0: FloatArray, ie: IntArray, m: int, rank: IntArray, a: IntArray, b: IntArray
) -> None:
    """``rank[i]`` = rank of ``(k0[i], l0[i], ie[i])`` among the first ``m``; a merge sort.

    ``a`` and ``b`` are scratch of at least ``m`` entries. O(m log m), no allocation.
    """
    run = 16
    for i in range(m):
        a[i] = i
    for s0 in range(0, m, run):  # insertion sort of blocks of ``run``
        s1 = min(s0 + run, m)
        for i in range(s0 + 1, s1):
            x = a[i]
            j = i - 1
            while j >= s0 and _label_less(k0, l0, ie, x, a[j]):
                a[j + 1] = a[j]
                j -= 1
            a[j + 1] = x
    width = run
    src = a
    dst = b
    while width < m:
        for lo in range(0, m, 2 * width):
            mid = min(lo + width, m)
            hi = min(lo + 2 * width, m)
            i = lo
            j = mid
            w = lo
            while i < mid and j < hi:
                if _label_less(k0, l0, ie, src[j], src[i]):
                    dst[w] = src[j]
                    j += 1
                else:
                    dst[w] = src[i]
                    i += 1
                w += 1
            while i < mid:
                dst[w] = src[i]
                i += 1
                w += 1
            while j < hi:
                dst[w] = src[j]
                j += 1
                w += 1
        src, dst = dst, src
        width *= 2
    for i in range(m):
        rank[src[i]] = i


_rank_labels = _jit(_rank_labels_py, inline=True)


def _top_labels_py(
    k0: IntArray, l0: FloatArray, ie: IntArray, m: int, t_max: int, top: IntArray
) -> int:
    """The ``min(m, t_max)`` best of the first ``m`` labels, best first, into ``top``.

    Order ``(k0, l0, ie)`` as :func:`_rank_labels`; bounded insertion, O(m + inserts t_max).
    Returns the count.
    """
    n = 0
    for i in range(m):
        if n == t_max and not _label_less(k0, l0, ie, i, top[n - 1]):
            continue
        j = n - 1 if n < t_max else n - 2
        while j >= 0 and _label_less(k0, l0, ie, i, top[j]):
            top[j + 1] = top[j]
            j -= 1
        top[j + 1] = i
        if n < t_max:
            n += 1
    return n


_top_labels = _jit(_top_labels_py, inline=True)


def _better_py(kx: int, lx: float, ky: int, ly: float) -> bool:
    """The reference's ``better``: smaller key, or equal valid key and strictly shorter."""
    return kx < ky or (kx == ky and kx != BIG and lx < ly)


_better = _jit(_better_py, inline=True)


def _before_py(kx: int, lx: float, ex: int, ky: int, ly: float, ey: int) -> bool:
    """Total order of labels ``(key, length, edge index)`` (label index breaks the rest)."""
    if kx != ky:
        return kx < ky
    if lx != ly:
        return lx < ly
    return ex < ey


_before = _jit(_before_py, inline=True)


# --------------------------------------------------------------------------------------------
# the dynamic programme over a range of nodes


def _drop_long_py(
    key: IntArray,
    lenl: FloatArray,
    pred: Any,
    e: int,
    k: int,
    limit: float,
    tmp_i: IntArray,
    kk: IntArray,
    ll: FloatArray,
    pp: IntArray,
) -> None:
    """Invalidate the labels of edge ``e`` longer than ``limit``; kept labels move first.

    A stable partition (kept, then dropped), dropped keys
    become ``BIG``, lengths and predecessor links move with their labels.
    """
    n_long = 0
    for j in range(k):
        if key[e, j] < BIG and lenl[e, j] > limit:
            n_long += 1
    if n_long == 0:
        return
    # tmp_i[0:k] = new order of the old slots (stable argsort of the too-long flags)
    w = 0
    for j in range(k):
        if not (key[e, j] < BIG and lenl[e, j] > limit):
            tmp_i[w] = j
            w += 1
    for j in range(k):
        if key[e, j] < BIG and lenl[e, j] > limit:
            tmp_i[w] = j
            w += 1
    ok = k - n_long
    for j in range(k):
        s = tmp_i[j]
        kk[j] = key[e, s] if j < ok else BIG
        ll[j] = lenl[e, s]
        pp[j] = pred[e, s]
    for j in range(k):
        key[e, j] = kk[j]
        lenl[e, j] = ll[j]
        pred[e, j] = pp[j]


_drop_long = _jit(_drop_long_py, inline=True)


def _out_end_py(dst: IntArray, usable: BoolArray, out_ptr: IntArray, v: int, target: int) -> int:
    """End of node ``v``'s outgoing edges that stop at or before ``target``.

    ``searchsorted(dst[o0:o1], target, "right")``; returns ``o0`` (nothing to do) when none
    of those edges is usable. O(log out-degree + out-degree).
    """
    o0 = out_ptr[v]
    o1 = out_ptr[v + 1]
    if o0 < o1 and dst[o1 - 1] > target:
        lo = o0
        hi = o1
        while lo < hi:
            mid = (lo + hi) >> 1
            if dst[mid] <= target:
                lo = mid + 1
            else:
                hi = mid
        o1 = lo
    for b in range(o0, o1):
        if usable[b]:
            return o1  # type: ignore[no-any-return]
    return o0  # type: ignore[no-any-return]


_out_end = _jit(_out_end_py, inline=True)


def _gather_live_py(
    key: IntArray,
    lenl: FloatArray,
    arr: FloatArray,
    in_by_arr: IntArray,
    i0: int,
    i1: int,
    ie: IntArray,
    k0: IntArray,
    l0: FloatArray,
    a_s: FloatArray,
) -> int:
    """The live incoming edges ``in_by_arr[i0:i1]`` (those with a label), in that order.

    Writes each one's edge, best key, best length and arrival azimuth into ``ie``, ``k0``,
    ``l0``, ``a_s``; returns their count ``m``. O(i1 - i0).
    """
    m = 0
    for t in range(i0, i1):
        e = in_by_arr[t]
        if key[e, 0] < BIG:
            ie[m] = e
            k0[m] = key[e, 0]
            l0[m] = lenl[e, 0]
            a_s[m] = arr[e]
            m += 1
    return m


_gather_live = _jit(_gather_live_py, inline=True)


def _bucket_index_py(
    a_s: FloatArray, m: int, dbl: FloatArray, bstart: IntArray
) -> tuple[float, float]:
    """The doubled sorted arrivals and their bucket index; returns ``(base, scale)``.

    ``dbl[:2m]`` = ``a_s[:m]`` followed by ``a_s[:m] + 360``; ``bstart[c]`` (c <= 2m) is
    the first ``i`` with ``_bucket(dbl[i], base, scale, 2m) >= c``, so a search for ``x``
    can start at ``bstart[_bucket(x, ...)]``. O(m).
    """
    n2 = 2 * m
    for j in range(m):
        dbl[j] = a_s[j]
        dbl[m + j] = a_s[j] + 360.0
    base = dbl[0]
    extent = dbl[n2 - 1] - base
    scale = n2 / extent if extent > 0.0 else 0.0
    c = 0
    for i in range(n2):
        bi = _bucket(dbl[i], base, scale, n2)
        while c <= bi:
            bstart[c] = i
            c += 1
    while c <= n2:
        bstart[c] = n2
        c += 1
    return base, scale


_bucket_index = _jit(_bucket_index_py, inline=True)


def _fix_window_py(
    a_s: FloatArray, m: int, d_b: float, alpha: float, lo: int, hi: int
) -> tuple[int, int]:
    """Move window bounds one element at a time until they agree with :func:`_turn`.

    For the rare window with an arrival within :data:`BOUND_EPS_DEG` of a bound. ``lo``,
    ``hi`` index the doubled array (``a_s`` followed by ``a_s + 360``). O(m).
    """
    top = 2 * m - 1
    for _ in range(2 * m + 2):  # each round moves a bound; rounding shifts only a few
        ok0 = _turn(d_b, a_s[min(max(lo - 1, 0), top) % m]) <= alpha
        ok1 = _turn(d_b, a_s[min(max(lo, 0), top) % m]) <= alpha
        ok2 = _turn(d_b, a_s[min(max(hi - 1, 0), top) % m]) <= alpha
        ok3 = _turn(d_b, a_s[min(max(hi, 0), top) % m]) <= alpha
        grow_lo = lo > 0 and hi - lo < m and ok0
        shrink_lo = (not grow_lo) and lo < hi and not ok1
        grow_hi = hi <= top and hi - lo < m and ok3
        shrink_hi = (not grow_hi) and hi > lo and not ok2
        if not (grow_lo or shrink_lo or grow_hi or shrink_hi):
            break
        lo = lo - int(grow_lo) + int(shrink_lo)
        hi = hi + int(grow_hi) - int(shrink_hi)
        hi = min(max(hi, lo), lo + m)
    return lo, hi


_fix_window = _jit(_fix_window_py, inline=True)


def _window_scan_py(a_s: FloatArray, m: int, d_b: float, alpha: float) -> tuple[int, int]:
    """The window by the turn formula alone, for ``180 - 2e-9 < alpha < 180``.

    There the guard bands of both bounds overlap. The arrivals a departure cannot turn
    from lie within ``180 - alpha`` of the opposite heading, one circular run of the sorted
    arrivals; the window is the other run, from the first feasible arrival after it. O(m).
    """
    n_good = 0
    for i in range(m):
        n_good += int(_turn(d_b, a_s[i]) <= alpha)
    if n_good == m or n_good == 0:
        return 0, n_good
    lo = 0
    for i in range(m):
        if _turn(d_b, a_s[i]) <= alpha and _turn(d_b, a_s[i - 1 if i else m - 1]) > alpha:
            lo = i
            break
    return lo, lo + n_good


_window_scan = _jit(_window_scan_py, inline=True)


def _windows_py(
    dbl: FloatArray,
    bstart: IntArray,
    base: float,
    scale: float,
    a_s: FloatArray,
    m: int,
    dep: FloatArray,
    usable: BoolArray,
    o0: int,
    o1: int,
    alpha: float,
    q_win: IntArray,
) -> int:
    """Index ranges ``[lo, hi)`` of the arrivals each edge ``o0 .. o1 - 1`` can turn from.

    In the doubled array of :func:`_bucket_index` (``q_win[0, q]``, ``q_win[1, q]`` for
    edge ``o0 + q``; ``[0, 0)`` for an unusable edge). Bounds by binary search with guard
    bands of :data:`BOUND_EPS_DEG`; a window with an arrival that close to a bound is
    corrected by :func:`_fix_window`. Returns the widest window. O((o1 - o0) log m).
    """
    n2 = 2 * m
    eps = BOUND_EPS_DEG
    span = 0
    for b in range(o0, o1):
        lo = 0
        hi = 0
        if usable[b] and alpha >= 180.0:
            hi = m
        elif usable[b] and alpha > 180.0 - 2.0 * eps:
            lo, hi = _window_scan(a_s, m, dep[b], alpha)
        elif usable[b]:
            d_b = dep[b]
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
        q_win[0, b - o0] = lo
        q_win[1, b - o0] = hi
        span = max(span, hi - lo)
    return span


_windows = _jit(_windows_py, inline=True)


def _picks_py(
    by_rank: IntArray,
    n_top: int,
    ie: IntArray,
    k0: IntArray,
    l0: FloatArray,
    m: int,
    q_win: IntArray,
    n_q: int,
    span: int,
    k: int,
    floor_log2: IntArray,
    table: IntArray,
    sort_scr: IntArray,
    k_scr: IntArray,
    picks: IntArray,
    n_picks: IntArray,
    prefix: IntArray,
) -> None:
    """The K best live incoming edges in each window, best first, into ``picks[q]``.

    First a scan of the node's ``n_top`` best edges (``by_rank``, :func:`_top_labels`) for
    those inside the window; when that cannot settle the pick, K rounds of
    range-minimum-and-split on a sparse table of ``(rank << shift) | position`` over the
    doubled array, built once per node. ``n_picks[q]`` is the count; ``prefix[q]`` is 1
    only when the picked edges are exactly the node's ``n_picks[q]`` best. ``sort_scr``
    (3, >= m) and ``k_scr`` (>= 4, K + 1) are int scratch. Complexity O(n_q n_top), plus
    O(m log m + n_q K^2) when the table is needed.
    """
    shift = _bit_length(2 * m)
    n_lev = _bit_length(span)
    rank = sort_scr[0]
    picked, i_lo, i_hi, i_min = k_scr[0], k_scr[1], k_scr[2], k_scr[3]
    built = False
    for q in range(n_q):
        lo = q_win[0, q]
        hi = q_win[1, q]
        n_pick = 0
        done = False
        n_seen = 0
        if hi - lo <= m:  # the best ranks first: usually the window holds most of them
            for r in range(n_top):
                j = by_rank[r]
                jj = j + m
                inside = ((lo <= j) & (j < hi)) | ((lo <= jj) & (jj < hi))
                picks[q, n_pick] = ie[j]  # kept only when inside (branch-free)
                n_pick += int(inside)
                n_seen = r + 1
                if n_pick == k:
                    break
            done = n_pick == k or n_top == m
        prefix[q] = int(done and n_seen == n_pick)
        if not done and hi > lo:
            if not built:
                _rank_labels(k0, l0, ie, m, rank, sort_scr[1], sort_scr[2])
                _build_table(table, rank, m, shift, n_lev)
                built = True
            mask = (1 << shift) - 1
            n_pick = _k_best_in_range(
                table, floor_log2, lo, hi, k, mask, m, ie, picked, i_lo, i_hi, i_min
            )
            for t in range(n_pick):
                picks[q, t] = picked[t]
        n_picks[q] = n_pick if hi > lo else 0


_picks = _jit(_picks_py, inline=True)


def _merges_py(
    key: IntArray,
    lenl: FloatArray,
    picks: IntArray,
    n_picks: IntArray,
    prefix: IntArray,
    n_q: int,
    k: int,
    c_e: IntArray,
    c_s: IntArray,
    n_chosen: IntArray,
    k_scr: IntArray,
) -> None:
    """The K best labels of each window's picked edges, into ``c_e[q]``/``c_s[q]``.

    :func:`_merge_labels` of ``picks[q, :n_picks[q]]``; the merge depends on the picked
    edges only, so it is reused for the node's best-ranks prefix (the common case) and
    for a repeat of the previous merged pick. ``n_chosen[q]`` is the count. ``k_scr``
    (>= 4, K + 1) is int scratch. O(n_q K) plus O(K^2) per merge.
    """
    picked, ce1, cs1, ptr = k_scr[0], k_scr[1], k_scr[2], k_scr[3]
    top_q = -1  # the window whose pick was the node's best-ranks prefix
    last_q = -1  # the last window merged
    for q in range(n_q):
        n_pick = n_picks[q]
        src = -1
        if n_pick and prefix[q] and top_q >= 0 and n_picks[top_q] == n_pick:
            src = top_q
        elif n_pick and last_q >= 0 and n_picks[last_q] == n_pick:
            src = last_q
            for t in range(n_pick):
                if picks[last_q, t] != picks[q, t]:
                    src = -1
                    break
        if src >= 0:
            n_chosen[q] = n_chosen[src]
            for r in range(n_chosen[q]):
                c_e[q, r] = c_e[src, r]
                c_s[q, r] = c_s[src, r]
        elif n_pick:
            for t in range(n_pick):
                picked[t] = picks[q, t]
            n = _merge_labels(key, lenl, picked, n_pick, k, ce1, cs1, ptr)
            n_chosen[q] = n
            for r in range(n):
                c_e[q, r] = ce1[r]
                c_s[q, r] = cs1[r]
            last_q = q
        else:
            n_chosen[q] = 0
        if n_pick and prefix[q]:
            top_q = q


_merges = _jit(_merges_py, inline=True)


def _extends_py(
    key: IntArray,
    lenl: FloatArray,
    pred: Any,
    o0: int,
    n_q: int,
    k: int,
    ekey: IntArray,
    length: FloatArray,
    c_e: IntArray,
    c_s: IntArray,
    n_chosen: IntArray,
) -> None:
    """Labels of edges ``o0 + q``: the chosen labels ``(c_e[q], c_s[q])`` extended by it.

    Key plus the edge's key, length plus its length, predecessor ``edge * K + slot``.
    O(n_q K).
    """
    for q in range(n_q):
        b = o0 + q
        kb = ekey[b]
        lnb = length[b]
        for r in range(n_chosen[q]):
            e = c_e[q, r]
            s = c_s[q, r]
            key[b, r] = key[e, s] + kb
            lenl[b, r] = lenl[e, s] + lnb
            pred[b, r] = e * k + s


_extends = _jit(_extends_py, inline=True)


def _bit_length_py(x: int) -> int:
    """``int.bit_length`` of ``x >= 0``: the smallest ``b`` with ``x < 2**b``."""
    b = 0
    while (1 << b) <= x:
        b += 1
    return b


_bit_length = _jit(_bit_length_py, inline=True)


def _scratch_py(
    v_begin: int, v_end: int, k: int, in_ptr: IntArray, out_ptr: IntArray
) -> tuple[IntArray, FloatArray, IntArray, IntArray, IntArray, IntArray, FloatArray]:
    """Scratch of :func:`_dp_nodes_py`, sized by the largest degrees of the node range.

    ``(ints, floats, table, outs, per_out, k_scr, tmp_l)``: 7 int and 3 float rows of
    2 in-degree + 1, the sparse table, 3 int (out-degree, K + 1) blocks, 5 int rows of the
    out-degree, 7 int rows and one float row of K + 1. O(max degree log max degree + K).
    """
    max_in = 1
    max_out = 1
    for v in range(v_begin, v_end):
        max_in = max(max_in, in_ptr[v + 1] - in_ptr[v])
        max_out = max(max_out, out_ptr[v + 1] - out_ptr[v])
    n = 2 * max_in + 1
    ints = np.empty((7, n), dtype=np.int64)
    floats = np.empty((3, n), dtype=np.float64)
    table = np.empty((_bit_length(2 * max_in), 2 * max_in), dtype=np.int64)
    outs = np.empty((3, max_out, k + 1), dtype=np.int64)
    per_out = np.empty((5, max_out), dtype=np.int64)
    k_scr = np.empty((7, k + 1), dtype=np.int64)
    tmp_l = np.empty(k + 1, dtype=np.float64)
    return ints, floats, table, outs, per_out, k_scr, tmp_l


_scratch = _jit(_scratch_py, inline=True)


def _dp_nodes_py(
    v_begin: int,
    v_end: int,
    k: int,
    target: int,
    dst: IntArray,
    ekey: IntArray,
    usable: BoolArray,
    length: FloatArray,
    dep: FloatArray,
    arr: FloatArray,
    alpha: float,
    out_ptr: IntArray,
    in_by_arr: IntArray,
    in_ptr: IntArray,
    floor_log2: IntArray,
    key: IntArray,
    lenl: FloatArray,
    pred: Any,
    lb: FloatArray,
    max_length_m: float,
) -> None:
    """Labels of the edges leaving nodes ``v_begin .. v_end - 1`` (in place).

    Per node: prune (finite ``max_length_m``), gather the live incoming edges, index their
    doubled arrivals, then for all outgoing edges at once their windows, the K best edges
    in each, their K best labels, and those extended by the edge. Every step is a helper
    called once per node (array arguments of an inlined call cost reference counting).
    """
    ints, floats, table, outs, per_out, k_scr, tmp_l = _scratch(v_begin, v_end, k, in_ptr, out_ptr)
    ie, k0, by_rank, bstart, sort_scr = ints[0], ints[1], ints[2], ints[3], ints[4:7]
    l0, a_s, dbl = floats[0], floats[1], floats[2]
    picks, c_e, c_s = outs[0], outs[1], outs[2]
    q_win, n_picks, prefix, n_chosen = per_out[0:2], per_out[2], per_out[3], per_out[4]
    tmp_i, tmp_k, tmp_p = k_scr[4], k_scr[5], k_scr[6]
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
                _drop_long(key, lenl, pred, in_by_arr[t], k, limit, tmp_i, tmp_k, tmp_l, tmp_p)
        m = _gather_live(key, lenl, arr, in_by_arr, i0, i1, ie, k0, l0, a_s)
        if m == 0:
            continue
        # the best few live edges; the full ranking only when a window needs the table
        n_top = _top_labels(k0, l0, ie, m, scan_cap, by_rank)
        base, scale = _bucket_index(a_s, m, dbl, bstart)
        n_q = o1 - o0
        span = _windows(dbl, bstart, base, scale, a_s, m, dep, usable, o0, o1, alpha, q_win)
        if span <= 0:
            continue
        _picks(
            by_rank,
            n_top,
            ie,
            k0,
            l0,
            m,
            q_win,
            n_q,
            span,
            k,
            floor_log2,
            table,
            sort_scr,
            k_scr,
            picks,
            n_picks,
            prefix,
        )
        _merges(key, lenl, picks, n_picks, prefix, n_q, k, c_e, c_s, n_chosen, k_scr)
        _extends(key, lenl, pred, o0, n_q, k, ekey, length, c_e, c_s, n_chosen)


def _build_table_py(table: IntArray, rank: IntArray, m: int, shift: int, n_lev: int) -> None:
    """Sparse table of ``(rank << shift) | position`` over the doubled array, ``n_lev`` rows."""
    n2 = 2 * m
    for j in range(n2):
        table[0, j] = (rank[j % m] << shift) | j
    for lev in range(1, n_lev):
        half = 1 << (lev - 1)
        w = n2 - (1 << lev) + 1
        for j in range(w):
            x = table[lev - 1, j]
            y = table[lev - 1, j + half]
            table[lev, j] = x if x < y else y


_build_table = _jit(_build_table_py, inline=True)


def _k_best_in_range_py(
    table: IntArray,
    floor_log2: IntArray,
    lo: int,
    hi: int,
    k: int,
    mask: int,
    m: int,
    ie: IntArray,
    picked: IntArray,
    i_lo: IntArray,
    i_hi: IntArray,
    i_min: IntArray,
) -> int:
    """The K best incoming edges of doubled positions ``[lo, hi)`` into ``picked``.

    K rounds of range-minimum-and-split (the left part of the interval split at the
    minimum replaces it, the right part is appended); returns the count. O(K^2).
    """
    n_int = 1
    i_lo[0] = lo
    i_hi[0] = hi
    i_min[0] = _rmq(table, floor_log2, lo, hi)
    n_pick = 0
    for t in range(k):
        best = 0
        for s in range(1, n_int):
            if i_min[s] < i_min[best]:
                best = s
        mv = i_min[best]
        if mv == SENT:
            break
        pos = mv & mask
        picked[n_pick] = ie[pos % m]
        n_pick += 1
        if t == k - 1:
            break
        lo_j = i_lo[best]
        hi_j = i_hi[best]
        # the left part replaces the interval, the right part is appended
        i_hi[best] = pos
        i_min[best] = _rmq(table, floor_log2, lo_j, pos)
        i_lo[n_int] = pos + 1
        i_hi[n_int] = hi_j
        i_min[n_int] = _rmq(table, floor_log2, pos + 1, hi_j)
        n_int += 1
    return n_pick


def _rmq_py(table: IntArray, floor_log2: IntArray, lo: int, hi: int) -> int:
    """Minimum of the doubled positions ``[lo, hi)`` (``SENT`` if empty)."""
    if hi <= lo:
        return SENT
    lev = floor_log2[hi - lo]
    x = table[lev, lo]
    y = table[lev, hi - (1 << lev)]
    return x if x < y else y  # type: ignore[no-any-return]


_rmq = _jit(_rmq_py, inline=True)
_k_best_in_range = _jit(_k_best_in_range_py, inline=True)


def _merge_small_py(
    key: IntArray,
    lenl: FloatArray,
    picked: IntArray,
    n_pick: int,
    k: int,
    c_e: IntArray,
    c_s: IntArray,
) -> int:
    """:func:`_merge_labels_py` for K <= 3: closed forms over the few candidate labels.

    ``better``: smaller key, or equal key and strictly shorter; full ties (equal key and
    length) go as the comparisons fall. O(1).
    """
    a = picked[0]
    ka0 = key[a, 0]
    if ka0 == BIG:
        return 0
    c_e[0] = a
    c_s[0] = 0
    if k == 1:
        return 1
    ka1 = key[a, 1]
    la1 = lenl[a, 1]
    if n_pick > 1:
        bb = picked[1]
        kb0 = key[bb, 0]
        lb0 = lenl[bb, 0]
    else:
        bb = -1
        kb0 = BIG
        lb0 = 0.0
    first = _better(ka1, la1, kb0, lb0)
    if first:
        e1, s1, k1 = a, 1, ka1
    else:
        e1, s1, k1 = bb, 0, kb0
    if k1 == BIG:
        return 1
    c_e[1] = e1
    c_s[1] = s1
    if k == 2:
        return 2
    if first:  # the better of a2 and b0
        ka2 = key[a, 2]
        la2 = lenl[a, 2]
        if _better(kb0, lb0, ka2, la2):
            e2, s2, k2 = bb, 0, kb0
        else:
            e2, s2, k2 = a, 2, ka2
    else:  # the best of a1, b1 and c0
        kb1 = key[bb, 1]
        lb1 = lenl[bb, 1]
        if n_pick > 2:
            cc = picked[2]
            kc0 = key[cc, 0]
            lc0 = lenl[cc, 0]
        else:
            cc = -1
            kc0 = BIG
            lc0 = 0.0
        if _better(kc0, lc0, kb1, lb1):
            e_bc, s_bc, k_bc, l_bc = cc, 0, kc0, lc0
        else:
            e_bc, s_bc, k_bc, l_bc = bb, 1, kb1, lb1
        if _better(k_bc, l_bc, ka1, la1):
            e2, s2, k2 = e_bc, s_bc, k_bc
        else:
            e2, s2, k2 = a, 1, ka1
    if k2 == BIG:
        return 2
    c_e[2] = e2
    c_s[2] = s2
    return 3


_merge_small = _jit(_merge_small_py, inline=True)


def _merge_rank_py(
    key: IntArray,
    lenl: FloatArray,
    picked: IntArray,
    n_pick: int,
    k: int,
    c_e: IntArray,
    c_s: IntArray,
    ptr: IntArray,
) -> int:
    """:func:`_merge_labels_py` for K > 3: a K-way merge by ``(key, length, edge index)``.

    ``ptr`` (scratch, ``n_pick``) holds each picked edge's next slot. O(K^2).
    """
    for t in range(n_pick):
        ptr[t] = 0
    for r in range(k):
        best = -1
        bk = BIG
        bl = 0.0
        be = 0
        # the best remaining label lies in one of the first r + 1 picked edges: each of
        # edges 0 .. t - 1 ranks its first label before edge t's, so if edge t held it, all
        # of them would already have given a label (t > r labels chosen)
        for t in range(min(n_pick, r + 1)):
            if ptr[t] >= k:
                continue
            e = picked[t]
            kk = key[e, ptr[t]]
            if kk == BIG:
                continue
            ll = lenl[e, ptr[t]]
            if best < 0 or _before(kk, ll, e, bk, bl, be):
                best = t
                bk = kk
                bl = ll
                be = e
        if best < 0:
            return r
        c_e[r] = be
        c_s[r] = ptr[best]
        ptr[best] += 1
    return k


_merge_rank = _jit(_merge_rank_py, inline=True)


def _merge_labels_py(
    key: IntArray,
    lenl: FloatArray,
    picked: IntArray,
    n_pick: int,
    k: int,
    c_e: IntArray,
    c_s: IntArray,
    ptr: IntArray,
) -> int:
    """The K best labels of the picked edges (best first) into ``c_e``/``c_s``; their count.

    ``picked[:n_pick]`` are ordered by their best label. K <= 3: the closed forms of
    :func:`_merge_small_py`; K > 3: the merge by node-wide rank of :func:`_merge_rank_py`.
    Labels with key ``BIG`` end the list.
    """
    if k <= 3:
        return _merge_small(key, lenl, picked, n_pick, k, c_e, c_s)  # type: ignore[no-any-return]
    return _merge_rank(key, lenl, picked, n_pick, k, c_e, c_s, ptr)  # type: ignore[no-any-return]


_merge_labels = _jit(_merge_labels_py, inline=True)


def _arrival_order_py(in_order: IntArray, in_ptr: IntArray, arr: FloatArray) -> IntArray:
    """``in_order`` with each node's incoming edges sorted by arrival azimuth.

    Per node a counting sort into ``n`` buckets of 360 / n deg, then an insertion sort of
    the nearly sorted result: O(n) for azimuths in [0, 360), correct for any values.
    """
    out = in_order.copy()
    n_nodes = in_ptr.size - 1
    max_in = 1
    for v in range(n_nodes):
        max_in = max(max_in, in_ptr[v + 1] - in_ptr[v])
    count = np.zeros(max_in + 1, dtype=np.int64)
    bucket = np.empty(max_in, dtype=np.int64)
    for v in range(n_nodes):
        i0 = in_ptr[v]
        i1 = in_ptr[v + 1]
        n = i1 - i0
        if n <= 1:
            continue
        if n > 16:
            scale = n / 360.0
            count[: n + 1] = 0
            for j in range(n):
                t = arr[in_order[i0 + j]] * scale
                b = 0 if not t > 0.0 else (n - 1 if t >= n - 1 else int(t))
                bucket[j] = b
                count[b + 1] += 1
            for b in range(n):
                count[b + 1] += count[b]
            for j in range(n):
                b = bucket[j]
                out[i0 + count[b]] = in_order[i0 + j]
                count[b] += 1
        for i in range(i0 + 1, i1):  # insertion sort (nearly sorted after the buckets)
            x = out[i]
            ax = arr[x]
            j = i - 1
            while j >= i0 and arr[out[j]] > ax:
                out[j + 1] = out[j]
                j -= 1
            out[j + 1] = x
    return out


_arrival_order = _jit(_arrival_order_py)
_dp_nodes = _jit(_dp_nodes_py)


def _remaining_length_bound_py(
    source: int,
    target: int,
    dst: IntArray,
    usable: BoolArray,
    length: FloatArray,
    out_ptr: IntArray,
    lb: FloatArray,
) -> None:
    lb[target] = 0.0
    for v in range(target - 1, source - 1, -1):
        best = np.inf
        for b in range(out_ptr[v], out_ptr[v + 1]):
            if usable[b]:
                via = length[b] + lb[dst[b]]
                if via < best:
                    best = via
        if out_ptr[v + 1] > out_ptr[v]:
            lb[v] = best


_remaining_length_bound = _jit(_remaining_length_bound_py)


# --------------------------------------------------------------------------------------------
# typed wrappers


def dp_nodes(
    problem: SearchProblem,
    v_begin: int,
    v_end: int,
    alpha: float,
    key: IntArray,
    lenl: FloatArray,
    pred: NDArray[np.signedinteger[Any]],
    prune: tuple[FloatArray, float] | None,
) -> None:
    """Compute (in place) the labels of the edges leaving nodes ``v_begin .. v_end - 1``.

    ``key``/``lenl``/``pred`` are the (E, K) label arrays (C-contiguous), the labels of the
    edges into these nodes already final; ``alpha`` the turn limit (deg).
    ``prune = (lb_m, max_length_m)`` first drops the labels at v longer than
    ``max_length_m - lb_m[v]`` (``lb_m`` a lower bound of the remaining length, m).
    """
    p = problem
    lb, limit = (np.zeros(1), math.inf) if prune is None else prune
    _dp_nodes(
        int(v_begin),
        int(v_end),
        int(key.shape[1]),
        int(p.target),
        p.dst,
        p.ekey,
        p.usable,
        p.length_m,
        p.azimuth_departure_deg,
        p.azimuth_arrival_deg,
        float(alpha),
        p.out_ptr,
        p.in_by_arrival,
        p.in_ptr,
        p.floor_log2,
        key,
        lenl,
        pred,
        lb,
        float(limit),
    )


def arrival_order(in_order: IntArray, in_ptr: IntArray, arr: FloatArray) -> IntArray:
    """``in_order`` with each node's incoming edges sorted by arrival azimuth; O(E log E)."""
    out: IntArray = _arrival_order(in_order, in_ptr, arr)
    return out


def remaining_length_bound(
    n_nodes: int,
    source: int,
    target: int,
    dst: IntArray,
    usable: BoolArray,
    length: FloatArray,
    out_ptr: IntArray,
) -> FloatArray:
    """Shortest usable-edge distance (m) from every node to ``target``, turns ignored; O(E)."""
    lb = np.full(n_nodes, np.inf)
    _remaining_length_bound(int(source), int(target), dst, usable, length, out_ptr, lb)
    return lb
