"""An independent flyability oracle: fillets built directly on the ellipsoid with pyproj.Geod.

A second implementation of ``planner_core.track``, sharing none of its construction:

- the arc centre C of a waypoint P is found on the bisector geodesic from P by bisection on
  its distance from P until the *geodesic* distance from C to the arriving leg is R (the
  distance to a leg by golden-section search along it, ``Geod.fwd``/``Geod.inv``);
- the tangent points are the feet of C on both legs (the same golden-section minimum), the
  tangent lengths their geodesic distances from P;
- the arc is the geodesic circle of radius R about C (``Geod.fwd`` from C at azimuths
  interpolated between those of the two feet), its length summed over 720 chords;
- clearance: every track point is measured against the zone in the azimuthal-equidistant
  plane centred *at that point* (``pyproj.Proj(proj="aeqd")``), where the distance from
  the centre is the true geodesic distance, the zone's geodesic edges densified to ~1 m;
  negative inside the zone (minus the depth).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pyproj
import shapely

GEOD = pyproj.Geod(ellps="WGS84")
_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass
class OracleTrack:
    tangent_in_m: list[float]
    tangent_out_m: list[float]
    track_length_m: float
    points: np.ndarray  # (m, 2) lon/lat, dense
    arcs: list[np.ndarray]  # lon/lat of each arc


def _point(lon: float, lat: float, az: float, s: float) -> tuple[float, float]:
    lo, la, _ = GEOD.fwd(lon, lat, az, s)
    return float(lo), float(la)


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return float(GEOD.inv(a[0], a[1], b[0], b[1])[2])


def _foot(c: tuple[float, float], p: tuple[float, float], az: float, smax: float) -> float:
    """Distance s along the geodesic from p at azimuth az minimising |c - point(s)|."""
    s = np.linspace(0.0, smax, 401)
    lo, la, _ = GEOD.fwd(np.full(s.size, p[0]), np.full(s.size, p[1]), np.full(s.size, az), s)
    d = np.asarray(GEOD.inv(np.full(s.size, c[0]), np.full(s.size, c[1]), lo, la)[2])
    i = int(np.argmin(d))
    a, b = s[max(i - 1, 0)], s[min(i + 1, s.size - 1)]
    for _ in range(60):
        x1, x2 = b - _PHI * (b - a), a + _PHI * (b - a)
        if _dist(c, _point(*p, az, x1)) < _dist(c, _point(*p, az, x2)):
            b = x2
        else:
            a = x1
    return 0.5 * (a + b)


def oracle_track(lonlat: np.ndarray, radius_m: float) -> OracleTrack:
    pts = [tuple(map(float, q)) for q in np.asarray(lonlat, dtype=np.float64)]
    legs = [_dist(a, b) for a, b in itertools.pairwise(pts)]
    t_in: list[float] = []
    t_out: list[float] = []
    arcs: list[np.ndarray] = []
    arc_len = 0.0
    for i in range(1, len(pts) - 1):
        p = pts[i]
        az_back = float(GEOD.inv(p[0], p[1], pts[i - 1][0], pts[i - 1][1])[0])
        az_next = float(GEOD.inv(p[0], p[1], pts[i + 1][0], pts[i + 1][1])[0])
        ub = np.array([math.sin(math.radians(az_back)), math.cos(math.radians(az_back))])
        un = np.array([math.sin(math.radians(az_next)), math.cos(math.radians(az_next))])
        interior = math.degrees(math.acos(float(np.clip(ub @ un, -1.0, 1.0))))
        if interior > 179.999:  # straight on
            t_in.append(0.0)
            t_out.append(0.0)
            arcs.append(np.array([p]))
            continue
        bis = ub + un
        az_bis = math.degrees(math.atan2(bis[0], bis[1]))
        smax_in, smax_out = legs[i - 1], legs[i]
        lo_d, hi_d = 0.0, 4.0 * radius_m / math.sin(math.radians(interior) / 2.0)
        for _ in range(50):  # distance to the arriving leg grows with d
            d = 0.5 * (lo_d + hi_d)
            c = _point(*p, az_bis, d)
            s = _foot(c, p, az_back, smax_in)
            if _dist(c, _point(*p, az_back, s)) < radius_m:
                lo_d = d
            else:
                hi_d = d
        c = _point(*p, az_bis, 0.5 * (lo_d + hi_d))
        s_in = _foot(c, p, az_back, smax_in)
        s_out = _foot(c, p, az_next, smax_out)
        t_in.append(s_in)
        t_out.append(s_out)
        f1, f2 = _point(*p, az_back, s_in), _point(*p, az_next, s_out)
        a1 = float(GEOD.inv(c[0], c[1], f1[0], f1[1])[0])
        a2 = float(GEOD.inv(c[0], c[1], f2[0], f2[1])[0])
        sweep = (a2 - a1 + 180.0) % 360.0 - 180.0
        az = a1 + sweep * np.linspace(0.0, 1.0, 721)
        lo, la, _ = GEOD.fwd(
            np.full(az.size, c[0]), np.full(az.size, c[1]), az, np.full(az.size, radius_m)
        )
        arc = np.column_stack([np.asarray(lo), np.asarray(la)])
        arcs.append(arc)
        arc_len += float(GEOD.line_length(arc[:, 0], arc[:, 1]))
    length = sum(legs) - sum(t_in) - sum(t_out) + arc_len
    # dense track: straight parts (Geod.npts) and arcs
    dense: list[np.ndarray] = []
    ends_in = [0.0, *t_out]  # trimmed at the start of each leg
    ends_out = [*t_in, 0.0]  # trimmed at its end
    for j in range(len(pts) - 1):
        a, b = pts[j], pts[j + 1]
        az_ab, _, _ = GEOD.inv(a[0], a[1], b[0], b[1])
        s = np.linspace(ends_in[j], legs[j] - ends_out[j], 2000)
        lo, la, _ = GEOD.fwd(
            np.full(s.size, a[0]), np.full(s.size, a[1]), np.full(s.size, az_ab), s
        )
        dense.append(np.column_stack([np.asarray(lo), np.asarray(la)]))
        if j < len(arcs):
            dense.append(arcs[j])
    return OracleTrack(t_in, t_out, length, np.vstack(dense), arcs)


def _dense_ring(ring: np.ndarray, step_m: float) -> np.ndarray:
    out = []
    for a, b in itertools.pairwise(ring):
        d = float(GEOD.inv(a[0], a[1], b[0], b[1])[2])
        out.append(a)
        n = int(d // step_m)
        if n > 0:
            out.extend(np.asarray(GEOD.npts(a[0], a[1], b[0], b[1], n)))
    out.append(ring[-1])
    return np.asarray(out, dtype=np.float64)


def signed_clearance_m(
    points: np.ndarray, ring: np.ndarray, *, candidates: int = 40, step_m: float = 1.0
) -> float:
    """Least true distance (m) from track points to a polygon zone; minus the depth inside.

    The zone's geodesic edges are sampled every ``step_m`` (their chords in the local plane
    of a track point at distance d are off by about step^2 d / (8 Re^2): 0.3 mm for 1 km
    steps 100 km away)."""
    zone = _dense_ring(np.asarray(ring, dtype=np.float64), step_m)
    # a first pass in one aeqd plane picks the candidates, then each is measured exactly
    lon0, lat0 = float(np.mean(zone[:, 0])), float(np.mean(zone[:, 1]))
    proj = pyproj.Proj(proj="aeqd", lon_0=lon0, lat_0=lat0, ellps="WGS84")
    zx, zy = proj(zone[:, 0], zone[:, 1])
    poly = shapely.Polygon(np.column_stack([zx, zy]))
    px, py = proj(points[:, 0], points[:, 1])
    rough = shapely.distance(shapely.points(np.column_stack([px, py])), poly.boundary)
    inside = shapely.contains_xy(poly, px, py)
    signed = np.where(inside, -rough, rough)
    best = math.inf
    for k in np.argsort(signed)[:candidates]:
        q = points[k]
        local = pyproj.Proj(proj="aeqd", lon_0=float(q[0]), lat_0=float(q[1]), ellps="WGS84")
        lx, ly = local(zone[:, 0], zone[:, 1])
        lp = shapely.Polygon(np.column_stack([lx, ly]))
        d = float(shapely.distance(shapely.Point(0.0, 0.0), lp.boundary))
        best = min(best, -d if lp.contains(shapely.Point(0.0, 0.0)) else d)
    return best
