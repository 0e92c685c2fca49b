"""Edge feasibility against shapely with legs densified along the geodesic; degenerate cases."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from _missions import (
    GEOD,
    circle_zone,
    geodesic_polyline_xy,
    interior_overlap_m,
    load_example,
    mission,
    polygon_zone,
)

from planner_core.edges import (
    candidate_pairs,
    feasible_pairs,
    feasible_pairs_reference,
    reference_point,
)
from planner_core.graph import build_graph
from planner_core.zones import ZoneGeometry, assemble_zones


def _plane_zones(*polys: shapely.Polygon):  # type: ignore[no-untyped-def]
    geoms = [ZoneGeometry(f"p{i}", ("p", i), p, p, 0.0) for i, p in enumerate(polys)]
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


def _grid_scene(seed: int, offset: tuple[float, float] = (0.0, 0.0)):  # type: ignore[no-untyped-def]
    """Unions of unit squares on an integer grid (holes, concave parts, corner contacts) and
    grid nodes outside their interior: legs run along edges and through vertices."""
    rng = np.random.default_rng(seed)
    cells = rng.random((10, 10)) < 0.3
    ox, oy = offset
    squares = [
        shapely.box(ox + x, oy + y, ox + x + 1, oy + y + 1)
        for x, y in zip(*np.nonzero(cells), strict=True)
    ]
    zones = _plane_zones(*squares)
    g = np.arange(-1, 12, dtype=np.float64)
    pts = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + np.array([ox, oy])
    half = rng.uniform(-1, 12, (40, 2)).round(1) + np.array([ox, oy])
    pts = np.vstack([pts, half, zones.vertex_xy])
    pts = pts[~zones.contains_xy(pts)]
    return pts[rng.permutation(pts.shape[0])[:170]], zones


def _star_scene(seed: int):  # type: ignore[no-untyped-def]
    """Random star-shaped (concave) polygons, a holed one and circles, with their vertex nodes,
    boundary vertices, points on edge extensions and random points as nodes."""
    rng = np.random.default_rng(seed)
    polys = []
    for _ in range(4):
        c = rng.uniform(0, 1000, 2)
        k = int(rng.integers(3, 12))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = rng.uniform(20, 150, k)
        polys.append(
            shapely.Polygon(c + np.column_stack([np.cos(ang), np.sin(ang)]) * rad[:, None])
        )
    polys.append(shapely.Point(rng.uniform(0, 1000, 2)).buffer(60, quad_segs=4))
    holed = shapely.box(600, 600, 800, 800).difference(shapely.box(650, 650, 750, 750))
    polys.append(holed)
    polys = [shapely.make_valid(p) for p in polys]
    zones = _plane_zones(*[q for p in polys for q in shapely.get_parts(p)])
    verts = shapely.get_coordinates(zones.merged)
    a, b = zones.seg_a, zones.seg_b
    ext = np.vstack([b + (b - a) * 0.5, a - (b - a) * 1.5])  # on the edges' lines
    pts = np.vstack([rng.uniform(-100, 1100, (120, 2)), verts[:25], ext[:40], zones.vertex_xy])
    pts = pts[~zones.contains_xy(pts)]
    return pts[rng.permutation(pts.shape[0])[:220]], zones


def _oracle_feasible(pts: np.ndarray, zones) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    i, j = candidate_pairs(len(pts), 0, len(pts) - 1)
    crosses = shapely.relate_pattern(
        shapely.linestrings(np.stack([pts[i], pts[j]], axis=1)), zones.merged, "T********"
    )
    return i[~crosses], j[~crosses]


@pytest.mark.parametrize("seed", range(6))
def test_fast_feasibility_matches_reference_and_shapely_on_grid_scenes(seed: int) -> None:
    # a far offset checks the certificates' rounding margins on large coordinates
    offset = (0.0, 0.0) if seed % 2 == 0 else (1_234_567.0, -987_654.0)
    pts, zones = _grid_scene(seed, offset)
    src, dst, cand, _ = feasible_pairs(pts, zones)
    rs, rd, rcand, _ = feasible_pairs_reference(pts, zones)
    assert cand == rcand == len(pts) * (len(pts) - 1) // 2
    assert np.array_equal(src, rs) and np.array_equal(dst, rd)
    os_, od = _oracle_feasible(pts, zones)
    assert np.array_equal(src, os_) and np.array_equal(dst, od)


@pytest.mark.parametrize("seed", range(6))
def test_fast_feasibility_matches_reference_and_shapely_on_star_scenes(seed: int) -> None:
    pts, zones = _star_scene(seed)
    src, dst, _, _ = feasible_pairs(pts, zones)
    rs, rd, _, _ = feasible_pairs_reference(pts, zones)
    assert np.array_equal(src, rs) and np.array_equal(dst, rd)
    os_, od = _oracle_feasible(pts, zones)
    assert np.array_equal(src, os_) and np.array_equal(dst, od)


def test_fast_feasibility_matches_reference_on_examples() -> None:
    for name in ("paper_scenario.json",):
        g = build_graph(load_example(name))
        rs, rd, _, _ = feasible_pairs_reference(g.xy, g.zones)
        assert np.array_equal(g.src, rs) and np.array_equal(g.dst, rd)


def test_fast_feasibility_small_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    import planner_core.edges as edges

    pts, zones = _star_scene(11)
    monkeypatch.setattr(edges, "_BLOCK_ELEMS", 7)  # one row per block, ragged sizes
    src, dst, _, _ = feasible_pairs(pts, zones)
    os_, od = _oracle_feasible(pts, zones)
    assert np.array_equal(src, os_) and np.array_equal(dst, od)


@pytest.mark.parametrize("offset", [0.0, 1_500_000.0])
def test_fast_feasibility_near_tangent_legs(offset: float) -> None:
    # legs passing a vertex at 0 / 1e-7 .. 1e-2 m on either side, from 1 m to 300 km away
    o = np.array([offset, -offset / 2])
    poly = shapely.Polygon(np.array([(0, 0), (400, -30), (500, 300), (100, 350)]) + o)
    zones = _plane_zones(poly)
    rng = np.random.default_rng(5)
    verts = np.asarray(poly.exterior.coords)[:-1]
    pts = [verts]
    for v in verts:
        for dist in (1.0, 50.0, 3e3, 3e5):
            ang = rng.uniform(0, 2 * np.pi, 3)
            u = np.column_stack([np.cos(ang), np.sin(ang)])
            nrm = np.column_stack([-u[:, 1], u[:, 0]])
            for gap in (0.0, 1e-7, -1e-7, 1e-4, -1e-4, 1e-2, -1e-2):
                pts.append(v + u * dist + nrm * gap)
                pts.append(v - u * dist * 0.7 + nrm * gap)
    allpts = np.vstack(pts)
    allpts = allpts[~zones.contains_xy(allpts)]
    src, dst, _, _ = feasible_pairs(allpts, zones)
    rs, rd, _, _ = feasible_pairs_reference(allpts, zones)
    assert np.array_equal(src, rs) and np.array_equal(dst, rd)
    os_, od = _oracle_feasible(allpts, zones)
    assert np.array_equal(src, os_) and np.array_equal(dst, od)


def test_compiled_feasibility_matches_reference_on_dense_example() -> None:
    # the compiled certificate / segment-test loop against the numpy + GEOS reference on
    # the dense example's geometry (every second node: ~1000 nodes, ~480k pairs)
    g = build_graph(load_example("dense_scenario.json"))
    xy = g.xy[::2]
    src, dst, cand, _ = feasible_pairs(xy, g.zones)
    rs, rd, rcand, _ = feasible_pairs_reference(xy, g.zones)
    assert cand == rcand
    assert np.array_equal(src, rs) and np.array_equal(dst, rd)


def test_warm_up_compiles_the_kernel() -> None:
    import math

    from planner_core.edges import warm_up

    assert math.isfinite(warm_up())
