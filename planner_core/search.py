"""Exact turn-constrained k-best route search over edge states (paper section VI, made exact).

The paper labels *nodes* with their best incoming edge; that loses every route whose best
prefix to a node ends in a heading the next leg cannot turn from. This module labels *edges*
instead: the labels of edge ``j`` are the ``K`` best routes from the source that end with
``j``. The graph is a DAG whose topological order is the node index, so one pass over the
nodes in index order computes all labels, and negative edge costs are fine.

At a node ``v`` the feasible predecessors of an outgoing edge ``b`` are the incoming edges
whose arrival azimuth lies in the window ``[dep_b - alpha, dep_b + alpha]`` (modulo 360).
The incoming edges are sorted by arrival azimuth and doubled (shifted by 360 deg) so every
window is one contiguous index range; a sparse table of range minima over the edges' best
label ranks answers "the ``K`` best incoming edges in the window" by ``K`` rounds of
range-minimum-and-split, and the ``K`` best labels of the window are among the ``K`` labels
of those ``K`` edges. :func:`k_best_routes` runs this per-node propagation in a compiled
numba kernel (:mod:`planner_core._search_kernels`, called per chunk of nodes so the deadline
is checked between chunks; :func:`warm_up` compiles it at process start). The numpy version
(:func:`_run_dp_numpy`, vectorized inside a node, Python loops over nodes and the ``K``
ranks only) is kept as the reference the kernel is tested against, and runs
:func:`k_best_routes_quadratic`.

Ranking is lexicographic on ``(cost, number of edges, length)``. Edge costs are quantised to
integer multiples of :data:`COST_QUANTUM` (1e-9) before ranking so route costs add up
exactly; two routes whose quantised costs are equal are tied on cost (costs closer than about
``n_edges * 1e-9`` may tie) and the route with fewer edges, then the shorter one, ranks
first. (The quantum grows only if ``max |cost| * n_nodes`` would overflow the 60-bit keys.)
The key is additive, so the dynamic programme is exact for it. The reported
:attr:`RouteCandidate.cost` is the float sum of the unquantised edge costs.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _search_kernels as _kernels
from .errors import Deadline

__all__ = [
    "COST_QUANTUM",
    "DEFAULT_MAX_LABELS",
    "LABEL_BUDGET",
    "RouteCandidate",
    "SearchResult",
    "k_best_routes",
    "k_best_routes_quadratic",
    "turn_angle_deg",
    "warm_up",
]

#: Absolute cost resolution of the ranking: edge costs are rounded to multiples of this.
COST_QUANTUM: float = 1e-9

#: Default upper bound of the labels kept per edge when widening (length limit, diversity).
DEFAULT_MAX_LABELS: int = 16

#: Widening never makes ``n_edges * labels`` exceed this (about 20 bytes per label).
LABEL_BUDGET: int = 2**23

_BIG = np.int64(2**62)  # key of "no label"; valid keys are below 2**61 in magnitude
_SENT = np.int64(np.iinfo(np.int64).max)  # rank of "no label"
_FUTILITY_MIN_LABELS = 2**17  # below this many labels, widening never stops early
_BOUND_EPS_DEG = 1e-9  # arrivals this close to a window bound are checked with the formula

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RouteCandidate:
    """One route found by a search.

    Attributes
    ----------
    edges : ndarray of int64
        Edge indices in flight order.
    nodes : ndarray of int64
        Node indices, source first, target last (``len(edges) + 1`` entries).
    cost : float
        Sum of the edge costs (dimensionless, eq. 4 units).
    length_m : float
        Sum of the edge lengths (m).
    """

    edges: IntArray
    nodes: IntArray
    cost: float
    length_m: float


@dataclass(frozen=True, eq=False)
class SearchResult:
    """Ranked routes of a search.

    Attributes
    ----------
    routes : tuple of RouteCandidate
        Best first; empty when no feasible route exists (the caller raises).
    exhaustive : bool
        True when provably no better (or, with fewer than ``k`` routes, no other) feasible
        route was missed.
    labels_per_edge : int
        Labels per edge state in the final run (after widening).
    stats : dict
        Figures of the run: ``labels`` (labels created in the final run), ``runs``,
        ``widenings``, ``candidates_examined``, ``rejected_length``, ``rejected_share``...
    """

    routes: tuple[RouteCandidate, ...]
    exhaustive: bool
    labels_per_edge: int
    stats: dict[str, float | int] = field(default_factory=dict)


def turn_angle_deg(
    departure_deg: FloatArray | float, arrival_deg: FloatArray | float
) -> FloatArray:
    """Heading change between arriving and departing legs, ``|((dep - arr + 180) mod 360) - 180|``.

    Parameters
    ----------
    departure_deg, arrival_deg : array_like
        Departure azimuth of the next leg and arrival azimuth of the previous leg (deg);
        broadcast against each other.

    Returns
    -------
    ndarray of float64
        Turn angles in [0, 180] (deg). Complexity O(size).
    """
    diff = np.asarray(departure_deg, dtype=np.float64) - np.asarray(arrival_deg, dtype=np.float64)
    out: FloatArray = np.abs(np.remainder(diff + 180.0, 360.0) - 180.0)
    return out


# --------------------------------------------------------------------------------------------
# preparation


@dataclass(frozen=True, eq=False)
class _Prepared:
    n_nodes: int
    src: IntArray
    dst: IntArray
    cost: FloatArray
    ekey: IntArray  # (quantised cost << shift) + 1, 0 where the edge is unusable
    quantum: float  # cost resolution actually used
    shift: int  # low bits of a key holding the edge count
    usable: NDArray[np.bool_]
    length: FloatArray
    dep: FloatArray
    arr: FloatArray
    alpha: float
    source: int
    target: int
    out_ptr: IntArray  # edges of src v: out_ptr[v]:out_ptr[v + 1]
    in_order: IntArray  # edge indices grouped by dst
    in_ptr: IntArray  # edges into v: in_order[in_ptr[v]:in_ptr[v + 1]]
    floor_log2: IntArray  # floor(log2(i)) for i >= 1, -1 for i = 0
    cache: dict[str, Any] = field(default_factory=dict)  # derived arrays, computed once


def _prepare(
    *,
    n_nodes: int,
    src: ArrayLike,
    dst: ArrayLike,
    cost: ArrayLike,
    length_m: ArrayLike,
    azimuth_departure_deg: ArrayLike,
    azimuth_arrival_deg: ArrayLike,
    max_turn_deg: float,
    k: int,
    max_share: float,
    source: int,
    target: int | None,
) -> _Prepared:
    """Validate and convert the arrays; O(E) plus one O(E log E) sort by destination."""
    s = np.ascontiguousarray(src, dtype=np.int64).ravel()
    d = np.ascontiguousarray(dst, dtype=np.int64).ravel()
    c = np.ascontiguousarray(cost, dtype=np.float64).ravel()
    ln = np.ascontiguousarray(length_m, dtype=np.float64).ravel()
    dep = np.ascontiguousarray(azimuth_departure_deg, dtype=np.float64).ravel()
    arr = np.ascontiguousarray(azimuth_arrival_deg, dtype=np.float64).ravel()
    n_edges = s.size
    if any(a.size != n_edges for a in (d, c, ln, dep, arr)):
        raise ValueError("src, dst, cost, length_m and the azimuths must have the same length")
    if n_nodes < 1:
        raise ValueError("n_nodes must be >= 1")
    tgt = n_nodes - 1 if target is None else int(target)
    if not 0 <= source < tgt < n_nodes:
        raise ValueError(f"need 0 <= source < target < n_nodes, got {source}, {tgt}, {n_nodes}")
    if k < 1:
        raise ValueError("k must be >= 1")
    if not 0.0 < max_share <= 1.0:
        raise ValueError("max_share must be in (0, 1]")
    if not max_turn_deg >= 0.0:
        raise ValueError("max_turn_deg must be >= 0")
    if n_edges:
        if s.min() < 0 or d.max() >= n_nodes or not bool(np.all(s < d)):
            raise ValueError("every edge needs 0 <= src < dst < n_nodes")
        ds, dd = np.diff(s), np.diff(d)
        if not bool(np.all((ds > 0) | ((ds == 0) & (dd >= 0)))):
            raise ValueError("edges must be sorted by (src, dst)")
    if np.isnan(c).any() or np.isneginf(c).any():
        raise ValueError("cost must be finite or +inf")
    if (ln < 0).any() or not np.isfinite(ln).all():
        raise ValueError("length_m must be finite and >= 0")
    usable = np.isfinite(c)
    finite_c = np.where(usable, c, 0.0)
    shift = max(1, int(n_nodes).bit_length())  # low bits of a key hold the edge count
    budget = float(2 ** (60 - shift))  # |quantised route cost| stays below this
    max_abs = float(np.abs(finite_c).max()) if n_edges else 0.0
    quantum = max(COST_QUANTUM, max_abs * n_nodes / budget)
    ekey = np.rint(finite_c / quantum).astype(np.int64) * (1 << shift) + 1
    ekey[~usable] = 0
    out_ptr = np.searchsorted(s, np.arange(n_nodes + 1)).astype(np.int64)
    in_order = np.argsort(d, kind="stable").astype(np.int64)
    counts = np.bincount(d, minlength=n_nodes)
    in_ptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    max_in = int(counts.max()) if n_edges else 0
    lg = np.full(2 * max_in + 2, -1, dtype=np.int64)
    if lg.size > 1:
        lg[1:] = np.floor(np.log2(np.arange(1, lg.size))).astype(np.int64)
    return _Prepared(
        n_nodes=n_nodes,
        src=s,
        dst=d,
        cost=c,
        ekey=ekey,
        quantum=quantum,
        shift=shift,
        usable=usable,
        length=ln,
        dep=dep,
        arr=arr,
        alpha=float(max_turn_deg),
        source=int(source),
        target=tgt,
        out_ptr=out_ptr,
        in_order=in_order,
        in_ptr=in_ptr,
        floor_log2=lg,
    )


# --------------------------------------------------------------------------------------------
# per-node predecessor selection (the two interchangeable algorithms)

#: (arrival az of the live incoming edges (m,), rank of each one's best label (m,), departure
#: az of the outgoing edges (o,), alpha, K, floor_log2) -> (K, o) positions (into the m
#: incoming edges) of the K feasible incoming edges with the best first labels, best first,
#: -1 where fewer are feasible.
_Selector = Callable[[FloatArray, IntArray, FloatArray, float, int, IntArray], IntArray]


def _window_bounds(
    a_sorted: FloatArray, dep: FloatArray, alpha: float
) -> tuple[IntArray, IntArray]:
    """Index range ``[lo, hi)`` of feasible arrivals in the doubled sorted array.

    ``a_sorted`` (m,) ascending in [0, 360); the doubled array is ``a_sorted`` followed by
    ``a_sorted + 360``. Bounds come from ``searchsorted``; queries with an element within
    1e-9 deg of a bound are then corrected with the exact turn formula so that membership
    agrees with :func:`turn_angle_deg` at the window ends. O(o log m).
    """
    m = a_sorted.size
    o = dep.size
    if alpha >= 180.0:
        return np.zeros(o, dtype=np.int64), np.full(o, m, dtype=np.int64)
    doubled = np.concatenate((a_sorted, a_sorted + 360.0))
    centre = np.where(dep >= 180.0, dep, dep + 360.0)
    by_centre = np.argsort(centre)  # sorted needles make searchsorted several times faster
    c_sorted = centre.take(by_centre)
    # one search for the four needles bound -/+ 1e-9 of both bounds; where the two results
    # of a bound agree no arrival is within 1e-9 deg of it and rounding cannot matter
    needles = np.concatenate(
        (
            c_sorted - (alpha + _BOUND_EPS_DEG),
            c_sorted - (alpha - _BOUND_EPS_DEG),
            c_sorted + (alpha - _BOUND_EPS_DEG),
            c_sorted + (alpha + _BOUND_EPS_DEG),
        )
    )
    found = np.searchsorted(doubled, needles).reshape(4, o)
    lo = np.empty(o, dtype=np.int64)
    hi = np.empty(o, dtype=np.int64)
    lo[by_centre] = found[0]
    hi[by_centre] = found[3]
    close_sorted = (found[0] != found[1]) | (found[2] != found[3])
    if close_sorted.any():
        q = by_centre[close_sorted]
        lo_q, hi_q = _fix_bounds(a_sorted, dep[q], alpha, lo[q], hi[q])
        lo[q], hi[q] = lo_q, hi_q
    return lo, hi


def _fix_bounds(
    a_sorted: FloatArray, dep: FloatArray, alpha: float, lo: IntArray, hi: IntArray
) -> tuple[IntArray, IntArray]:
    """Move window bounds one element at a time until they agree with the turn formula."""
    m = a_sorted.size
    top = 2 * m - 1
    for _ in range(2 * m + 2):  # each round moves a bound; rounding shifts only a few
        idx = np.stack((lo - 1, lo, hi - 1, hi)).clip(0, top) % m
        ok = turn_angle_deg(dep, a_sorted[idx]) <= alpha  # (4, o)
        grow_lo = (lo > 0) & (hi - lo < m) & ok[0]
        shrink_lo = ~grow_lo & (lo < hi) & ~ok[1]
        grow_hi = (hi <= top) & (hi - lo < m) & ok[3]
        shrink_hi = ~grow_hi & (hi > lo) & ~ok[2]
        if not (grow_lo.any() or shrink_lo.any() or grow_hi.any() or shrink_hi.any()):
            break
        lo = lo - grow_lo + shrink_lo
        hi = np.clip(hi + grow_hi - shrink_hi, lo, lo + m)
    return lo, hi


def _select_window(
    a: FloatArray,
    r0: IntArray,
    dep: FloatArray,
    alpha: float,
    k: int,
    floor_log2: IntArray,
) -> IntArray:
    """K best feasible incoming edges per outgoing edge with a sparse table.

    Range minimum over the best-label ranks of the incoming edges sorted by arrival azimuth
    (doubled for the wrap), then ``k - 1`` rounds of "split the interval at the minimum".
    ``floor_log2[i]`` is floor(log2(i)) for i >= 1 and -1 for i = 0.
    Complexity O((m + o k) log m).
    """
    m = a.size
    o = dep.size
    srt = np.argsort(a)
    a_s = a[srt]
    r0 = r0[srt]
    lo, hi = _window_bounds(a_s, dep, alpha)
    n2 = 2 * m
    width = n2 + 1  # one padding column of _SENT
    span = int((hi - lo).max()) if o else 0
    if span <= 0:
        return np.full((k, o), -1, dtype=np.int64)
    n_lev = int(floor_log2[span]) + 1
    # table values: (rank << shift) | position in the doubled array, so a minimum names its
    # own position; rows 0..n_lev-1 hold minima of blocks of 2**row, the last row is all
    # _SENT (reached via level -1 for empty ranges)
    shift = n2.bit_length()
    mask = (1 << shift) - 1
    table = np.full((n_lev + 1, width), _SENT, dtype=np.int64)
    positions = np.arange(n2, dtype=np.int64)
    table[0, :n2] = (np.concatenate((r0, r0)) << shift) | positions
    for lev in range(1, n_lev):
        half = 1 << (lev - 1)
        w = n2 - (1 << lev) + 1
        np.minimum(table[lev - 1, :w], table[lev - 1, half : half + w], out=table[lev, :w])
    flat_table = table.ravel()
    pow2 = np.zeros(n_lev + 1, dtype=np.int64)  # pow2[-1] = 0 for empty ranges
    pow2[:n_lev] = np.int64(1) << np.arange(n_lev, dtype=np.int64)
    srt2 = np.full(mask + 1, -1, dtype=np.int64)  # doubled position -> incoming edge;
    srt2[:m] = srt  # the all-ones position (that of _SENT) maps to -1
    srt2[m:n2] = srt

    def rmq(lo_: IntArray, hi_: IntArray) -> IntArray:
        lev_ = floor_log2[hi_ - lo_]
        off = lev_ * width
        res: IntArray = np.minimum(
            flat_table.take(off + lo_), flat_table.take(off + hi_ - pow2.take(lev_))
        )
        return res

    first = rmq(lo, hi)
    if k == 1:
        return srt2.take(first & mask)[None, :]
    rows = np.arange(o, dtype=np.int64)
    # candidate intervals, slot-major (k, o): interval t of query q at t * o + q
    i_lo = np.zeros(k * o, dtype=np.int64)
    i_hi = np.zeros(k * o, dtype=np.int64)
    i_min = np.full((k, o), _SENT, dtype=np.int64)
    i_lo[:o], i_hi[:o], i_min[0] = lo, hi, first
    flat_min = i_min.ravel()
    picked = np.full((k, o), -1, dtype=np.int64)
    for t in range(k):
        if t:
            mv, slot = i_min[0], np.zeros(o, dtype=np.int64)
            for r in range(1, t + 1):  # argmin over the few slots, cheaper than axis-0 argmin
                better = i_min[r] < mv
                mv = np.where(better, i_min[r], mv)
                slot[better] = r
            j = slot * o + rows
        else:
            mv, j = first, rows
        good = mv != _SENT
        pos = mv & mask
        picked[t] = srt2.take(pos)
        if t == k - 1 or not good.any():
            break
        lo_j, hi_j = (lo, hi) if t == 0 else (i_lo.take(j), i_hi.take(j))
        pos = np.where(good, pos, lo_j)
        pos1 = np.minimum(pos + 1, hi_j)
        both = rmq(np.concatenate((lo_j, pos1)), np.concatenate((pos, hi_j)))
        if t == 0:
            i_min[0] = both[:o]
            i_hi[:o] = pos
        else:
            flat_min[j] = both[:o]
            i_hi[j] = pos
        nxt = slice((t + 1) * o, (t + 2) * o)
        i_lo[nxt] = pos1
        i_hi[nxt] = hi_j
        i_min[t + 1] = both[o:]
    return picked


def _k_best_of_picked(key: IntArray, length: FloatArray, picked: IntArray, k: int) -> IntArray:
    """The k best labels of the picked incoming edges, as flat label indices (o, k).

    ``key``/``length`` (m, k) are the incoming labels (rows sorted best first); ``picked``
    (k, o) the selected incoming edges, best first label first (-1 = none). The t-th picked
    edge can only contribute its first ``k - t`` labels (the earlier edges' best labels are
    all at least as good). Order is (key, length); closed forms for k <= 3,
    otherwise a k-way merge by rank. Returns ``m * k`` (a "no label" index) where fewer
    labels exist. Complexity O(o k^2) (plus O(m k log(m k)) for k > 3).
    """
    o = picked.shape[1]
    none = key.size
    if k > 3:
        return _merge_by_rank(key, length, picked, k)
    tri_t, tri_i = np.nonzero(np.add.outer(np.arange(k), np.arange(k)) < k)
    cand_edge = picked[tri_t]  # (c, o) with c = k (k + 1) / 2, in order (t, i)
    missing = cand_edge < 0
    idx = cand_edge * k + tri_i[:, None]  # negative where missing: wraps, masked below
    kx = key.ravel().take(idx)
    kx[missing] = _BIG
    idx[missing] = none
    if k == 1:
        return idx.T.copy()
    lx = length.ravel().take(idx.clip(0, none - 1))
    slot = {(int(t), int(i)): c for c, (t, i) in enumerate(zip(tri_t, tri_i, strict=True))}
    out = np.empty((o, k), dtype=np.int64)
    out[:, 0] = idx[0]
    a1, b0 = slot[0, 1], slot[1, 0]

    def better(x: int, y: int) -> NDArray[np.bool_]:
        res: NDArray[np.bool_] = kx[x] < kx[y]
        tie = kx[x] == kx[y]
        tie &= kx[x] != _BIG
        if tie.any():  # equal cost and edge count: the shorter first
            res |= tie & (lx[x] < lx[y])
        return res

    first = better(a1, b0)
    out[:, 1] = np.where(first, idx[a1], idx[b0])
    if k == 2:
        return out
    if k == 3:
        a2, b1, c0 = slot[0, 2], slot[1, 1], slot[2, 0]
        # after a1: the better of a2 and b0; after b0: the best of a1, b1 and c0
        x = np.where(better(b0, a2), idx[b0], idx[a2])
        y_bc = better(c0, b1)
        kx_bc, idx_bc = np.where(y_bc, kx[c0], kx[b1]), np.where(y_bc, idx[c0], idx[b1])
        lx_bc = np.where(y_bc, lx[c0], lx[b1])
        take_bc = (kx_bc < kx[a1]) | ((kx_bc == kx[a1]) & (kx_bc != _BIG) & (lx_bc < lx[a1]))
        y = np.where(take_bc, idx_bc, idx[a1])
        out[:, 2] = np.where(first, x, y)
        return out
    return out


def _merge_by_rank(key: IntArray, length: FloatArray, picked: IntArray, k: int) -> IntArray:
    """k-way merge of the picked edges' label lists by node-wide rank; k rounds over (o, k)."""
    o = picked.shape[1]
    none = key.size
    out = np.empty((o, k), dtype=np.int64)
    valid = np.flatnonzero(key.ravel() < _BIG)
    order = np.lexsort((length.ravel()[valid], key.ravel()[valid]))
    rank = np.full(none + 1, _SENT, dtype=np.int64)
    rank[valid[order]] = np.arange(valid.size, dtype=np.int64)
    edge = picked.T  # (o, k)
    ptr = np.zeros((o, k), dtype=np.int64)
    rows = np.arange(o)
    for r in range(k):
        head = np.where((edge >= 0) & (ptr < k), edge * k + np.minimum(ptr, k - 1), none)
        head_rank = rank.take(head)
        j = np.argmin(head_rank, axis=1)
        chosen = head[rows, j]
        out[:, r] = np.where(head_rank[rows, j] != _SENT, chosen, none)
        ptr[rows, j] += 1
    return out


