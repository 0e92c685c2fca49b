"""The flown track: each intermediate waypoint flown as a fillet of the turn radius.

A vehicle with minimum turn radius ``R`` does not fly the waypoint polyline: at an
intermediate waypoint ``P`` where the heading changes by ``theta`` it flies a circular arc of
radius ``R`` tangent to both legs. The arc starts ``t = R tan(theta / 2)`` before ``P`` on the
arriving leg, ends ``t`` after it on the departing one, and passes
``R (1 / cos(theta / 2) - 1)`` from ``P`` on the inside of the corner. The track is the legs
trimmed by the tangents plus the arcs::

    track_length = sum(L_j) - 2 sum(t_i) + sum(r_i theta_i)

**Geodesic construction.** Each fillet is built in the WGS84 azimuthal-equidistant plane
centred at its waypoint (``+proj=aeqd``): there both legs are *exactly* straight rays (a
geodesic through the centre of that projection is a radial line with true length), so the
tangent points lie on the geodesic legs exactly ``t`` from the waypoint; the arc is a circle
of radius ``R`` in that plane, whose scale differs from 1 by less than ``(t / 6371 km)**2``
(3e-6 at ``t`` = 10 km). The straight parts of the track are the geodesic legs between the
tangent points.

**Legs shorter than their turns.** When ``t_u + t_v > L`` on a leg, the fillets at its ends
overlap and the route cannot be flown as planned with radius ``R``. The track is then still
computed, consistently: both tangents of such a leg are scaled by ``L / (t_u + t_v)`` (a
waypoint takes the smaller factor of its two legs) and the fillet is flown with the smaller
radius ``r = t / tan(theta / 2) < R``; :attr:`Track.clamped` marks those waypoints (the
planner warns ``leg-shorter-than-turns``).

**Clearance.** :func:`track_clearance_m` measures the track against the original zones in
the planning plane (shapely distance), divided by the plane's conservative scale bound (as
the legs are measured, :meth:`~.zones.ExpandedZones.min_distance_to_original_m`); for the
densified arcs it also subtracts the largest chord sagitta (an arc lies at most that far
from its chords): a lower bound of the true geodesic distance.

Everything is numpy/pyproj; lon/lat in degrees, lengths in metres, angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

from .geodesy import angle_difference_deg, geodesic_forward, geodesic_inverse, wrap_longitude_deg

if TYPE_CHECKING:
    from .geodesy import LocalFrame
    from .zones import ExpandedZones

__all__ = [
    "MAX_ARC_STEP_DEG",
    "MAX_TRACK_VERTICES",
    "MAX_TURN_DEG",
    "MarginEntry",
    "Track",
    "build_track",
    "margin_entries",
    "track_clearance_m",
]

#: Turns are capped at this angle (deg): a reversal has no fillet (its tangent is infinite).
MAX_TURN_DEG = 179.0
#: Most arc angle (deg) one densified chord spans, whatever the tolerance.
MAX_ARC_STEP_DEG = 6.0
#: Most arc vertices of one track; beyond it the chords get longer (the sagitta reported grows).
MAX_TRACK_VERTICES = 20_000


@dataclass(frozen=True, eq=False)
class Track:
    """The flown path of one route.

    Attributes
    ----------
    turn_radius_m : float
        The vehicle's minimum turn radius R (m).
    turn_angles_deg : ndarray, shape (n - 2,)
        Heading change at each intermediate waypoint (deg, capped at :data:`MAX_TURN_DEG`).
    tangent_lengths_m : ndarray, shape (n - 2,)
        Distance (m) from each intermediate waypoint to where its arc starts (and ends):
        ``R tan(theta / 2)``, smaller only where :attr:`clamped`.
    arc_radii_m : ndarray, shape (n - 2,)
        Radius flown at each waypoint (m): R, smaller where :attr:`clamped`.
    clamped : ndarray of bool, shape (n - 2,)
        Waypoints whose fillet had to shrink because a leg is shorter than its two tangents.
    leg_lengths_m : ndarray, shape (n - 1,)
        Geodesic leg lengths (m).
    track_length_m : float
        Length of the flown path (m): legs trimmed by the tangents plus the arcs.
    lonlat : ndarray, shape (m, 2)
        The flown path, ``(lon, lat)`` degrees in [-180, 180]: start, for each waypoint its
        arc densified (first and last vertex the tangent points), end. Consecutive vertices
        are joined by geodesics (exact on the straight parts, chords on the arcs).
    arc_slices : tuple of (int, int)
        ``lonlat[a:b]`` are the vertices of the arc of each intermediate waypoint.
    max_sagitta_m : float
        Largest distance (m) between an arc and its chords.
    start_turn_deg : float or None
        Start course given (a re-plan in flight): the initial turn (deg) from it onto the
        first leg; None otherwise.
    start_tangent_m : float
        Distance (m) before the start where the initial arc begins (0 with point turns).
    lead_in_m : float
        Length (m) of the straight on the course flown before the start: ``lonlat`` then
        begins that far before the start (the position sent), and ``track_length_m``
        includes it.
    start_arc_slice : tuple of (int, int) or None
        ``lonlat[a:b]``, the vertices of the initial arc; None without one.
    """

    turn_radius_m: float
    turn_angles_deg: NDArray[np.float64]
    tangent_lengths_m: NDArray[np.float64]
    arc_radii_m: NDArray[np.float64]
    clamped: NDArray[np.bool_]
    leg_lengths_m: NDArray[np.float64]
    track_length_m: float
    lonlat: NDArray[np.float64]
    arc_slices: tuple[tuple[int, int], ...]
    max_sagitta_m: float
    start_turn_deg: float | None = None
    start_tangent_m: float = 0.0
    lead_in_m: float = 0.0
    start_arc_slice: tuple[int, int] | None = None


def _tangents(
    turns_deg: NDArray[np.float64], legs_m: NDArray[np.float64], radius_m: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Tangent lengths ``R tan(theta / 2)``, scaled down on legs shorter than their two. O(n)."""
    t = radius_m * np.tan(np.radians(turns_deg) / 2.0)
    run = np.concatenate([[0.0], t, [0.0]])
    need = run[:-1] + run[1:]
    factor = np.ones_like(legs_m)
    over = need > legs_m
    factor[over] = legs_m[over] / need[over]
    per_wp = np.minimum(factor[:-1], factor[1:])
    return t * per_wp, per_wp < 1.0


