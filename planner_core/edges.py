"""Sorted node order, forward candidate edges and their no-go feasibility (III.B and IV).

Nodes are sorted by geodesic distance from a reference point behind I (on the geodesic
F->I extended, ``max_range_m`` from F); I comes first and F last. Every node is a candidate
for connection to every node after it; a leg is kept unless it crosses the *interior* of the
merged expanded no-go zones (touching the boundary is allowed).

Feasibility is vectorized (no Python loop over edges): candidate pairs are generated in
chunks of rows; per chunk, a bounding-box prefilter against each merged part, then the side
of every part vertex relative to each leg's line, then the remaining orientation tests of
the (leg, segment) pairs whose segment straddles the leg's line. A leg properly crossing a
boundary segment (all four orientations clear of a 1 um tolerance) is infeasible. A leg with
no crossing and no near
contact lies entirely outside, because its endpoints are outside (nodes inside were removed,
start/end inside are errors). The rare legs with a near contact (through a vertex, along the
boundary, endpoint on it) are decided exactly by GEOS (interior/interior ``relate``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from .errors import Deadline
from .geodesy import geodesic_forward, geodesic_inverse
from .zones import ExpandedZones

__all__ = [
    "CONTACT_TOLERANCE_M",
    "EdgeSet",
    "build_edges",
    "candidate_pairs",
    "feasible_pairs",
    "feasible_pairs_reference",
    "reference_point",
    "sort_order",
]

#: Distance (m, plane) below which a vertex counts as touching a leg (exact test follows).
CONTACT_TOLERANCE_M = 1e-6

#: Candidate pairs per chunk of the reference test (bounds temporary memory).
_CHUNK_PAIRS = 1 << 15

#: Pair-matrix elements (source rows x target columns) per block of :func:`feasible_pairs`.
_BLOCK_ELEMS = 1 << 15

#: Angular margin (rad) of the wedge certificates, far above their rounding error.
_WEDGE_EPS = 1e-8

#: Relative and absolute (m) margins of the distance certificates.
_DIST_REL = 1e-9
_DIST_ABS_M = 1e-6


@dataclass(frozen=True, eq=False)
class EdgeSet:
    """Feasible forward edges of a sorted node set.

    Attributes
    ----------
    src, dst : ndarray of int64, shape (E,)
        ``src < dst``, sorted by ``(src, dst)``.
    length_m : ndarray, shape (E,)
        Geodesic length (m).
    azimuth_departure_deg, azimuth_arrival_deg : ndarray, shape (E,)
        Direction of travel leaving ``src`` and arriving at ``dst`` (deg, [0, 360)).
    candidate_edges : int
        ``N (N - 1) / 2`` forward pairs considered.
    exact_checks : int
        Legs decided by the exact GEOS fallback (near contacts).
    """

    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    length_m: NDArray[np.float64]
    azimuth_departure_deg: NDArray[np.float64]
    azimuth_arrival_deg: NDArray[np.float64]
    candidate_edges: int
    exact_checks: int = 0


def reference_point(
    start: tuple[float, float], end: tuple[float, float], max_range_m: float
) -> tuple[float, float]:
    """Point on the geodesic F->I extended beyond I, ``max_range_m`` from F. O(1)."""
    dep, _, _ = geodesic_inverse(end[0], end[1], start[0], start[1])
    lon, lat = geodesic_forward(end[0], end[1], dep, max_range_m)
    return float(lon[0]), float(lat[0])


def sort_order(
    lonlat: NDArray[np.float64],
    start: tuple[float, float],
    end: tuple[float, float],
    max_range_m: float,
) -> NDArray[np.int64]:
    """Permutation putting nodes in the paper's order.

    ``lonlat[0]`` must be I and ``lonlat[-1]`` F; the others are sorted (stably) by
    geodesic distance from :func:`reference_point`. Complexity O(N log N).
    """
    n = lonlat.shape[0]
    if n <= 2:
        return np.arange(n, dtype=np.int64)
    rlon, rlat = reference_point(start, end, max_range_m)
    _, _, dist = geodesic_inverse(rlon, rlat, lonlat[1:-1, 0], lonlat[1:-1, 1])
    middle = np.argsort(dist, kind="stable").astype(np.int64) + 1
    return np.concatenate([[0], middle, [n - 1]]).astype(np.int64)


def candidate_pairs(n: int, row_start: int, row_stop: int) -> tuple[NDArray[np.int64], ...]:
    """All forward pairs ``(i, j)``, ``row_start <= i < row_stop``, ``i < j < n``.

    Returned in ``(i, j)`` lexicographic order. Complexity O(pairs).
    """
    rows = np.arange(row_start, row_stop, dtype=np.int64)
    counts = n - 1 - rows
    total = int(counts.sum())
    i = np.repeat(rows, counts)
    starts = np.cumsum(counts) - counts
    j = np.arange(total, dtype=np.int64) - np.repeat(starts, counts) + i + 1
    return i, j


def _row_blocks(n: int, chunk: int) -> list[tuple[int, int]]:
    counts = n - 1 - np.arange(n, dtype=np.int64)
    cum = np.cumsum(counts)
    blocks = []
    r0 = 0
    done = 0
    while r0 < n - 1:
        r1 = int(np.searchsorted(cum, done + chunk, side="right"))
        r1 = min(max(r1, r0 + 1), n - 1)
        blocks.append((r0, r1))
        done = int(cum[r1 - 1])
        r0 = r1
    return blocks


def _part_crossings(
    p: NDArray[np.float64],
    d: NDArray[np.float64],
    tol: NDArray[np.float64],
    zones: ExpandedZones,
    part: int,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(proper crossing, near contact) flags of legs ``p -> p + d`` against one merged part.

    The side of every part vertex relative to each leg's line (one cross product per leg and
    vertex, shared by the two segments meeting there; ``tol`` is the leg's tolerance, its
    length times :data:`CONTACT_TOLERANCE_M`); only segments whose endpoints are not
    strictly on one side get the second pair of orientation tests, on compressed 1-D arrays.
    Complexity O(legs * V_part + straddling pairs).
    """
    n = p.shape[0]
    blocked = np.zeros(n, dtype=bool)
    contact = np.zeros(n, dtype=bool)
    v0, v1 = zones.part_vertex_offsets[part], zones.part_vertex_offsets[part + 1]
    s0, s1 = zones.part_segment_offsets[part], zones.part_segment_offsets[part + 1]
    verts = zones.ring_xy[v0:v1]
    # side of each vertex w.r.t. each leg line: +1 left, -1 right, 0 within tolerance
    ov = d[:, 0:1] * (verts[None, :, 1] - p[:, 1:2]) - d[:, 1:2] * (verts[None, :, 0] - p[:, 0:1])
    t = tol[:, None]
    side = (ov > t).astype(np.int8) - (ov < -t).astype(np.int8)
    m12 = side[:, zones.seg_v0[s0:s1]] * side[:, zones.seg_v1[s0:s1]]
    ci, si = np.nonzero(m12 <= 0)
    if ci.shape[0] == 0:
        return blocked, contact
    m = m12[ci, si]
    si = si + s0
    a = zones.seg_a[si]
    e = zones.seg_b[si] - a
    pp = p[ci]
    dd = d[ci]
    apx = pp[:, 0] - a[:, 0]
    apy = pp[:, 1] - a[:, 1]
    o3 = e[:, 0] * apy - e[:, 1] * apx
    o4 = o3 + e[:, 0] * dd[:, 1] - e[:, 1] * dd[:, 0]
    etol = np.hypot(e[:, 0], e[:, 1]) * CONTACT_TOLERANCE_M
    s3 = (o3 > etol).astype(np.int8) - (o3 < -etol).astype(np.int8)
    s4 = (o4 > etol).astype(np.int8) - (o4 < -etol).astype(np.int8)
    m34 = s3 * s4
    proper = (m < 0) & (m34 < 0)
    touch = (m34 <= 0) & ~proper
    blocked[ci[proper]] = True
    contact[ci[touch]] = True
    return blocked, contact