def _select_quadratic(
    a: FloatArray,
    r0: IntArray,
    dep: FloatArray,
    alpha: float,
    k: int,
    floor_log2: IntArray,
) -> IntArray:
    """Reference selection evaluating the turn of every (incoming, outgoing) pair.

    Complexity O(o m) time and memory per node.
    """
    o = dep.size
    feasible = turn_angle_deg(dep[:, None], a[None, :]) <= alpha  # (o, m)
    by_best = np.argsort(r0, kind="stable")
    fs = feasible[:, by_best]
    count = np.cumsum(fs, axis=1)
    rows, cols = np.nonzero(fs & (count <= k))
    picked = np.full((k, o), -1, dtype=np.int64)
    picked[count[rows, cols] - 1, rows] = by_best[cols]
    return picked


# --------------------------------------------------------------------------------------------
# the dynamic programme over edge states


@dataclass(frozen=True, eq=False)
class _Labels:
    key: IntArray  # (E, K) route key (quantised cost << shift) + n_edges; _BIG = no label
    length: FloatArray  # (E, K) route length (m); garbage where the key is _BIG
    pred: NDArray[np.signedinteger[Any]]  # (E, K) previous label as edge * K + rank, -1 at source


#: (prepared problem, labels per edge K, deadline, prune) -> labels: one pass of the DP.
_RunDP = Callable[[_Prepared, int, Deadline | None, tuple[FloatArray, float] | None], _Labels]