def _arc_steps(
    turns_rad: NDArray[np.float64], radii_m: NDArray[np.float64], tol_m: float, budget: int
) -> NDArray[np.int64]:
    """Chords per arc: sagitta at most ``tol_m`` and at most :data:`MAX_ARC_STEP_DEG` each,
    coarsened uniformly when the total exceeds ``budget``. O(n)."""
    step = np.full(turns_rad.shape, math.radians(MAX_ARC_STEP_DEG))
    ratio = np.clip(1.0 - tol_m / np.maximum(radii_m, 1e-300), -1.0, 1.0)
    step = np.minimum(step, np.maximum(2.0 * np.arccos(ratio), 1e-6))
    n = np.maximum(np.ceil(turns_rad / step - 1e-9), 1).astype(np.int64)
    n[turns_rad <= 0.0] = 0
    total = int(n.sum())
    if total > budget:
        n = np.maximum((n * (budget / total)).astype(np.int64), np.minimum(n, 1))
    out: NDArray[np.int64] = n
    return out


def build_track(
    lonlat: NDArray[np.float64],
    *,
    turn_radius_m: float,
    densify_m: float | None = None,
    max_vertices: int = MAX_TRACK_VERTICES,
    start_course_deg: float | None = None,
    lead_in_m: float = 0.0,
) -> Track:
    """The flown path of a waypoint polyline (see the module docstring).

    Parameters
    ----------
    lonlat : ndarray, shape (n, 2)
        Waypoints ``(lon, lat)`` degrees, start first, end last (n >= 2).
    turn_radius_m : float
        Minimum turn radius R (m, >= 0; 0 gives the polyline itself).
    densify_m : float, optional
        Largest distance (m) between an arc and its chords; default ``R / 20``. Chords never
        span more than :data:`MAX_ARC_STEP_DEG` of arc.
    max_vertices : int, optional
        Budget of arc vertices (chords are lengthened, uniformly, to fit it).
    start_course_deg : float, optional
        Course (deg) the vehicle flies into the start (a re-plan in flight): the start is
        a corner too. With ``lead_in_m > 0`` and ``R > 0`` the track begins ``lead_in_m``
        before the start on the course (the position sent, :mod:`~planner_core.heading`),
        flies straight to the initial arc and turns onto the first leg; otherwise only
        :attr:`Track.start_turn_deg` is set.
    lead_in_m : float, optional
        Length (m) of that straight lead-in.

    Returns
    -------
    Track

    Notes
    -----
    Complexity O(n + m) for n waypoints and m output vertices (one inverse geodesic per leg,
    one vectorized direct geodesic call for every fillet vertex).
    """
    pts = np.asarray(lonlat, dtype=np.float64).reshape(-1, 2)
    if start_course_deg is not None:
        return _from_course(
            pts, turn_radius_m, densify_m, max_vertices, start_course_deg, lead_in_m
        )
    n = pts.shape[0]
    dep, arr, legs = geodesic_inverse(pts[:-1, 0], pts[:-1, 1], pts[1:, 0], pts[1:, 1])
    legs = np.atleast_1d(np.asarray(legs, dtype=np.float64))
    dep, arr = np.atleast_1d(dep), np.atleast_1d(arr)
    if n < 3 or turn_radius_m <= 0.0:
        return _polyline_track(pts, dep, arr, legs, turn_radius_m)
    a_in, a_out = np.asarray(arr, dtype=np.float64)[:-1], np.asarray(dep, dtype=np.float64)[1:]
    turns = np.minimum(angle_difference_deg(a_out, a_in), MAX_TURN_DEG)
    tangents, clamped = _tangents(turns, legs, turn_radius_m)
    theta = np.radians(turns)
    half_tan = np.tan(theta / 2.0)
    radii = np.where(half_tan > 0.0, tangents / np.where(half_tan > 0.0, half_tan, 1.0), 0.0)
    radii = np.where(clamped, radii, turn_radius_m)
    tol = turn_radius_m / 20.0 if densify_m is None else float(densify_m)
    steps = _arc_steps(theta, radii, tol, max(max_vertices - n, n))
    out, slices, sagitta = _fillets(pts, a_in, a_out, tangents, radii, theta, steps)
    return Track(
        turn_radius_m=float(turn_radius_m),
        turn_angles_deg=turns,
        tangent_lengths_m=tangents,
        arc_radii_m=radii,
        clamped=clamped,
        leg_lengths_m=legs,
        track_length_m=float(legs.sum() - 2.0 * tangents.sum() + np.sum(radii * theta)),
        lonlat=out,
        arc_slices=slices,
        max_sagitta_m=sagitta,
    )


