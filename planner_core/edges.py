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
    "reference_point",
    "sort_order",
]

#: Distance (m, plane) below which a vertex counts as touching a leg (exact test follows).
CONTACT_TOLERANCE_M = 1e-6

#: Candidate pairs per chunk (bounds temporary memory to a few tens of MB).
_CHUNK_PAIRS = 1 << 15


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


def _blocked_in_chunk(
    p: NDArray[np.float64], q: NDArray[np.float64], zones: ExpandedZones
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(proper crossing, near contact) flags of legs p->q against the merged boundary.

    Per merged part: bounding-box prefilter; the side of every part vertex relative to each
    leg's line (one cross product per leg and vertex, shared by the two segments meeting
    there); only segments whose endpoints are not strictly on one side get the second pair
    of orientation tests, on compressed 1-D arrays.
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
        v0, v1 = zones.part_vertex_offsets[part], zones.part_vertex_offsets[part + 1]
        s0, s1 = zones.part_segment_offsets[part], zones.part_segment_offsets[part + 1]
        verts = zones.ring_xy[v0:v1]
        ps = p[sel]
        d = d_all[sel]
        tol = tol_all[sel][:, None]
        # side of each vertex w.r.t. each leg line: +1 left, -1 right, 0 within tolerance
        ov = d[:, 0:1] * (verts[None, :, 1] - ps[:, 1:2]) - d[:, 1:2] * (
            verts[None, :, 0] - ps[:, 0:1]
        )
        side = (ov > tol).astype(np.int8) - (ov < -tol).astype(np.int8)
        m12 = side[:, zones.seg_v0[s0:s1]] * side[:, zones.seg_v1[s0:s1]]
        ci, si = np.nonzero(m12 <= 0)
        if ci.shape[0] == 0:
            continue
        si = si + s0
        a = zones.seg_a[si]
        e = zones.seg_b[si] - a
        pp = ps[ci]
        dd = d[ci]
        apx = pp[:, 0] - a[:, 0]
        apy = pp[:, 1] - a[:, 1]
        o3 = e[:, 0] * apy - e[:, 1] * apx
        o4 = o3 + e[:, 0] * dd[:, 1] - e[:, 1] * dd[:, 0]
        etol = np.hypot(e[:, 0], e[:, 1]) * CONTACT_TOLERANCE_M
        s3 = (o3 > etol).astype(np.int8) - (o3 < -etol).astype(np.int8)
        s4 = (o4 > etol).astype(np.int8) - (o4 < -etol).astype(np.int8)
        m34 = s3 * s4
        m = m12[ci, si - s0]
        proper = (m < 0) & (m34 < 0)
        touch = (m34 <= 0) & ~proper
        blocked[sel[ci[proper]]] = True
        contact[sel[ci[touch]]] = True
    return blocked, contact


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
        Checked between chunks.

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
    Complexity O(N^2 * s) where s is the number of boundary segments whose chain box
    overlaps a leg's box (bounded by S); memory O(chunk * CHAIN_SEGMENTS).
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
        if deadline is not None:
            deadline.check("edges")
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
    dep, arr, length = geodesic_inverse(
        lonlat[src, 0], lonlat[src, 1], lonlat[dst, 0], lonlat[dst, 1]
    )
    if src.shape[0] == 0:
        dep, arr, length = (np.zeros(0),) * 3
    return EdgeSet(src, dst, length, dep, arr, candidates, exact)