def _rank_first_labels(key: IntArray, length: FloatArray) -> IntArray:
    """Rank of each incoming edge's best label by (key, length, position); O(m log m)."""
    order = np.argsort(key)
    s = key[order]
    if bool((s[1:] == s[:-1]).any()):
        order = np.lexsort((length, key))  # stable: ties keep the position order
    rank = np.empty(key.size, dtype=np.int64)
    rank[order] = np.arange(key.size, dtype=np.int64)
    return rank


def _run_dp_numpy(
    p: _Prepared,
    k: int,
    select: _Selector,
    deadline: Deadline | None,
    *,
    prune: tuple[FloatArray, float] | None = None,
) -> _Labels:
    """Labels of every edge reachable from the source; one pass over the nodes (numpy).

    The reference implementation of :func:`_run_dp_kernel` (same labels, ties included).

    Per node v: the live incoming edges (those holding a label), the rank of each one's
    best label, the selector's K best feasible incoming edges per outgoing edge, and the
    K best labels among those edges' labels, extended by the outgoing edge.

    ``prune = (lb_m, max_length_m)``: labels at v longer than ``max_length_m - lb_m[v]``
    (``lb_m`` a lower bound of the remaining length) are dropped before selection. That
    keeps only completable labels but is a heuristic: it no longer yields the exact K best
    routes per edge (a dropped label's slot goes to a worse one, but a kept long label can
    still crowd out a shorter one that only some continuations need).
    """
    n_edges = p.src.size
    lab = np.empty((n_edges, 2 * k), dtype=np.int64)
    lab[:, :k] = _BIG
    pred_dtype = np.int32 if n_edges * k < 2**31 else np.int64
    lp = np.full((n_edges, k), -1, dtype=pred_dtype)
    s0, s1 = int(p.out_ptr[p.source]), int(p.out_ptr[p.source + 1])
    lab[s0:s1, 0] = np.where(p.usable[s0:s1], p.ekey[s0:s1], _BIG)
    lab[s0:s1, k] = p.length[s0:s1].view(np.int64)
    for v in range(p.source + 1, p.target):
        if deadline is not None:
            deadline.check("search")
        o0, o1 = int(p.out_ptr[v]), int(p.out_ptr[v + 1])
        if o0 == o1:
            continue
        if p.dst[o1 - 1] > p.target:
            o1 = o0 + int(np.searchsorted(p.dst[o0:o1], p.target, side="right"))
        usable = p.usable[o0:o1]
        if not usable.any():
            continue
        in_e = p.in_order[p.in_ptr[v] : p.in_ptr[v + 1]]
        if prune is None:
            rows = lab.take(in_e, axis=0)
        else:
            rows = _drop_long_labels(lab, lp, in_e, k, float(prune[1] - prune[0][v]))
        live = rows[:, 0] < _BIG
        if not live.all():
            in_e = in_e[live]
            rows = rows[live]
        m = in_e.size
        if m == 0:
            continue
        f_key = np.ascontiguousarray(rows[:, :k])
        f_len = np.ascontiguousarray(rows[:, k:]).view(np.float64)
        r0 = _rank_first_labels(f_key[:, 0], f_len[:, 0])
        picked = select(p.arr.take(in_e), r0, p.dep[o0:o1], p.alpha, k, p.floor_log2)
        flat = _k_best_of_picked(f_key, f_len, picked, k)  # (o, K); m * K = none
        good = flat != m * k
        good &= usable[:, None]
        flat = np.where(good, flat, 0)
        new_key = f_key.ravel().take(flat)
        good &= new_key != _BIG
        out = lab[o0:o1]
        out[:, :k] = np.where(good, new_key + p.ekey[o0:o1, None], _BIG)
        out[:, k:] = (f_len.ravel().take(flat) + p.length[o0:o1, None]).view(np.int64)
        q = flat // k
        lp[o0:o1] = (in_e.take(q) - q) * k + flat
    return _Labels(key=lab[:, :k], length=lab[:, k:].view(np.float64), pred=lp)


