"""Per-node obstacle data for the fillet clearance test of the search.

A fixed-wing vehicle of turn radius ``R`` flies each intermediate waypoint ``v`` as a fillet
(:mod:`.track`): turn ``theta``, tangent ``t = R tan(theta / 2)``, an arc that lies within
distance ``t`` of ``v``, inside the triangle of ``v`` and its two tangent points. A search
that rejects transitions whose arc enters a drift-expanded zone needs, per node, only the
boundary near it. :func:`node_obstacles` gathers it once per graph:

- :attr:`NodeObstacles.clearance_m`: a lower bound of the distance from the node to the
  nearest local boundary; a transition with ``t <= clearance`` is safe with no more work;
- :attr:`NodeObstacles.dir_clearance_m`: the same by azimuth bin, for
  :func:`.search._arc._dir_safe_py` (the arc's sector only);
- :attr:`NodeObstacles.seg` (CSR by :attr:`NodeObstacles.seg_ptr`): the local boundary
  segments in the node's WGS84 azimuthal-equidistant plane, where
  :func:`.search._arc._arc_clearance_py` tests the arc exactly.

**The local plane of a node.** In the ellipsoidal azimuthal-equidistant projection centred
at ``v`` (x east, y north, m) a point at geodesic azimuth ``az`` and distance ``d`` from
``v`` is ``(d sin az, d cos az)``: distances and azimuths from ``v`` are exact, geodesics
through ``v`` are straight. A segment's endpoints are placed there with one vectorized
inverse geodesic (:func:`.geodesy.geodesic_inverse`), no projection object per node.

**Error budget.** The expanded boundary segments are straight in the gnomonic planning
plane, i.e. geodesics (to the gnomonic's accuracy, below). The image of a geodesic in the
aeqd plane of ``v`` is not exactly the straight chord between its endpoints' images. On a
sphere of radius ``Re`` a geodesic whose great circle passes ``p`` from ``v`` has its image
bent towards ``v`` by ``p rho^2 / (3 Re^2)`` at distance ``rho`` (from the right triangle
``tan p = tan rho cos psi``: ``x = rho tan p / tan rho ~ p (1 - rho^2 / (3 Re^2))``), so it
lies within ``delta = p rho_max^2 / (3 Re^2)`` of its chord, ``rho_max`` the farther
endpoint's distance. (The ``L^2 d / (8 Re^2)`` of a segment of length ``L`` at distance
``d`` is the same order: ``rho_max >= L / 2``, so ``p rho_max^2 / Re^2 >= L^2 p / (4 Re^2)``.)
We use 1.5 times the spherical term with ``Re`` = 6 300 km (below WGS84's least radius of
curvature, 6 335 km): measured on the ellipsoid (latitudes 0..80 deg, ``p`` 1 m..100 km,
``L`` 1..300 km) the deviation stays below 0.69 of that bound. With ``p <= d_chord + delta``,
``d_chord`` the chord's distance from ``v``::

    q = 0.5 (rho_max / 6 300 km)**2,   delta = d_chord q / (1 - q)

The gnomonic segment itself departs from the true geodesic by at most about
``(r L / 1.34e12 m^2)^2`` for a plane segment of length ``L`` whose endpoints are at most
``r`` from the plane's centre (measured; 1.4 mm for 100 km at 500 km); ``2e-24 r^2 L^2`` is
added. With 1e-6 m for rounding (the geodesic solver is good to 15 nm) and 1e-10 relative to
``rho_max``, the tolerance of a pair is ``tol = delta + 2e-24 r^2 L^2 + 1e-6 + 1e-10 rho_max``
and the pair's lower bound
``max(d_chord - tol, 0)``. A segment's chord is widened by ``asin(tol / d_chord)`` in
azimuth for the bins (all bins when ``d_chord <= 2 tol``); in each bin it meets, its bound is
the chord's least distance over the part of its (widened) azimuth range in the bin, less
``tol``.

Everything is numpy/shapely/pyproj; lon/lat in degrees, lengths in metres, azimuths in
degrees clockwise from north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

from .geodesy import LocalFrame, geodesic_inverse
from .track import MAX_TURN_DEG

if TYPE_CHECKING:
    from .graph import Graph

__all__ = ["BIN_DEG", "N_BINS", "NodeObstacles", "node_obstacles"]

#: Azimuth bins B of :attr:`NodeObstacles.dir_clearance_m`.
N_BINS = 64
#: Width (deg) of one bin: bin ``j`` covers azimuths ``[j BIN_DEG, (j + 1) BIN_DEG)``.
BIN_DEG = 360.0 / N_BINS
#: Earth radius (m) of the aeqd chord-deviation bound (below WGS84's least, 6 335 439 m).
_DEV_RADIUS_M = 6_300_000.0
#: Safety factor on the spherical leading term ``p rho^2 / (3 Re^2)``.
_DEV_FACTOR = 1.5
#: Coefficient (1/m^2) of the gnomonic straightness bound ``c r^2 L^2``.
_GNOMONIC_COEF = 2e-24
#: Absolute (m) and relative tolerance for rounding.
_ABS_TOL_M = 1e-6
_REL_TOL = 1e-10
#: Relative margin on each node's local radius.
_RADIUS_REL_MARGIN = 1e-3


@dataclass(frozen=True, eq=False)
class NodeObstacles:
    """The expanded-zone boundary near each node of a graph.

    Attributes
    ----------
    radius_m : ndarray of float64, shape (N,)
        Local radius of each node (m): boundary within this geodesic distance is in
        :attr:`seg`. ``R tan(min(max_turn, 179) / 2)`` capped by the node's longest edge,
        plus the margin.
    clearance_m : ndarray of float64, shape (N,)
        Lower bound of the geodesic distance (m) from the node to the nearest local
        boundary segment (every segment within :attr:`radius_m` is local); ``inf`` when
        none. At least 0.999 of the true distance wherever that is above a few micrometres.
    dir_clearance_m : ndarray of float64, shape (N, B)
        ``B =`` :data:`N_BINS`. Lower bound of the distance (m) to any local boundary point
        whose azimuth from the node lies in ``[j BIN_DEG, (j + 1) BIN_DEG)``; ``inf`` for
        bins no local segment reaches. A segment counts in every bin its azimuth range
        (widened by ``asin(tol / d)``) meets, with the least distance of its chord over the
        part of the range in that bin (widened likewise) less ``tol``.
    seg_ptr : ndarray of int64, shape (N + 1,)
        The local segments of node ``i`` are ``seg[seg_ptr[i]:seg_ptr[i + 1]]``.
    seg : ndarray of float64, shape (S, 4)
        Endpoints ``(x0, y0, x1, y1)`` (m) in the node's azimuthal-equidistant plane (x
        east, y north): ``x = d sin(az)``, ``y = d cos(az)`` for the geodesic azimuth and
        distance from the node to the endpoint.
    seg_source : ndarray of int64, shape (S,)
        Index of each local segment in ``graph.zones.seg_a`` / ``seg_b``.
    """

    radius_m: NDArray[np.float64]
    clearance_m: NDArray[np.float64]
    dir_clearance_m: NDArray[np.float64]
    seg_ptr: NDArray[np.int64]
    seg: NDArray[np.float64]
    seg_source: NDArray[np.int64]

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return int(self.clearance_m.shape[0])

    @property
    def n_segments(self) -> int:
        """Total local segments S (a boundary segment counts once per node it is near)."""
        return int(self.seg.shape[0])


def _local_radius(
    graph: Graph, turn_radius_m: float, max_turn_deg: float, margin_m: float
) -> NDArray[np.float64]:
    """Per-node radius (m): the largest tangent, capped by the longest edge, plus margin. O(E)."""
    turn = min(max(float(max_turn_deg), 0.0), MAX_TURN_DEG)
    t_max = max(float(turn_radius_m), 0.0) * math.tan(math.radians(turn) / 2.0)
    longest = np.zeros(graph.n_nodes)
    if graph.n_edges:
        np.maximum.at(longest, graph.src, graph.length_m)
        np.maximum.at(longest, graph.dst, graph.length_m)
    core = np.minimum(t_max, longest)
    out: NDArray[np.float64] = core * (1.0 + _RADIUS_REL_MARGIN) + margin_m
    return out


def _empty(radius: NDArray[np.float64]) -> NodeObstacles:
    n = radius.shape[0]
    return NodeObstacles(
        radius_m=radius,
        clearance_m=np.full(n, math.inf),
        dir_clearance_m=np.full((n, N_BINS), math.inf),
        seg_ptr=np.zeros(n + 1, dtype=np.int64),
        seg=np.zeros((0, 4)),
        seg_source=np.zeros(0, dtype=np.int64),
    )


def _pairs(
    graph: Graph, radius: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(node, segment) pairs with the segment possibly within ``radius`` of the node, sorted.

    STRtree ``dwithin`` in the gnomonic plane at ``radius k``: the geodesic from a node to a
    boundary point is a plane segment whose plane length is at most ``k`` times its true
    length, ``k`` the scale bound over the plane disc holding the nodes and the zones.
    O((N + S) log S + pairs).
    """
    z = graph.zones
    lines = shapely.linestrings(np.stack([z.seg_a, z.seg_b], axis=1))
    tree = shapely.STRtree(lines)
    reach = float(
        max(
            np.max(np.hypot(graph.xy[:, 0], graph.xy[:, 1])),
            np.max(np.hypot(z.seg_a[:, 0], z.seg_a[:, 1])),
        )
    )
    k = max(z.scale_bound, LocalFrame.scale_bound(reach))
    hits = tree.query(shapely.points(graph.xy), predicate="dwithin", distance=radius * k)
    node = np.asarray(hits[0], dtype=np.int64)
    seg = np.asarray(hits[1], dtype=np.int64)
    order = np.lexsort((seg, node))
    return node[order], seg[order]


