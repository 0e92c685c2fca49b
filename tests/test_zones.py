"""No-go expansion: true (geodesic) clearance, merging, vertex nodes, containment errors."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pyproj
import pytest
import shapely
from _missions import circle_zone, mission, polygon_zone
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core.errors import MissionValidationError
from planner_core.geodesy import GEOD, LocalFrame
from planner_core.graph import build_graph
from planner_core.mission import AreaOfInterest, ManualWaypoint, NoGoZone
from planner_core.zones import expand_zones

START, END = (10.0, 45.0), (13.0, 46.5)


def _aeqd_distance_to(lon: float, lat: float, zone_lonlat_rings: list[np.ndarray]) -> float:
    """True geodesic distance from (lon, lat) to a polygon: AEQD centred on the point."""
    tr = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +ellps=WGS84"
    )
    rings = []
    for r in zone_lonlat_rings:
        x, y = tr.transform(r[:, 0], r[:, 1])
        rings.append(np.column_stack([x, y]))
    poly = shapely.Polygon(rings[0], rings[1:])
    return float(shapely.distance(shapely.Point(0.0, 0.0), poly))


def _densified_lonlat_rings(frame: LocalFrame, zone: NoGoZone) -> list[list[np.ndarray]]:
    """Original polygon rings densified ALONG THE GEODESIC edges (Geod.npts)."""
    out = []
    for poly in zone.polygons:
        rings = []
        for r in poly:
            pts = [r[0]]
            for (lo1, la1), (lo2, la2) in itertools.pairwise(r):
                pts.extend(GEOD.npts(lo1, la1, lo2, la2, 40))
                pts.append((lo2, la2))
            rings.append(np.asarray(pts, dtype=np.float64))
        out.append(rings)
    return out


def _check_clearance(
    m_zones: tuple[NoGoZone, ...],
    samples: int = 24,
    *,
    drift_mps: float = 0.2,
    min_clearance_m: float = 0.0,
    ends: tuple[tuple[float, float], tuple[float, float]] = (START, END),
) -> None:
    m = mission(*ends, zones=m_zones, drift_mps=drift_mps)
    m = replace(m, vehicle=replace(m.vehicle, min_clearance_m=min_clearance_m))
    frame = LocalFrame.for_endpoints(*ends)
    zones = expand_zones(m, frame)
    for zone, geom in zip(m_zones, zones.zones, strict=True):
        assert geom.clearance_m > 0
        assert geom.clearance_m >= min_clearance_m
        boundary = shapely.boundary(geom.expanded)
        pts = shapely.line_interpolate_point(
            boundary, np.linspace(0, 1, samples, endpoint=False), normalized=True
        )
        xy = shapely.get_coordinates(pts)
        # include the vertices of the expanded boundary (mitre tips, bevels)
        xy = np.vstack([xy, shapely.get_coordinates(boundary)])
        lon, lat = frame.to_lonlat(xy[:, 0], xy[:, 1])
        if zone.circle is not None:
            clon, clat, radius = zone.circle
            _, _, d = GEOD.inv(np.full(lon.shape, clon), np.full(lon.shape, clat), lon, lat)
            true = d - radius
        else:
            dens = _densified_lonlat_rings(frame, zone)
            true = np.array(
                [
                    min(_aeqd_distance_to(lo, la, rings) for rings in dens)
                    for lo, la in zip(lon, lat, strict=True)
                ]
            )
        assert np.min(true) >= geom.clearance_m - 0.05, (zone.id, np.min(true), geom.clearance_m)


def _star(cx: float, cy: float, radii: list[float], rot: float) -> list[tuple[float, float]]:
    n = len(radii)
    pts = []
    for i, r in enumerate(radii):
        a = rot + 2 * math.pi * i / n
        lon, lat, _ = GEOD.fwd(cx, cy, math.degrees(a), r)
        pts.append((lon, lat))
    return pts


zone_strategy = st.one_of(
    # concave star polygons (alternating radii) and convex-ish ones
    st.builds(
        lambda cx, cy, radii, rot: ("poly", cx, cy, radii, rot),
        st.floats(10.5, 12.5),
        st.floats(45.2, 46.3),
        st.lists(st.floats(3000, 30000), min_size=3, max_size=9),
        st.floats(0, 6.28),
    ),
    st.builds(
        lambda cx, cy, r: ("circle", cx, cy, r, 0.0),
        st.floats(10.5, 12.5),
        st.floats(45.2, 46.3),
        st.floats(500, 30000),
    ),
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(zone_strategy, min_size=1, max_size=3))
def test_expansion_keeps_true_clearance(
    specs: list[tuple[str, float, float, object, float]],
) -> None:
    zones = []
    for k, (kind, cx, cy, extra, rot) in enumerate(specs):
        if kind == "circle":
            zones.append(circle_zone(f"z{k}", cx, cy, float(extra)))  # type: ignore[arg-type]
        else:
            shell = _star(cx, cy, list(extra), rot)  # type: ignore[arg-type]
            if not shapely.Polygon(shell).is_valid:
                continue
            zones.append(polygon_zone(f"z{k}", shell))
    if zones:
        _check_clearance(tuple(zones))


def test_clearance_with_hole_and_concave_shapes() -> None:
    l_shape = [(11.0, 45.5), (11.5, 45.5), (11.5, 45.6), (11.1, 45.6), (11.1, 46.0), (11.0, 46.0)]
    shell = [(12.0, 45.5), (12.6, 45.5), (12.6, 46.0), (12.0, 46.0)]
    hole = [(12.1, 45.6), (12.1, 45.9), (12.5, 45.9), (12.5, 45.6)]
    spike = [(10.6, 46.2), (11.6, 46.25), (10.6, 46.3)]  # sharp tip: mitre limit bevels it
    _check_clearance(
        (
            polygon_zone("L", l_shape),
            polygon_zone("holed", shell, hole),
            polygon_zone("spike", spike),
        ),
        samples=60,
    )


@pytest.mark.parametrize("drift_mps", [0.0, 0.2])
def test_min_clearance_is_added_to_every_zone_and_kept(drift_mps: float) -> None:
    l_shape = [(11.0, 45.5), (11.5, 45.5), (11.5, 45.6), (11.1, 45.6), (11.1, 46.0), (11.0, 46.0)]
    spike = [(10.6, 46.2), (11.6, 46.25), (10.6, 46.3)]
    zones = (
        polygon_zone("L", l_shape),
        polygon_zone("spike", spike),
        circle_zone("c", 12.3, 45.5, 4000.0),
    )
    _check_clearance(zones, samples=60, drift_mps=drift_mps, min_clearance_m=5000.0)
    m = mission(START, END, zones=zones, drift_mps=drift_mps)
    frame = LocalFrame.for_endpoints(START, END)
    plain = expand_zones(m, frame)
    buffered = expand_zones(replace(m, vehicle=replace(m.vehicle, min_clearance_m=5000.0)), frame)
    for a, b in zip(plain.zones, buffered.zones, strict=True):
        assert b.clearance_m == pytest.approx(a.clearance_m + 5000.0)


def test_min_clearance_at_drone_scale_with_zero_drift() -> None:
    s, e = (8.5, 47.3), (8.53, 47.32)
    square = [(8.51, 47.305), (8.512, 47.305), (8.512, 47.3065), (8.51, 47.3065)]
    triangle = [(8.52, 47.31), (8.5215, 47.31), (8.52, 47.3115)]
    zones = (
        polygon_zone("sq", square),
        polygon_zone("tri", triangle),
        circle_zone("c", 8.515, 47.315, 40.0),
    )
    _check_clearance(zones, samples=80, drift_mps=0.0, min_clearance_m=50.0, ends=(s, e))


def test_min_clearance_must_be_finite_and_not_negative() -> None:
    m = mission(START, END, zones=(circle_zone("c", 11.5, 45.7, 5000.0),))
    frame = LocalFrame.for_endpoints(START, END)
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(MissionValidationError) as err:
            expand_zones(replace(m, vehicle=replace(m.vehicle, min_clearance_m=bad)), frame)
        assert err.value.errors[0].field == ("vehicle", "min_clearance_m")


def test_circle_polygon_contains_true_circle() -> None:
    m = mission(START, END, zones=(circle_zone("c", 11.5, 45.7, 12000.0),), drift_mps=0.0)
    frame = LocalFrame.for_endpoints(START, END)
    zones = expand_zones(m, frame)
    lon, lat, _ = GEOD.fwd(
        np.full(3600, 11.5), np.full(3600, 45.7), np.linspace(0, 360, 3600), np.full(3600, 12000.0)
    )
    x, y = frame.to_xy(lon, lat)
    assert np.all(shapely.contains_xy(zones.zones[0].original, x, y))
    assert zones.zones[0].clearance_m == 0.0


def test_overlapping_zones_merge_and_vertex_nodes_sit_outside() -> None:
    """Point mode: every vertex node 0.5 m outside its corner (fillet mode moves them out
    by what the arcs need, tests/test_corner_nodes.py)."""
    a = circle_zone("a", 11.5, 45.7, 10000.0)
    b = polygon_zone("b", [(11.55, 45.65), (11.9, 45.65), (11.9, 45.8), (11.55, 45.8)])
    m = mission(START, END, zones=(a, b), turn_model="point")
    frame = LocalFrame.for_endpoints(START, END)
    zones = expand_zones(m, frame)
    assert len(shapely.get_parts(zones.merged)) == 1
    for z in zones.zones:
        assert shapely.covers(shapely.buffer(zones.merged, 1e-6), z.expanded)
        assert shapely.covers(z.expanded, z.original)
    v = zones.vertex_xy
    assert v.shape[0] > 0
    assert not np.any(shapely.intersects_xy(zones.merged, v[:, 0], v[:, 1]))
    dist = shapely.distance(shapely.points(v), zones.merged)
    assert np.all(dist < 0.51) and np.all(dist > 0.0)
    assert zones.n_segments == len(shapely.get_coordinates(zones.merged)) - len(
        shapely.get_parts(shapely.get_rings(zones.merged))
    )


@pytest.mark.parametrize("which", ["start", "end"])
def test_start_or_end_inside_expanded_zone_is_an_error(which: str) -> None:
    pt = START if which == "start" else END
    # the circle misses the point by 50 m, but its expansion (> 140 m) covers it
    lon, lat, _ = GEOD.fwd(pt[0], pt[1], 90.0, 5050.0)
    m = mission(START, END, zones=(circle_zone("blocker", lon, lat, 5000.0),), drift_mps=0.5)
    with pytest.raises(MissionValidationError) as err:
        build_graph(m)
    fe = err.value.errors[0]
    assert fe.field == (m.start_field if which == "start" else m.end_field)
    assert "blocker" in fe.detail


def test_aoi_and_waypoint_inside_original_zone_are_dropped_with_warning() -> None:
    zone = circle_zone("z", 11.5, 45.7, 10000.0)
    aois = (
        AreaOfInterest("in", ("mission", "features", 3), 11.5, 45.72, 1000.0, 0.5),
        AreaOfInterest("out", ("mission", "features", 4), 12.3, 46.0, 1000.0, 0.9),
    )
    wps = (ManualWaypoint("w", ("mission", "features", 5), 11.52, 45.7),)
    g = build_graph(mission(START, END, zones=(zone,), aois=aois, waypoints=wps))
    codes = {(w.code, w.field) for w in g.warnings}
    assert ("aoi-inside-nogo", ("mission", "features", 3)) in codes
    assert ("waypoint-inside-nogo", ("mission", "features", 5)) in codes
    assert all("'z'" in w.detail for w in g.warnings)
    kept = g.aoi_index[g.aoi_index >= 0]
    assert kept.tolist() == [1]
    node = g.lonlat[g.aoi_index == 1][0]
    assert np.allclose(node, (12.3, 46.0))
    assert not np.any(g.waypoint_index >= 0)


def test_min_distance_to_original_is_a_lower_bound() -> None:
    zone = circle_zone("z", 11.5, 45.7, 10000.0)
    m = mission(START, END, zones=(zone,))
    frame = LocalFrame.for_endpoints(START, END)
    zones = expand_zones(m, frame)
    lon, lat, _ = GEOD.fwd(11.5, 45.7, 30.0, 25000.0)
    xy = np.column_stack(frame.to_xy([lon, lon + 0.01], [lat, lat]))
    est = zones.min_distance_to_original_m(xy)
    assert 0 < est <= 15000.0 + 1e-6
    assert est > 15000.0 * 0.99


def test_zone_beyond_the_local_plane_is_named() -> None:
    near = polygon_zone("near", [(10.4, 45.1), (10.6, 45.1), (10.6, 45.3)])
    far = polygon_zone("far", [(60.0, 10.0), (61.0, 10.0), (61.0, 11.0)])
    m = mission((10.0, 45.0), (11.0, 45.5), zones=(near, far))
    with pytest.raises(MissionValidationError) as err:
        build_graph(m)
    assert err.value.errors[0].field == ("zones", "far")
    assert "'far'" in err.value.errors[0].detail