def _from_course(
    pts: NDArray[np.float64],
    turn_radius_m: float,
    densify_m: float | None,
    max_vertices: int,
    course_deg: float,
    lead_in_m: float,
) -> Track:
    """:func:`build_track` of a start with a course: the polyline from the lead-in's first
    point (``lead_in_m`` back along the course from the start), whose first corner is the
    start, split into the initial turn and the route's own waypoints. O(n + m)."""
    dep0, _, _ = geodesic_inverse(pts[0, 0], pts[0, 1], pts[1, 0], pts[1, 1])
    first = float(angle_difference_deg(float(np.atleast_1d(dep0)[0]), course_deg))
    if turn_radius_m <= 0.0 or lead_in_m <= 0.0:
        plain = build_track(pts, turn_radius_m=turn_radius_m, densify_m=densify_m,
                            max_vertices=max_vertices)  # fmt: skip
        return replace(plain, start_turn_deg=first)
    lon, lat = geodesic_forward(pts[0, 0], pts[0, 1], (course_deg + 180.0) % 360.0, lead_in_m)
    back = np.array([[float(lon[0]), float(lat[0])]])
    full = build_track(np.concatenate([back, pts]), turn_radius_m=turn_radius_m,
                       densify_m=densify_m, max_vertices=max_vertices)  # fmt: skip
    return replace(
        full,
        turn_angles_deg=full.turn_angles_deg[1:],
        tangent_lengths_m=full.tangent_lengths_m[1:],
        arc_radii_m=full.arc_radii_m[1:],
        clamped=full.clamped[1:],
        leg_lengths_m=full.leg_lengths_m[1:],
        arc_slices=full.arc_slices[1:],
        start_turn_deg=float(full.turn_angles_deg[0]),
        start_tangent_m=float(full.tangent_lengths_m[0]),
        lead_in_m=float(lead_in_m),
        start_arc_slice=full.arc_slices[0],
    )