#: Nodes are handed to the compiled kernel in chunks of about this many label operations
#: ((in + out degree) * K), so the deadline is checked every few milliseconds.
_CHUNK_WORK = 2**18


def _node_chunks(p: _Prepared, k: int) -> list[tuple[int, int]]:
    """Consecutive node ranges ``[v0, v1)`` of about :data:`_CHUNK_WORK` work each; O(N)."""
    first, stop = p.source + 1, p.target
    if stop <= first:
        return []
    work = (np.diff(p.in_ptr)[first:stop] + np.diff(p.out_ptr)[first:stop] + 1) * k
    cum = np.cumsum(work)
    n_chunks = max(1, math.ceil(int(cum[-1]) / _CHUNK_WORK))
    cuts = np.searchsorted(cum, np.arange(1, n_chunks) * (int(cum[-1]) / n_chunks))
    bounds = np.unique(np.concatenate(([0], cuts, [stop - first]))) + first
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds.tolist())]


def _run_dp_kernel(
    p: _Prepared,
    k: int,
    deadline: Deadline | None,
    prune: tuple[FloatArray, float] | None = None,
) -> _Labels:
    """:func:`_run_dp_numpy` with the sparse-table selector, compiled (same labels).

    The per-node work runs in :func:`planner_core._search_kernels.dp_nodes`, called per
    chunk of nodes; the deadline is checked before every chunk.
    """
    n_edges = p.src.size
    key = np.full((n_edges, k), _BIG, dtype=np.int64)
    length = np.zeros((n_edges, k), dtype=np.float64)
    pred_dtype = np.int32 if n_edges * k < 2**31 else np.int64
    pred = np.full((n_edges, k), -1, dtype=pred_dtype)
    s0, s1 = int(p.out_ptr[p.source]), int(p.out_ptr[p.source + 1])
    key[s0:s1, 0] = np.where(p.usable[s0:s1], p.ekey[s0:s1], _BIG)
    length[s0:s1, 0] = p.length[s0:s1]
    in_by_arr = p.cache.get("in_by_arr")
    if in_by_arr is None:
        in_by_arr = p.cache["in_by_arr"] = _kernels.arrival_order(p.in_order, p.in_ptr, p.arr)
    for v0, v1 in _node_chunks(p, k):
        if deadline is not None:
            deadline.check("search")
        _kernels.dp_nodes(
            v0,
            v1,
            k,
            p.target,
            p.dst,
            p.ekey,
            p.usable,
            p.length,
            p.dep,
            p.arr,
            p.alpha,
            p.out_ptr,
            in_by_arr,
            p.in_ptr,
            p.floor_log2,
            key,
            length,
            pred,
            prune,
        )
    return _Labels(key=key, length=length, pred=pred)