def _blocked_in_chunk(
    p: NDArray[np.float64], q: NDArray[np.float64], zones: ExpandedZones
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(proper crossing, near contact) flags of legs p->q against the merged boundary.

    The reference segment test (no wedge certificates): per merged part, an exact
    bounding-box and box-corner prefilter, then :func:`_part_crossings`. O(legs * V).
    """
    n = p.shape[0]
    blocked = np.zeros(n, dtype=bool)
    contact = np.zeros(n, dtype=bool)
    xmin = np.minimum(p[:, 0], q[:, 0])
    xmax = np.maximum(p[:, 0], q[:, 0])
    ymin = np.minimum(p[:, 1], q[:, 1])
    ymax = np.maximum(p[:, 1], q[:, 1])
    d_all = q - p
    tol_all = np.hypot(d_all[:, 0], d_all[:, 1]) * CONTACT_TOLERANCE_M
    for part in range(zones.part_bounds.shape[0]):
        b = zones.part_bounds[part]
        sel = np.nonzero((xmax >= b[0]) & (xmin <= b[2]) & (ymax >= b[1]) & (ymin <= b[3]))[0]
        if sel.shape[0] == 0:
            continue
        # exact segment-vs-box: drop legs whose line leaves all four box corners on one side
        ps, d = p[sel], d_all[sel]
        corners = np.array([[b[0], b[1]], [b[2], b[1]], [b[0], b[3]], [b[2], b[3]]])
        oc = d[:, 0:1] * (corners[None, :, 1] - ps[:, 1:2]) - d[:, 1:2] * (
            corners[None, :, 0] - ps[:, 0:1]
        )
        keep = ~((oc > 0).all(axis=1) | (oc < 0).all(axis=1))
        sel = sel[keep]
        if sel.shape[0] == 0:
            continue
        bl, co = _part_crossings(p[sel], d_all[sel], tol_all[sel], zones, part)
        blocked[sel[bl]] = True
        contact[sel[co]] = True
    return blocked, contact


def feasible_pairs_reference(
    xy: NDArray[np.float64], zones: ExpandedZones
) -> tuple[NDArray[np.int64], NDArray[np.int64], int, int]:
    """:func:`feasible_pairs` by the plain segment test of every leg (no certificates).

    Same contract and result; kept as an independent check of the fast path.
    Complexity O(N^2 * V).
    """
    n = xy.shape[0]
    candidates = n * (n - 1) // 2
    if n < 2:
        e = np.zeros(0, dtype=np.int64)
        return e, e, candidates, 0
    srcs: list[NDArray[np.int64]] = []
    dsts: list[NDArray[np.int64]] = []
    exact = 0
    for r0, r1 in _row_blocks(n, _CHUNK_PAIRS):
        i, j = candidate_pairs(n, r0, r1)
        if zones.is_empty:
            srcs.append(i)
            dsts.append(j)
            continue
        p, q = xy[i], xy[j]
        blocked, contact = _blocked_in_chunk(p, q, zones)
        unsure = np.nonzero(contact & ~blocked)[0]
        if unsure.shape[0]:
            exact += int(unsure.shape[0])
            coords = np.stack([p[unsure], q[unsure]], axis=1)
            lines = shapely.linestrings(coords)
            blocked[unsure] = shapely.relate_pattern(lines, zones.merged, "T********")
        ok = ~blocked
        srcs.append(i[ok])
        dsts.append(j[ok])
    return np.concatenate(srcs), np.concatenate(dsts), candidates, exact


@dataclass(frozen=True, eq=False)
class _Wedges:
    """Per-(part, node) certificates for legs leaving a node; arrays of shape (P, N).

    ``a``/``b``: unit vectors towards the clockwise-most and counter-clockwise-most vertex
    of the part seen from the node (zero when the node is not clearly outside the part's
    convex hull). ``near2``: legs with squared length below it cannot reach the part.
    ``far2``: legs strictly inside the wedge with squared length above it cross the part's
    interior. ``delta``: absolute rounding allowance (m) of a leg's cross products.
    """

    ax: NDArray[np.float64]
    ay: NDArray[np.float64]
    bx: NDArray[np.float64]
    by: NDArray[np.float64]
    near2: NDArray[np.float64]
    far2: NDArray[np.float64]
    delta: float


def _part_wedges(xy: NDArray[np.float64], zones: ExpandedZones) -> _Wedges:
    """Angular wedge, nearest and farthest distance of every merged part from every node.

    A node sees part ``k`` (its vertices, hence its convex hull) within the wedge between
    two tangent directions; when that wedge is narrower than a half-turn (by a margin) the
    node is outside the hull. Then a leg whose direction is outside the wedge misses the
    part, and a leg strictly inside the wedge that ends beyond the farthest vertex crosses
    the whole hull and so the part's (connected) interior: the line has part vertices
    strictly on both sides. A leg shorter than the node's distance to the part's boundary
    misses it (nodes in the interior get no distance certificate). Margins
    (:data:`_WEDGE_EPS`, :data:`_DIST_REL`, :data:`_DIST_ABS_M`, a guard distance to the
    vertices) dominate the rounding errors. Complexity O(N * V).
    """
    n = xy.shape[0]
    n_parts = int(zones.part_bounds.shape[0])
    shape = (n_parts, n)
    ax, ay, bx, by = (np.zeros(shape) for _ in range(4))
    near2 = np.zeros(shape)
    far2 = np.full(shape, np.inf)
    scale = max(float(np.max(np.abs(xy))), float(np.max(np.abs(zones.ring_xy))), 1.0)
    guard = 0.25 + 1e-6 * scale
    delta = 16.0 * float(np.spacing(scale))
    inside = zones.contains_xy(xy)
    px = xy[:, 0:1]
    py = xy[:, 1:2]
    rows = np.arange(n)
    for k in range(n_parts):
        v0, v1 = zones.part_vertex_offsets[k], zones.part_vertex_offsets[k + 1]
        s0, s1 = zones.part_segment_offsets[k], zones.part_segment_offsets[k + 1]
        verts = zones.ring_xy[v0:v1]
        dvx = verts[None, :, 0] - px
        dvy = verts[None, :, 1] - py
        dist = np.hypot(dvx, dvy)
        centre = verts.mean(axis=0)
        theta_c = np.arctan2(centre[1] - py, centre[0] - px)
        rel = np.arctan2(dvy, dvx) - theta_c
        rel = (rel + np.pi) % (2.0 * np.pi) - np.pi
        lo = np.argmin(rel, axis=1)
        hi = np.argmax(rel, axis=1)
        width = rel[rows, hi] - rel[rows, lo]
        ok = (width < np.pi - 1e-6) & (dist.min(axis=1) >= guard)
        okf = ok.astype(np.float64)
        dl = np.maximum(dist[rows, lo], guard)  # rows below the guard have no wedge
        dh = np.maximum(dist[rows, hi], guard)
        ax[k] = dvx[rows, lo] / dl * okf
        ay[k] = dvy[rows, lo] / dl * okf
        bx[k] = dvx[rows, hi] / dh * okf
        by[k] = dvy[rows, hi] / dh * okf
        far = dist.max(axis=1) * (1.0 + _DIST_REL) + _DIST_ABS_M
        far2[k] = np.where(ok, far * far, np.inf)
        # distance to the part's boundary segments
        a = zones.seg_a[s0:s1]
        e = zones.seg_b[s0:s1] - a
        apx = px - a[None, :, 0]
        apy = py - a[None, :, 1]
        ee = np.maximum(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1], 1e-300)
        t = np.clip((apx * e[None, :, 0] + apy * e[None, :, 1]) / ee, 0.0, 1.0)
        dseg = np.hypot(apx - t * e[None, :, 0], apy - t * e[None, :, 1]).min(axis=1)
        near = np.maximum(dseg * (1.0 - _DIST_REL) - _DIST_ABS_M, 0.0)
        near2[k] = np.where(inside, 0.0, near * near)
    return _Wedges(ax, ay, bx, by, near2, far2, delta)


def feasible_pairs(
    xy: NDArray[np.float64], zones: ExpandedZones, *, deadline: Deadline | None = None
) -> tuple[NDArray[np.int64], NDArray[np.int64], int, int]:
    """Forward pairs whose straight plane leg does not cross the expanded zones' interior.

    Parameters
    ----------
    xy : ndarray, shape (N, 2)
        Sorted node positions in the local plane (m); none in the zones' interior.
    zones : ExpandedZones
    deadline : Deadline, optional
        Checked between blocks.

    Returns
    -------
    src, dst : ndarray of int64
        Feasible pairs, ``src < dst``, sorted by ``(src, dst)``.
    candidates : int
        ``N (N - 1) / 2``.
    exact_checks : int
        Legs sent to the exact GEOS fallback.

    Notes
    -----
    The pair matrix is processed in blocks of source rows (all later nodes as columns).
    Per merged part, the certificates of :func:`_part_wedges` decide most (leg, part)
    pairs with a few array operations: clear (outside the wedge or shorter than the
    distance to the part) or blocked (inside the wedge and longer than the farthest
    vertex). Only the undecided ones get the segment test :func:`_part_crossings`, and legs
    left with a near contact the exact GEOS test. Complexity O(N^2 * P) array work plus
    O(u * V) for the u undecided (leg, part) pairs; memory O(block).
    """
    n = xy.shape[0]
    candidates = n * (n - 1) // 2
    if n < 2:
        e = np.zeros(0, dtype=np.int64)
        return e, e, candidates, 0
    if zones.is_empty:
        if deadline is not None:
            deadline.check("edges")
        i, j = candidate_pairs(n, 0, n - 1)
        return i, j, candidates, 0
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    w = _part_wedges(xy, zones)
    xs = np.ascontiguousarray(xy[:, 0])
    ys = np.ascontiguousarray(xy[:, 1])
    n_parts = int(zones.part_bounds.shape[0])
    groups = [range(g, min(g + 8, n_parts)) for g in range(0, n_parts, 8)]
    srcs: list[NDArray[np.int64]] = []
    dsts: list[NDArray[np.int64]] = []
    exact = 0
    r0 = 0
    while r0 < n - 1:
        if deadline is not None:
            deadline.check("edges")
        c0 = r0 + 1
        cols = n - c0
        r1 = min(n - 1, r0 + max(1, _BLOCK_ELEMS // cols))
        rows = r1 - r0
        # column ci is node c0 + ci: a forward pair needs ci >= ri
        forward = np.triu(np.ones((rows, min(rows, cols)), dtype=np.uint8))
        dx = xs[None, c0:] - xs[r0:r1, None]
        dy = ys[None, c0:] - ys[r0:r1, None]
        r2 = dx * dx
        r2 += dy * dy
        tol = np.sqrt(r2)
        tol *= _WEDGE_EPS
        tol += w.delta
        ntol = -tol
        blocked = np.zeros((rows, cols), dtype=bool)
        c1 = np.empty((rows, cols))
        c2 = np.empty((rows, cols))
        tmp = np.empty((rows, cols))
        clear = np.empty((rows, cols), dtype=bool)
        hit = np.empty((rows, cols), dtype=bool)
        flag = np.empty((rows, cols), dtype=np.uint8)
        codes: list[NDArray[np.uint8]] = []
        # stage 1: the source node's certificates, on the whole block
        for group in groups:
            code = np.zeros((rows, cols), dtype=np.uint8)
            for bit, k in enumerate(group):
                np.multiply(dy, w.ax[k, r0:r1, None], out=c1)
                np.multiply(dx, w.ay[k, r0:r1, None], out=tmp)
                c1 -= tmp
                np.multiply(dx, w.by[k, r0:r1, None], out=c2)
                np.multiply(dy, w.bx[k, r0:r1, None], out=tmp)
                c2 -= tmp
                np.minimum(c1, c2, out=c1)
                np.less(c1, ntol, out=clear)
                clear |= r2 < w.near2[k, r0:r1, None]
                np.greater(c1, tol, out=hit)
                hit &= r2 > w.far2[k, r0:r1, None]
                blocked |= hit
                clear |= hit
                np.logical_not(clear, out=clear)
                np.left_shift(clear.view(np.uint8), bit, out=flag)
                code |= flag
            codes.append(code)
        open_ = np.logical_not(blocked).view(np.uint8)
        contact = np.zeros((rows, cols), dtype=bool)
        any_contact = False
        for group, code in zip(groups, codes, strict=True):
            code *= open_
            code[:, : forward.shape[1]] *= forward
            flat = np.flatnonzero(code)
            if flat.shape[0] == 0:
                continue
            item_code = code.ravel()[flat]
            for bit, k in enumerate(group):
                sel = flat[(item_code & (1 << bit)) != 0]
                if sel.shape[0] == 0:
                    continue
                ri, ci = np.divmod(sel, cols)
                ex = dx.ravel()[sel]
                ey = dy.ravel()[sel]
                er2 = r2.ravel()[sel]
                etol = tol.ravel()[sel]
                # stage 2: the target node's certificates (the leg seen backwards)
                t = ci + c0
                m1 = w.ay[k, t] * ex - w.ax[k, t] * ey
                m2 = w.bx[k, t] * ey - w.by[k, t] * ex
                mn = np.minimum(m1, m2)
                t_hit = (mn > etol) & (er2 > w.far2[k, t])
                t_clear = (mn < -etol) | (er2 < w.near2[k, t]) | t_hit
                if t_hit.any():
                    blocked[ri[t_hit], ci[t_hit]] = True
                todo = np.flatnonzero(~t_clear)
                if todo.shape[0] == 0:
                    continue
                ri, ci = ri[todo], ci[todo]
                p = np.column_stack([xs[r0 + ri], ys[r0 + ri]])
                d = np.column_stack([ex[todo], ey[todo]])
                lt = np.sqrt(er2[todo]) * CONTACT_TOLERANCE_M
                # stage 3: the segment test of the undecided (leg, part) pairs
                bl, co = _part_crossings(p, d, lt, zones, k)
                blocked[ri[bl], ci[bl]] = True
                if co.any():
                    contact[ri[co], ci[co]] = True
                    any_contact = True
        if any_contact:
            ri, ci = np.nonzero(contact & ~blocked)
            if ri.shape[0]:
                exact += int(ri.shape[0])
                a = np.column_stack([xs[r0 + ri], ys[r0 + ri]])
                b = np.column_stack([xs[c0 + ci], ys[c0 + ci]])
                lines = shapely.linestrings(np.stack([a, b], axis=1))
                blocked[ri, ci] = shapely.relate_pattern(lines, zones.merged, "T********")
        ok = np.logical_not(blocked)
        ok[:, : forward.shape[1]] &= forward.view(bool)
        ri, ci = np.nonzero(ok)
        srcs.append(ri + r0)
        dsts.append(ci + c0)
        r0 = r1
    return (
        np.concatenate(srcs).astype(np.int64, copy=False),
        np.concatenate(dsts).astype(np.int64, copy=False),
        candidates,
        exact,
    )


def build_edges(
    lonlat: NDArray[np.float64],
    xy: NDArray[np.float64],
    zones: ExpandedZones,
    *,
    deadline: Deadline | None = None,
) -> EdgeSet:
    """Feasible edges of sorted nodes with their geodesic lengths and azimuths.

    Parameters
    ----------
    lonlat, xy : ndarray, shape (N, 2)
        Sorted node positions (deg; plane m).
    zones : ExpandedZones
    deadline : Deadline, optional

    Returns
    -------
    EdgeSet

    Notes
    -----
    Complexity: :func:`feasible_pairs` plus one inverse geodesic per feasible edge
    (about 0.7 us each).
    """
    src, dst, candidates, exact = feasible_pairs(xy, zones, deadline=deadline)
    if deadline is not None:
        deadline.check("edges")
    lon = np.ascontiguousarray(lonlat[:, 0], dtype=np.float64)
    lat = np.ascontiguousarray(lonlat[:, 1], dtype=np.float64)
    dep, arr, length = geodesic_inverse(lon.take(src), lat.take(src), lon.take(dst), lat.take(dst))
    if src.shape[0] == 0:
        dep, arr, length = (np.zeros(0),) * 3
    return EdgeSet(src, dst, length, dep, arr, candidates, exact)