def _segment_vertices(graph: Graph, seg: NDArray[np.int64]) -> tuple[NDArray[np.int64], ...]:
    """Indices into ``zones.ring_xy`` of the two endpoints of each boundary segment. O(n)."""
    z = graph.zones
    part = np.searchsorted(z.part_segment_offsets, seg, side="right") - 1
    base = z.part_vertex_offsets[part]
    return base + z.seg_v0[seg], base + z.seg_v1[seg]


def _aeqd_pairs(
    graph: Graph, node: NDArray[np.int64], seg: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Each pair's segment in its node's aeqd plane, rows ``(x0, y0, x1, y1)``, with the
    endpoint distances ``(d0, d1)`` (m) and each segment's gnomonic bound term (m).

    Consecutive segments share a vertex, so the inverse geodesics are solved once per
    distinct (node, vertex) pair. O(P log P) for P pairs.
    """
    z = graph.zones
    n_vert = z.ring_xy.shape[0]
    lon, lat = graph.frame.to_lonlat(z.ring_xy[:, 0], z.ring_xy[:, 1])
    m = node.shape[0]
    v0, v1 = _segment_vertices(graph, seg)
    key = np.concatenate([node * n_vert + v0, node * n_vert + v1])
    uniq, inverse = np.unique(key, return_inverse=True)
    un, uv = uniq // n_vert, uniq % n_vert
    az_u, _, d_u = geodesic_inverse(graph.lonlat[un, 0], graph.lonlat[un, 1], lon[uv], lat[uv])
    a = np.radians(az_u)
    x, y, d = (d_u * np.sin(a))[inverse], (d_u * np.cos(a))[inverse], d_u[inverse]
    rows = np.column_stack([x[:m], y[:m], x[m:], y[m:]])
    dists = np.column_stack([d[:m], d[m:]])
    r_plane = np.maximum(
        np.hypot(z.seg_a[:, 0], z.seg_a[:, 1]), np.hypot(z.seg_b[:, 0], z.seg_b[:, 1])
    )
    length = np.hypot(z.seg_b[:, 0] - z.seg_a[:, 0], z.seg_b[:, 1] - z.seg_a[:, 1])
    gnomonic = _GNOMONIC_COEF * (r_plane * length) ** 2
    return rows, dists, gnomonic[seg]


def _chord_bounds(
    rows: NDArray[np.float64], dists: NDArray[np.float64], gnomonic: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per pair: the chord's distance from the node, the tolerance and the lower bound (m).
    O(pairs)."""
    x0, y0, x1, y1 = rows.T
    dx, dy = x1 - x0, y1 - y0
    den = dx * dx + dy * dy
    safe = np.where(den > 0.0, den, 1.0)
    s = np.where(den > 0.0, np.clip(-(x0 * dx + y0 * dy) / safe, 0.0, 1.0), 0.0)
    d_chord = np.hypot(x0 + s * dx, y0 + s * dy)
    rho = np.max(dists, axis=1)
    q = _DEV_FACTOR * (rho / _DEV_RADIUS_M) ** 2 / 3.0
    delta = d_chord * q / np.maximum(1.0 - q, 1e-3)
    tol = delta + gnomonic + _ABS_TOL_M + _REL_TOL * rho
    return d_chord, tol, np.maximum(d_chord - tol, 0.0)


@dataclass(frozen=True, eq=False)
class _Wedges:
    """Each pair's azimuth range (deg, unwrapped from its first endpoint's azimuth): the
    chord's ``[lo, hi]``, its widening ``w`` and its first bin and bin count."""

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    w: NDArray[np.float64]
    full: NDArray[np.bool_]
    b0: NDArray[np.int64]
    count: NDArray[np.int64]


def _wedges(
    rows: NDArray[np.float64], d_chord: NDArray[np.float64], tol: NDArray[np.float64]
) -> _Wedges:
    """The bins of each pair's widened azimuth range. The chord sweeps the signed angle from
    its first endpoint to its second (less than 180 deg in magnitude, as it misses the node);
    the true segment lies within ``tol`` of it, so within ``asin(tol / d_chord)`` of its
    azimuths; all bins when ``d_chord <= 2 tol``. O(pairs)."""
    x0, y0, x1, y1 = rows.T
    az0 = np.degrees(np.arctan2(x0, y0))
    span = np.degrees(np.arctan2(y0 * x1 - x0 * y1, x0 * x1 + y0 * y1))  # clockwise
    full = d_chord <= 2.0 * tol
    w = np.degrees(np.arcsin(np.clip(tol / np.where(full, 1.0, d_chord), 0.0, 1.0))) + 1e-9
    lo = az0 + np.minimum(span, 0.0)
    hi = az0 + np.maximum(span, 0.0)
    b0 = np.floor((lo - w) / BIN_DEG).astype(np.int64)
    b1 = np.floor((hi + w) / BIN_DEG).astype(np.int64)
    count = np.minimum(b1 - b0 + 1, N_BINS)
    count[full] = N_BINS
    b0[full] = 0
    return _Wedges(lo, hi, w, full, b0, count)


def _bin_distances(
    rows: NDArray[np.float64],
    d_chord: NDArray[np.float64],
    wedges: _Wedges,
    pair: NDArray[np.int64],
    ubin: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Distance (m) from the node to the part of each pair's chord seen in one bin (``ubin``
    unwrapped) widened by ``w``: ``p / cos(delta)`` for the line's distance ``p`` and the
    least angle ``delta`` between the foot of the perpendicular and that part of the chord's
    azimuth range, never below the chord's own distance; the chord's distance where the
    part is seen within 0.57 deg of the line's direction (``cos(delta) < 0.01``: ill
    conditioned) or the chord passes the node. O(entries)."""
    x0, y0, x1, y1 = (c[pair] for c in rows.T)
    dx, dy = x1 - x0, y1 - y0
    den = dx * dx + dy * dy
    safe = np.where(den > 0.0, den, 1.0)
    s = -(x0 * dx + y0 * dy) / safe
    fx, fy = x0 + s * dx, y0 + s * dy  # foot on the line
    p_line = np.abs(x0 * dy - y0 * dx) / np.sqrt(safe)
    lo_c, hi_c, w = wedges.lo[pair], wedges.hi[pair], wedges.w[pair]
    phi_n = np.degrees(np.arctan2(fx, fy))
    phi_n = lo_c + np.mod(phi_n - lo_c + 180.0, 360.0) - 180.0  # unwrapped like lo_c
    a = np.maximum(lo_c, ubin * BIN_DEG - w)
    b = np.minimum(hi_c, (ubin + 1) * BIN_DEG + w)
    empty = a > b  # a bin only the widening reaches: the chord's nearer end
    end = np.where(a > hi_c, hi_c, lo_c)
    a, b = np.where(empty, end, a), np.where(empty, end, b)
    delta = np.maximum(np.maximum(a - phi_n, phi_n - b), 0.0)
    cos = np.cos(np.radians(delta))
    d = np.where(cos >= 0.01, p_line / np.maximum(cos, 0.01), 0.0)
    d = np.maximum(d, d_chord[pair])
    ok = (den > 0.0) & ~wedges.full[pair]
    out: NDArray[np.float64] = np.where(ok, d, d_chord[pair])
    return out


def node_obstacles(
    graph: Graph, *, turn_radius_m: float, max_turn_deg: float, margin_m: float = 1.0
) -> NodeObstacles:
    """The expanded-zone boundary near each node, for the fillet tests of the search.

    Parameters
    ----------
    graph : Graph
        Uses ``lonlat``, ``xy``, ``src``/``dst``/``length_m``, ``frame`` and ``zones``
        (boundary segments ``seg_a``/``seg_b``, ``scale_bound``).
    turn_radius_m : float
        Turn radius R (m).
    max_turn_deg : float
        Largest turn of the search (deg); capped at 179 deg.
    margin_m : float, optional
        Added to each node's radius (m), besides a relative 1e-3.

    Returns
    -------
    NodeObstacles
        Per node: local radius, clearance, directional clearance (B = :data:`N_BINS` bins)
        and the CSR of local segments in the node's aeqd plane (see the module docstring for
        the error budget). Without zones: every clearance ``inf``, no segment.

    Notes
    -----
    Local radius ``R tan(min(max_turn, 179) / 2)`` capped by the longest edge at the node
    (an arc lies within its tangent of the node, and a tangent longer than its legs is
    clamped by the track), times ``1 + 1e-3``, plus ``margin_m``. Complexity
    O((N + S) log S) for the STRtree query of N nodes against S boundary segments, plus
    O(P) for the P (node, segment) pairs found (two inverse geodesics each) and O(P B) at
    most for the bins; no Python loop over nodes or segments.
    """
    radius = _local_radius(graph, turn_radius_m, max_turn_deg, margin_m)
    n = graph.n_nodes
    if graph.zones.is_empty or graph.zones.n_segments == 0 or n == 0:
        return _empty(radius)
    node, seg = _pairs(graph, radius)
    if node.size == 0:
        return _empty(radius)
    rows, dists, gnomonic = _aeqd_pairs(graph, node, seg)
    d_chord, tol, lower = _chord_bounds(rows, dists, gnomonic)
    clearance = np.full(n, math.inf)
    np.minimum.at(clearance, node, lower)
    wedges = _wedges(rows, d_chord, tol)
    count = wedges.count
    pair = np.repeat(np.arange(node.size, dtype=np.int64), count)
    start = np.cumsum(count) - count
    ubin = wedges.b0[pair] + np.arange(pair.size, dtype=np.int64) - np.repeat(start, count)
    d_bin = _bin_distances(rows, d_chord, wedges, pair, ubin)
    lower_bin = np.maximum(d_bin - tol[pair], 0.0)
    dir_flat = np.full(n * N_BINS, math.inf)
    np.minimum.at(dir_flat, node[pair] * N_BINS + np.mod(ubin, N_BINS), lower_bin)
    seg_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(node, minlength=n), out=seg_ptr[1:])
    return NodeObstacles(
        radius_m=radius,
        clearance_m=clearance,
        dir_clearance_m=dir_flat.reshape(n, N_BINS),
        seg_ptr=seg_ptr,
        seg=np.ascontiguousarray(rows),
        seg_source=seg,
    )