def _fillets(
    pts: NDArray[np.float64],
    a_in: NDArray[np.float64],
    a_out: NDArray[np.float64],
    tangents: NDArray[np.float64],
    radii: NDArray[np.float64],
    theta: NDArray[np.float64],
    steps: NDArray[np.int64],
) -> tuple[NDArray[np.float64], tuple[tuple[int, int], ...], float]:
    """The track's vertices (lon, lat), each waypoint's slice of them and the largest chord
    sagitta (m): per intermediate waypoint its fillet of ``steps`` chords, or the waypoint
    itself where there is no turn. O(n + m)."""
    parts: list[NDArray[np.float64]] = [pts[:1]]
    slices: list[tuple[int, int]] = []
    count = 1
    sagitta = 0.0
    for i in range(pts.shape[0] - 2):
        k = int(steps[i])
        if k == 0 or tangents[i] <= 0.0:
            arc = np.array([[math.nan, math.nan]])  # the waypoint itself, at (0, 0) below
        else:
            arc = _fillet_xy(
                float(a_in[i]),
                float(a_out[i]),
                float(tangents[i]),
                float(radii[i]),
                float(theta[i]),
                k,
            )
            sagitta = max(sagitta, float(radii[i]) * (1.0 - math.cos(float(theta[i]) / k / 2.0)))
        parts.append(np.column_stack([arc, np.full((arc.shape[0], 2), pts[i + 1])]))
        slices.append((count, count + arc.shape[0]))
        count += arc.shape[0]
    parts.append(pts[-1:])
    return _unproject(parts), tuple(slices), sagitta


def _polyline_track(
    pts: NDArray[np.float64],
    dep: NDArray[np.float64],
    arr: NDArray[np.float64],
    legs: NDArray[np.float64],
    turn_radius_m: float,
) -> Track:
    """The track of a polyline flown with point turns (no radius, or no intermediate point)."""
    k = max(pts.shape[0] - 2, 0)
    return Track(
        turn_radius_m=float(turn_radius_m),
        turn_angles_deg=angle_difference_deg(dep[1:], arr[:-1]) if k else np.zeros(0),
        tangent_lengths_m=np.zeros(k),
        arc_radii_m=np.zeros(k),
        clamped=np.zeros(k, dtype=bool),
        leg_lengths_m=legs,
        track_length_m=float(legs.sum()),
        lonlat=pts.copy(),
        arc_slices=tuple((i + 1, i + 2) for i in range(k)),
        max_sagitta_m=0.0,
    )


def _fillet_xy(
    a_in_deg: float, a_out_deg: float, t: float, r: float, theta: float, k: int
) -> NDArray[np.float64]:
    """The k + 1 vertices of a fillet (tangent t, radius r, turn theta in rad) in the
    azimuthal-equidistant plane centred at its waypoint (x east, y north, m), where both
    geodesic legs are straight lines through the origin."""
    ai, ao = math.radians(a_in_deg), math.radians(a_out_deg)
    u_in = np.array([math.sin(ai), math.cos(ai)])  # direction of travel arriving
    u_out = np.array([math.sin(ao), math.cos(ao)])
    t1, t2 = -t * u_in, t * u_out  # tangent points (the waypoint is the origin)
    side = math.copysign(1.0, float(u_in[0] * u_out[1] - u_in[1] * u_out[0]))
    centre = t1 + r * side * np.array([-u_in[1], u_in[0]])  # towards the centre, from t1
    phi1 = math.atan2(t1[1] - centre[1], t1[0] - centre[0])
    phi = phi1 + side * theta * np.linspace(0.0, 1.0, k + 1)
    xy = np.column_stack([centre[0] + r * np.cos(phi), centre[1] + r * np.sin(phi)])
    xy[0], xy[-1] = t1, t2
    return xy


