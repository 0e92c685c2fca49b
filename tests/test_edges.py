"""Edge feasibility against shapely with legs densified along the geodesic; degenerate cases."""

from __future__ import annotations

import numpy as np
import shapely
from _missions import (
    GEOD,
    circle_zone,
    geodesic_polyline_xy,
    interior_overlap_m,
    mission,
    polygon_zone,
)

from planner_core.edges import candidate_pairs, feasible_pairs, reference_point
from planner_core.graph import build_graph
from planner_core.zones import ZoneGeometry, assemble_zones


def _plane_zones(*polys: shapely.Polygon):  # type: ignore[no-untyped-def]
    geoms = [ZoneGeometry(f"p{i}", f"/p/{i}", p, p, 0.0, 0.0, 0.0) for i, p in enumerate(polys)]
    return assemble_zones(geoms)


def test_brute_force_small_graph_matches_shapely() -> None:
    zones = (
        circle_zone("c", 10.5, 45.4, 9000.0),
        polygon_zone(
            "u",
            [
                (10.7, 45.5),
                (10.8, 45.5),
                (10.8, 45.7),
                (10.9, 45.7),
                (10.9, 45.5),
                (11.0, 45.5),
                (11.0, 45.8),
                (10.7, 45.8),
            ],
        ),
    )
    m = mission((10.0, 45.0), (11.2, 45.9), zones=zones, turn_radius_m=12000.0, points_per_ring=6)
    g = build_graph(m)
    n = g.n_nodes
    assert 20 < n < 200
    i, j = candidate_pairs(n, 0, n - 1)
    lines = geodesic_polyline_xy(g.frame, g.lonlat[i], g.lonlat[j], n=20)
    overlap = interior_overlap_m(lines, g.zones.merged)
    feasible = set(zip(g.src.tolist(), g.dst.tolist(), strict=True))
    kept = np.array([(a, b) in feasible for a, b in zip(i.tolist(), j.tolist(), strict=True)])
    assert np.all(overlap[kept] < 1e-3)  # kept legs never enter the expanded zones
    assert np.all(overlap[~kept] > 0.0)  # rejected legs really do cross
    assert (~kept).sum() > 0 and kept.sum() > 0


def test_edge_arrays_and_order() -> None:
    m = mission(
        (10.0, 45.0),
        (11.2, 45.9),
        zones=(circle_zone("c", 10.5, 45.4, 9000.0),),
        turn_radius_m=12000.0,
    )
    g = build_graph(m)
    assert np.all(g.src < g.dst)
    order = np.lexsort((g.dst, g.src))
    assert np.array_equal(order, np.arange(g.n_edges))
    assert np.allclose(g.lonlat[0], m.start) and np.allclose(g.lonlat[-1], m.end)
    az12, az21, d = GEOD.inv(
        g.lonlat[g.src, 0], g.lonlat[g.src, 1], g.lonlat[g.dst, 0], g.lonlat[g.dst, 1]
    )
    assert np.allclose(g.length_m, d)
    assert np.allclose(np.cos(np.radians(g.azimuth_departure_deg - az12)), 1.0)
    assert np.allclose(np.cos(np.radians(g.azimuth_arrival_deg - az21 - 180.0)), 1.0)
    for a in (g.azimuth_departure_deg, g.azimuth_arrival_deg):
        assert np.all((a >= 0) & (a < 360))
    rlon, rlat = reference_point(m.start, m.end, m.vehicle.max_range_m)
    _, _, dref = GEOD.inv(
        np.full(g.n_nodes - 2, rlon),
        np.full(g.n_nodes - 2, rlat),
        g.lonlat[1:-1, 0],
        g.lonlat[1:-1, 1],
    )
    assert np.all(np.diff(dref) >= 0)
    _, _, dfr = GEOD.inv(*m.end, rlon, rlat)
    assert abs(dfr - m.vehicle.max_range_m) < 1e-3


def test_degenerate_legs_through_vertices_and_along_edges() -> None:
    sq = shapely.Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    zones = _plane_zones(sq)
    xy = np.array(
        [
            [-5.0, -5.0],  # 0
            [15.0, 15.0],  # 1: 0->1 passes through two opposite corners: crosses the interior
            [-5.0, 0.0],  # 2
            [15.0, 0.0],  # 3: 2->3 runs along the bottom edge: touches only
            [-5.0, 15.0],  # 4: 4->1 along y=15 misses
            [5.0, -5.0],  # 5: 5->? vertical through the square
            [5.0, 20.0],  # 6
            [-5.0, 5.0],  # 7: 7->... touches corner (0, 10)? 7->(-5,15) no
        ]
    )
    src, dst, cand, exact = feasible_pairs(xy, zones)
    ok = set(zip(src.tolist(), dst.tolist(), strict=True))
    assert cand == 28
    assert (0, 1) not in ok
    assert (2, 3) in ok
    assert (1, 4) in ok
    assert (5, 6) not in ok
    assert exact >= 2  # the vertex / edge contacts went through the exact test
    # oracle: shapely on every pair
    i, j = candidate_pairs(len(xy), 0, len(xy) - 1)
    lines = shapely.linestrings(np.stack([xy[i], xy[j]], axis=1))
    crosses = shapely.relate_pattern(lines, zones.merged, "T********")
    assert {(a, b) for a, b, c in zip(i.tolist(), j.tolist(), crosses, strict=True) if not c} == ok


def test_many_random_legs_against_holed_concave_zone() -> None:
    shell = [(0, 0), (100, 0), (100, 100), (60, 100), (60, 40), (40, 40), (40, 100), (0, 100)]
    poly = shapely.Polygon(shell, [[(10, 10), (30, 10), (30, 30), (10, 30)]])
    zones = _plane_zones(poly, shapely.Point(150, 50).buffer(20))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-20, 180, (400, 2))
    pts = np.vstack(
        [
            pts[~shapely.contains_xy(zones.merged, pts[:, 0], pts[:, 1])],
            shapely.get_coordinates(zones.merged)[:20],
        ]
    )
    src, dst, _, _ = feasible_pairs(pts, zones)
    i, j = candidate_pairs(len(pts), 0, len(pts) - 1)
    crosses = shapely.relate_pattern(
        shapely.linestrings(np.stack([pts[i], pts[j]], axis=1)), zones.merged, "T********"
    )
    assert np.array_equal(np.stack([src, dst]), np.stack([i[~crosses], j[~crosses]]))