def _remaining_length_bound_kernel(p: _Prepared) -> FloatArray:
    """:func:`_remaining_length_bound`, compiled; O(E)."""
    return _kernels.remaining_length_bound(
        p.n_nodes, p.source, p.target, p.dst, p.usable, p.length, p.out_ptr
    )


def _numpy_dp(select: _Selector) -> _RunDP:
    """The numpy DP with the given selector as a :data:`_RunDP`."""

    def run(
        p: _Prepared, k: int, deadline: Deadline | None, prune: tuple[FloatArray, float] | None
    ) -> _Labels:
        return _run_dp_numpy(p, k, select, deadline, prune=prune)

    return run


def _drop_long_labels(
    lab: IntArray, pred: NDArray[np.signedinteger[Any]], in_e: IntArray, k: int, limit_m: float
) -> IntArray:
    """Invalidate the labels of edges ``in_e`` longer than ``limit_m`` and compact them.

    The compacted labels (and their predecessor links) are written back, so label indices
    stay consistent: only the labels of edges leaving ``dst(in_e)`` ever point at these
    labels, and those are computed afterwards. Returns the compacted rows; O(m k).
    """
    rows = lab.take(in_e, axis=0)
    too_long = rows[:, k:].view(np.float64) > limit_m
    too_long &= rows[:, :k] < _BIG
    if not too_long.any():
        return rows
    touched = np.flatnonzero(too_long.any(axis=1))
    sub = rows[touched]
    order = np.argsort(too_long[touched], axis=1, kind="stable")  # kept labels first
    keys = np.where(too_long[touched], _BIG, sub[:, :k])
    sub[:, :k] = np.take_along_axis(keys, order, axis=1)
    sub[:, k:] = np.take_along_axis(sub[:, k:], order, axis=1)
    rows[touched] = sub
    edges = in_e[touched]
    lab[edges] = sub
    pred[edges] = np.take_along_axis(pred[edges], order, axis=1)
    return rows