def _unproject(parts: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The track's lon/lat: the start, each waypoint's fillet, the end.

    ``parts[1:-1]`` hold rows ``(x, y, lon0, lat0)``: a point of the azimuthal-equidistant
    plane centred at (lon0, lat0), or NaN for the centre itself. The ellipsoidal aeqd
    inverse is the direct geodesic problem from the centre (azimuth ``atan2(x, y)``,
    distance ``hypot(x, y)``), so every fillet is unprojected in one vectorized call.
    """
    rows = np.concatenate(parts[1:-1])
    x, y, lon0, lat0 = rows.T
    centre = np.isnan(x)
    x, y = np.where(centre, 0.0, x), np.where(centre, 0.0, y)
    lon, lat = geodesic_forward(lon0, lat0, np.degrees(np.arctan2(x, y)), np.hypot(x, y))
    lonlat = np.column_stack([np.where(centre, lon0, lon), np.where(centre, lat0, lat)])
    out = np.concatenate([parts[0], lonlat, parts[-1]])
    out[:, 0] = wrap_longitude_deg(out[:, 0])
    return out


def _plane_xy(track: Track, frame: LocalFrame) -> NDArray[np.float64]:
    x, y = frame.to_xy(track.lonlat[:, 0], track.lonlat[:, 1])
    return np.column_stack([x, y])


def track_clearance_m(track: Track, zones: ExpandedZones, frame: LocalFrame) -> float:
    """Lower bound of the least geodesic distance (m) from the flown track to the original zones.

    The track is projected to the planning plane and split into its straight parts (the
    geodesic legs between tangent points: straight lines of the gnomonic plane) and its
    densified arcs. Each set's shapely distance to the original zones is divided by the
    scale bound over the track and the zones
    (:meth:`~.zones.ExpandedZones.min_distance_to_original_m`); from the arcs' the largest
    chord sagitta :attr:`Track.max_sagitta_m` is subtracted as well (an arc lies at most
    that far from its chords). The least of the two is returned: 0 when the track touches
    or enters a zone; ``inf`` without zones. Complexity O(m log S) for m track vertices and
    S zone vertices.
    """
    if zones.is_empty:
        return math.inf
    xy = _plane_xy(track, frame)
    straight: list[NDArray[np.float64]] = []
    arcs: list[NDArray[np.float64]] = []
    prev = 0
    for a, b in track.arc_slices:
        straight.append(xy[[prev, a]])
        if b - a >= 2:
            arcs.append(xy[a:b])
        prev = b - 1
    straight.append(xy[[prev, xy.shape[0] - 1]])
    d = min(zones.min_distance_to_original_m(seg) for seg in straight)
    if arcs:
        d_arc = min(zones.min_distance_to_original_m(arc) for arc in arcs)
        d = min(d, max(d_arc - track.max_sagitta_m, 0.0))
    return max(d, 0.0)


@dataclass(frozen=True, slots=True)
class MarginEntry:
    """An arc entering a no-go zone or its drift margin.

    Attributes
    ----------
    waypoint : int
        1-based index of the intermediate waypoint whose arc it is (0: the initial turn at
        the start of a re-plan in flight).
    depth_m : float
        How far (m, > 0) the arc reaches inside the expanded zone's boundary.
    zone_depth_m : float
        How far (m) it reaches inside the original zone (0 when it stays outside).
    """

    waypoint: int
    depth_m: float
    zone_depth_m: float


def _depth(geom: shapely.Geometry, xy: NDArray[np.float64], k: float) -> float:
    """Deepest point of the plane polyline ``xy`` inside ``geom``, in true metres.

    The part of the polyline inside ``geom`` is resampled every ``h`` (0.05 m, or a
    2000th of its length when longer) and the largest distance to the boundary taken: the
    distance is 1-Lipschitz along the line, so this is within ``h / 2`` of the true depth
    (whose maximum lies between vertices, where the nearest boundary edge changes); divided
    by the scale bound ``k``. O(m log S + 2000).
    """
    if shapely.is_empty(geom) or xy.shape[0] < 2:
        return 0.0
    inside = shapely.intersection(shapely.linestrings(xy), geom)
    length = float(shapely.length(inside))
    if length <= 0.0:
        return 0.0
    dense = shapely.segmentize(inside, max(0.05, length / 2000.0))
    pts = shapely.points(shapely.get_coordinates(dense))
    return float(np.max(shapely.distance(pts, shapely.boundary(geom)))) / k


def margin_entries(track: Track, zones: ExpandedZones, frame: LocalFrame) -> list[MarginEntry]:
    """The arcs that enter a drift-expanded zone (the margin) or an original zone.

    Each arc's chords are tested in the planning plane; the depth is the plane distance of
    their deepest point to the boundary (resampled, see ``_depth``) divided by the scale
    bound. The chords lie on the centre side of their arc, at most
    :attr:`Track.max_sagitta_m` from it, so the depth is exact to that sagitta (and to
    5 cm). Complexity O(m log S).
    """
    if zones.is_empty:
        return []
    xy = _plane_xy(track, frame)
    k = max(zones.scale_bound, frame.scale_bound(np.hypot(xy[:, 0], xy[:, 1])))
    out: list[MarginEntry] = []
    arcs = list(enumerate(track.arc_slices, start=1))
    if track.start_arc_slice is not None:  # the initial turn, at the start (waypoint 0)
        arcs.insert(0, (0, track.start_arc_slice))
    for i, (a, b) in arcs:
        if b - a < 2:
            continue
        arc = xy[a:b]
        depth = _depth(zones.merged, arc, k)
        if depth > 0.0:
            out.append(MarginEntry(i, depth, _depth(zones.original_union, arc, k)))
    return out