def _remaining_length_bound(p: _Prepared) -> FloatArray:
    """Shortest usable-edge distance (m) from every node to the target, turns ignored.

    One pass over the nodes in reverse order; O(E).
    """
    lb = np.full(p.n_nodes, np.inf)
    lb[p.target] = 0.0
    for v in range(p.target - 1, p.source - 1, -1):
        o0, o1 = int(p.out_ptr[v]), int(p.out_ptr[v + 1])
        if o0 == o1:
            continue
        via = p.length[o0:o1] + lb[p.dst[o0:o1]]
        via[~p.usable[o0:o1]] = np.inf
        lb[v] = via.min()
    return lb


def _trace(p: _Prepared, lab: _Labels, edge: int, rank: int) -> RouteCandidate:
    """Follow predecessor links from one label back to the source; O(route edges)."""
    edges: list[int] = []
    e, r = edge, rank
    k = lab.key.shape[1]
    while e >= 0:
        edges.append(e)
        prev = int(lab.pred[e, r])
        e, r = (prev // k, prev % k) if prev >= 0 else (-1, 0)
    arr_e = np.array(edges[::-1], dtype=np.int64)
    nodes = np.concatenate((p.src[arr_e[:1]], p.dst[arr_e])).astype(np.int64)
    return RouteCandidate(
        edges=arr_e,
        nodes=nodes,
        cost=float(np.sum(p.cost[arr_e])),
        length_m=float(np.sum(p.length[arr_e])),
    )


def _shared_fraction(route: RouteCandidate, other: RouteCandidate, length: FloatArray) -> float:
    """Length of the edges ``route`` shares with ``other`` over the length of ``route``."""
    common = np.intersect1d(route.edges, other.edges)
    if common.size == 0:
        return 0.0
    if route.length_m <= 0.0:
        return 1.0
    return float(np.sum(length[common])) / route.length_m


def _collect(
    p: _Prepared,
    lab: _Labels,
    *,
    k: int,
    labels: int,
    max_length_m: float,
    max_share: float,
    final: bool,
    stats: dict[str, float | int],
) -> tuple[list[RouteCandidate], bool, bool]:
    """Pick the routes from the labels at the target.

    Returns ``(routes, exhaustive, need_more)``. The sorted target labels are the exact
    prefix of the global route ranking up to the K-th label of the first *full* incoming
    edge (one holding ``labels`` labels: more routes may end with it); beyond that the list
    is only best effort, used when ``final``.
    """
    in_e = p.in_order[p.in_ptr[p.target] : p.in_ptr[p.target + 1]]
    in_e = in_e[lab.key[in_e, 0] < _BIG]
    f_key = lab.key[in_e].ravel()
    f_idx = np.flatnonzero(f_key < _BIG)
    order = np.lexsort((lab.length[in_e].ravel()[f_idx], f_key[f_idx]))
    cand = f_idx[order]  # flat indices (edge position * labels + rank), best first
    full = lab.key[in_e, labels - 1] < _BIG
    if full.any():
        position = np.empty(f_key.size, dtype=np.int64)
        position[cand] = np.arange(cand.size)
        last_full = np.flatnonzero(full) * labels + (labels - 1)
        exact_prefix = int(position[last_full].min()) + 1
    else:
        exact_prefix = cand.size
    complete = not bool(full.any())
    accepted: list[RouteCandidate] = []
    f_len = lab.length[in_e].ravel()
    examined = 0
    rejected_length = 0
    rejected_share = 0
    for i, fl in enumerate(cand.tolist()):
        if i >= exact_prefix and not final:
            break
        examined += 1
        if f_len[fl] > max_length_m:
            rejected_length += 1
            continue
        route = _trace(p, lab, int(in_e[fl // labels]), fl % labels)
        if max_share < 1.0 and any(
            _shared_fraction(route, better, p.length) > max_share for better in accepted
        ):
            rejected_share += 1
            continue
        accepted.append(route)
        if len(accepted) == k:
            break
    stats["candidates_examined"] = examined
    stats["rejected_length"] = rejected_length
    stats["rejected_share"] = rejected_share
    stats["exact_prefix"] = exact_prefix
    if cand.size:  # cost up to which the ranking is certainly complete
        stats["frontier_cost"] = float(
            (f_key[cand[min(exact_prefix, cand.size) - 1]] >> p.shift) * p.quantum
        )
    if len(accepted) == k:
        return accepted, examined <= exact_prefix, False
    if complete:
        return accepted, True, False
    return accepted, False, True


def _search(
    run_dp: _RunDP,
    length_bound: Callable[[_Prepared], FloatArray],
    *,
    n_nodes: int,
    src: ArrayLike,
    dst: ArrayLike,
    cost: ArrayLike,
    length_m: ArrayLike,
    azimuth_departure_deg: ArrayLike,
    azimuth_arrival_deg: ArrayLike,
    max_turn_deg: float,
    k: int,
    max_length_m: float,
    max_share: float,
    source: int,
    target: int | None,
    max_labels: int,
    deadline: Deadline | None,
) -> SearchResult:
    p = _prepare(
        n_nodes=n_nodes,
        src=src,
        dst=dst,
        cost=cost,
        length_m=length_m,
        azimuth_departure_deg=azimuth_departure_deg,
        azimuth_arrival_deg=azimuth_arrival_deg,
        max_turn_deg=max_turn_deg,
        k=k,
        max_share=max_share,
        source=source,
        target=target,
    )
    n_edges = max(int(p.src.size), 1)
    cap = max(k, min(int(max_labels), LABEL_BUDGET // n_edges))
    limited = math.isfinite(max_length_m)
    labels = k
    runs = 0
    pruned = False
    best_effort: tuple[int, list[RouteCandidate]] | None = None  # (labels, routes), pruned
    target_cost = math.inf  # k-th best-effort cost: what a certificate has to reach
    frontier_before: float | None = None

    def pruned_routes(n_labels: int) -> list[RouteCandidate]:
        lb = length_bound(p)
        plab = run_dp(p, n_labels, deadline, (lb, max_length_m))
        found, _, _ = _collect(
            p,
            plab,
            k=k,
            labels=n_labels,
            max_length_m=max_length_m,
            max_share=max_share,
            final=True,
            stats={},
        )
        return found

    while True:
        runs += 1
        lab = run_dp(p, labels, deadline, None)
        stats: dict[str, float | int] = {}
        routes, exhaustive, need_more = _collect(
            p,
            lab,
            k=k,
            labels=labels,
            max_length_m=max_length_m,
            max_share=max_share,
            final=False,
            stats=stats,
        )
        if not need_more:
            break
        give_up = labels >= cap
        if limited:
            if best_effort is None:  # cheap feasible answer first: labels that can finish
                best_effort = (labels, pruned_routes(labels))
                if len(best_effort[1]) == k:
                    target_cost = best_effort[1][-1].cost
            frontier = float(stats.get("frontier_cost", -math.inf))
            big = n_edges * labels >= _FUTILITY_MIN_LABELS  # small problems always widen
            if big and frontier_before is not None and math.isfinite(target_cost):
                # futility: even if each remaining doubling advanced the certified frontier
                # as much as the last one, it would not reach the best-effort cost
                left = max(1, math.ceil(math.log2(cap / labels)))
                if frontier + (frontier - frontier_before) * left < target_cost:
                    give_up = True
            frontier_before = frontier
        if give_up:
            exhaustive = False
            if limited:
                pruned = True
                assert best_effort is not None
                if best_effort[0] != labels:
                    best_effort = (labels, pruned_routes(labels))
                routes = best_effort[1]
            else:
                routes, _, _ = _collect(
                    p,
                    lab,
                    k=k,
                    labels=labels,
                    max_length_m=max_length_m,
                    max_share=max_share,
                    final=True,
                    stats=stats,
                )
            break
        labels = min(2 * labels, cap)
    stats["pruned_by_length"] = int(pruned)
    stats["runs"] = runs
    stats["widenings"] = runs - 1
    stats["labels"] = int(np.count_nonzero(lab.key < _BIG))
    stats["cost_quantum"] = p.quantum
    stats["edges"] = int(p.src.size)
    return SearchResult(
        routes=tuple(routes), exhaustive=exhaustive, labels_per_edge=labels, stats=stats
    )


def k_best_routes(
    *,
    n_nodes: int,
    src: ArrayLike,
    dst: ArrayLike,
    cost: ArrayLike,
    length_m: ArrayLike,
    azimuth_departure_deg: ArrayLike,
    azimuth_arrival_deg: ArrayLike,
    max_turn_deg: float,
    k: int,
    max_length_m: float = math.inf,
    max_share: float = 1.0,
    source: int = 0,
    target: int | None = None,
    max_labels: int = DEFAULT_MAX_LABELS,
    deadline: Deadline | None = None,
) -> SearchResult:
    """Exact k cheapest turn-feasible routes from ``source`` to ``target`` of a DAG.

    Labels edge states with their ``K`` best routes (``K = k`` first) in one pass over the
    nodes in index order; at each node the feasible predecessors of all outgoing edges are
    found with a sparse table over the incoming edges sorted by arrival azimuth (the window
    ``[dep - alpha, dep + alpha]`` wraps at 360 deg). Routes over ``max_length_m`` or
    violating ``max_share`` are skipped while walking the ranking; when that walk reaches
    the part of the ranking the ``K`` labels cannot certify, ``K`` is doubled (up to
    ``max_labels`` and :data:`LABEL_BUDGET` / E) and the pass repeated.

    With a binding length limit a best-effort answer is computed first, from labels that
    can still finish within the limit (a turn-free remaining-length bound prunes the rest);
    on problems of at least 2**17 labels widening stops early when the certified cost
    frontier, advancing as fast as in the last doubling, could not reach that answer's k-th
    cost within the remaining doublings. Uncertified answers (best effort, or the
    uncertified tail of the ranking for ``max_share``) come with ``exhaustive=False``.

    Ranking: lexicographic on (cost quantised to :data:`COST_QUANTUM` = 1e-9, number of
    edges, length), i.e. equal costs (to 1e-9) rank fewer waypoints first, then shorter.
    The quantum is coarser only when ``max |cost| * n_nodes`` would not fit the integer
    keys (about 1e6 for 2,000 nodes; e.g. costs in metres); ``stats["cost_quantum"]``
    reports the one used.

    Complexity: O(E K log E) time and O(E K) memory per pass (K = labels per edge; about
    64 bytes per edge for K = 3).

    Parameters
    ----------
    n_nodes : int
        Number of nodes N; node indices are a topological order.
    src, dst : array_like of int, shape (E,)
        Edge endpoints, ``src < dst``, sorted by ``(src, dst)``.
    cost : array_like of float, shape (E,)
        Edge costs, possibly negative; ``+inf`` marks an unusable edge.
    length_m : array_like of float, shape (E,)
        Edge lengths (m), >= 0.
    azimuth_departure_deg, azimuth_arrival_deg : array_like of float, shape (E,)
        Direction of travel leaving ``src`` / arriving at ``dst`` (deg clockwise from north).
    max_turn_deg : float
        Largest allowed turn at an intermediate node (deg); >= 180 means unconstrained.
    k : int
        Number of routes wanted (>= 1).
    max_length_m : float, optional
        Routes longer than this (m) are dropped.
    max_share : float, optional
        In (0, 1]; a route is returned only if at most this fraction of its length is shared
        with each better-ranked returned route.
    source, target : int, optional
        Start and end node; ``target`` defaults to ``n_nodes - 1``.
    max_labels : int, optional
        Upper bound of the labels per edge when widening for the length limit or diversity.
    deadline : Deadline, optional
        Checked between chunks of nodes (a few milliseconds of work each; phase
        ``"search"``).

    Returns
    -------
    SearchResult
        Ranked routes; empty when none is feasible.
    """
    return _search(
        _run_dp_kernel,
        _remaining_length_bound_kernel,
        n_nodes=n_nodes,
        src=src,
        dst=dst,
        cost=cost,
        length_m=length_m,
        azimuth_departure_deg=azimuth_departure_deg,
        azimuth_arrival_deg=azimuth_arrival_deg,
        max_turn_deg=max_turn_deg,
        k=k,
        max_length_m=max_length_m,
        max_share=max_share,
        source=source,
        target=target,
        max_labels=max_labels,
        deadline=deadline,
    )


def k_best_routes_quadratic(
    *,
    n_nodes: int,
    src: ArrayLike,
    dst: ArrayLike,
    cost: ArrayLike,
    length_m: ArrayLike,
    azimuth_departure_deg: ArrayLike,
    azimuth_arrival_deg: ArrayLike,
    max_turn_deg: float,
    k: int,
    max_length_m: float = math.inf,
    max_share: float = 1.0,
    source: int = 0,
    target: int | None = None,
    max_labels: int = DEFAULT_MAX_LABELS,
    deadline: Deadline | None = None,
) -> SearchResult:
    """Reference implementation of :func:`k_best_routes` paying |in| x |out| per node.

    Same dynamic programme and result; the feasible predecessors of every outgoing edge are
    found by evaluating the turn of every (incoming, outgoing) pair with numpy broadcasting.
    Used as the benchmark baseline and as a second oracle in the tests.

    Complexity: O(sum over nodes of |in| |out|) time, O(max |in| |out|) extra memory.

    Parameters
    ----------
    n_nodes : int
        Number of nodes N; node indices are a topological order.
    src, dst : array_like of int, shape (E,)
        Edge endpoints, ``src < dst``, sorted by ``(src, dst)``.
    cost : array_like of float, shape (E,)
        Edge costs, possibly negative; ``+inf`` marks an unusable edge.
    length_m : array_like of float, shape (E,)
        Edge lengths (m), >= 0.
    azimuth_departure_deg, azimuth_arrival_deg : array_like of float, shape (E,)
        Direction of travel leaving ``src`` / arriving at ``dst`` (deg clockwise from north).
    max_turn_deg : float
        Largest allowed turn at an intermediate node (deg); >= 180 means unconstrained.
    k : int
        Number of routes wanted (>= 1).
    max_length_m : float, optional
        Routes longer than this (m) are dropped.
    max_share : float, optional
        In (0, 1]; a route is returned only if at most this fraction of its length is shared
        with each better-ranked returned route.
    source, target : int, optional
        Start and end node; ``target`` defaults to ``n_nodes - 1``.
    max_labels : int, optional
        Upper bound of the labels per edge when widening for the length limit or diversity.
    deadline : Deadline, optional
        Checked once per node (phase ``"search"``).

    Returns
    -------
    SearchResult
        Ranked routes; empty when none is feasible.
    """
    return _search(
        _numpy_dp(_select_quadratic),
        _remaining_length_bound,
        n_nodes=n_nodes,
        src=src,
        dst=dst,
        cost=cost,
        length_m=length_m,
        azimuth_departure_deg=azimuth_departure_deg,
        azimuth_arrival_deg=azimuth_arrival_deg,
        max_turn_deg=max_turn_deg,
        k=k,
        max_length_m=max_length_m,
        max_share=max_share,
        source=source,
        target=target,
        max_labels=max_labels,
        deadline=deadline,
    )


def warm_up() -> float:
    """Compile the search kernels (or load them from numba's disk cache) on a tiny graph.

    Call once at process start (the planner workers do) so that no request pays for the
    compilation (several seconds; about 0.1 s to load from the cache, see
    :mod:`planner_core._search_kernels` for ``NUMBA_CACHE_DIR``). Never raises: on failure
    the first search compiles instead.

    Returns
    -------
    float
        Seconds spent (``nan`` if the warm-up failed).
    """
    t0 = time.perf_counter()
    try:
        p = _prepare(
            n_nodes=4,
            src=[0, 0, 1, 1, 2],
            dst=[1, 2, 2, 3, 3],
            cost=[0.5, 1.0, 0.25, 1.0, 0.5],
            length_m=[1.0, 2.0, 1.0, 3.0, 1.0],
            azimuth_departure_deg=[0.0, 10.0, 350.0, 20.0, 0.0],
            azimuth_arrival_deg=[0.0, 10.0, 350.0, 20.0, 0.0],
            max_turn_deg=30.0,
            k=2,
            max_share=1.0,
            source=0,
            target=None,
        )
        lb = _remaining_length_bound_kernel(p)
        _run_dp_kernel(p, 2, None)
        _run_dp_kernel(p, 4, None, (lb, 4.0))
    except Exception:  # pragma: no cover - a broken numba install: compile on first use
        return math.nan
    return time.perf_counter() - t0
