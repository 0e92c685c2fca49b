"""Fillet-mode vertex nodes: a route wrapping a convex corner through its node(s), flown with
fillets of the turn radius, clears the expanded zone (independent shapely geometry)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from _missions import GEOD, circle_zone, mission, polygon_zone

from planner_core.edges import candidate_pairs, feasible_pairs, feasible_pairs_reference
from planner_core.geodesy import LocalFrame
from planner_core.graph import build_graph
from planner_core.nodes import DUPLICATE_M, NodeKind
from planner_core.zones import ExpandedZones, ZoneGeometry, assemble_zones, expand_zones

OFFSET = 0.5  # vertex_offset_m
TOL = 1e-3  # the test's allowance (m)
SAGITTA = 1e-4  # largest chord sagitta of the densified arcs (m)

#: (R m, alpha deg): the three scales of the brief, plus a 60-degree small vehicle
SCALES = [(6000.0, 60.0), (6000.0, 90.0), (80.0, 90.0), (5.0, 90.0), (5.0, 60.0), (5.0, 8.0)]


def _triangle(apex_deg: float, size: float) -> shapely.Polygon:
    """Isosceles triangle of apex angle ``apex_deg`` (exterior angle 180 - apex there)."""
    h = size / math.tan(math.radians(apex_deg) / 2.0)
    return shapely.Polygon([(0.0, 0.0), (h, -size), (h, size)])


SHAPES = {
    "box": shapely.box(0.0, 0.0, 1000.0, 600.0),
    "small-box": shapely.box(0.0, 0.0, 40.0, 30.0),
    "triangle-30": _triangle(30.0, 300.0),  # phi = 150 deg at the apex
    "triangle-50-60-70": shapely.Polygon([(0.0, 0.0), (900.0, 0.0), (300.0, 700.0)]),
    "triangle-sliver": _triangle(40.0, 20.0),
    "wall": shapely.box(0.0, 0.0, 3000.0, 20.0),
    "diagonal-wall": shapely.Polygon([(0.0, 0.0), (2000.0, 1500.0), (1990.0, 1510.0)]),
    "circle-32": shapely.Point(100.0, -50.0).buffer(800.0, quad_segs=8),
    "circle-32-small": shapely.Point(0.0, 0.0).buffer(15.0, quad_segs=8),
}


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.hypot(v[0], v[1]), dtype=np.float64)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """Signed heading change (rad, left positive) from direction a to direction b."""
    return math.atan2(_cross(a, b), float(a @ b))


def _rings(poly: shapely.Polygon) -> list[np.ndarray]:
    """Distinct vertices of each ring, interior (of the zone) on the left of travel."""
    p = shapely.orient_polygons(poly)
    return [np.asarray(r.coords)[:-1, :2] for r in [p.exterior, *p.interiors]]


def _corners(zones: ExpandedZones) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(prev, vertex, next, nodes) of every vertex of the merged zones, nodes found through
    ``vertex_ring_index`` after matching the vertex to ``ring_xy`` by coordinates."""
    out = []
    for part in shapely.get_parts(zones.merged):
        for ring in _rings(part):
            for k in range(ring.shape[0]):
                v = ring[k]
                hit = np.flatnonzero(np.all(np.abs(zones.ring_xy - v) <= 1e-9, axis=1))
                assert hit.shape[0] == 1
                nodes = zones.vertex_xy[zones.vertex_ring_index == hit[0]]
                out.append((ring[k - 1], v, ring[(k + 1) % ring.shape[0]], nodes))
    return out


def _arc(centre: np.ndarray, a: np.ndarray, theta: float, r: float) -> np.ndarray:
    """Points of the left-turning arc of radius r from a around centre by theta (rad), with
    chord sagitta below SAGITTA."""
    n = max(2, math.ceil(theta / math.sqrt(8.0 * SAGITTA / r)) + 1)
    a0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
    ang = a0 + np.linspace(0.0, theta, n)
    return np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)])


def _wrap_path(
    nodes: np.ndarray, u_in: np.ndarray, u_out: np.ndarray, r: float, stub: tuple[float, float]
) -> tuple[np.ndarray, list[float], list[float]]:
    """The flown path of a route arriving along ``u_in``, through ``nodes`` in order, leaving
    along ``u_out``: stub, fillet at each node, straight pieces, stub. Also the turns (rad)
    and the leg lengths between consecutive nodes."""
    heads = [u_in] + [_unit(nodes[i + 1] - nodes[i]) for i in range(len(nodes) - 1)] + [u_out]
    turns = [_turn(heads[i], heads[i + 1]) for i in range(len(nodes))]
    pieces = []
    for i, (p, theta) in enumerate(zip(nodes, turns, strict=True)):
        t = r * math.tan(theta / 2.0)
        a = p - t * heads[i]
        left = np.array([-heads[i][1], heads[i][0]])
        arc = _arc(a + r * left, a, theta, r)
        if i == 0:
            pieces.append((a - stub[0] * u_in)[None, :])
        pieces.append(arc)
    pieces.append((pieces[-1][-1] + stub[1] * u_out)[None, :])
    legs = [float(np.hypot(*(nodes[i + 1] - nodes[i]))) for i in range(len(nodes) - 1)]
    return np.vstack(pieces), turns, legs


def _sorted_nodes(nodes: np.ndarray, v: np.ndarray, bis: np.ndarray) -> np.ndarray:
    """Nodes in the order a route wraps the corner: counter-clockwise around the vertex, the
    angles measured from the outward bisector (none lies on the inward one)."""
    w = nodes - v
    ang = np.arctan2(bis[0] * w[:, 1] - bis[1] * w[:, 0], w @ bis)
    return nodes[np.argsort(ang)]


def _check_corners(zones: ExpandedZones, r: float, alpha_deg: float, *, paths: bool = True) -> int:
    """Every convex corner: node count, turns <= alpha, legs fit their tangents, and (with
    ``paths``) the flown path >= OFFSET - TOL from the zones, the fillet circle holding the
    edge pieces within its span (one node). Reflex corners: the point-mode node. Returns
    the number of convex corners."""
    alpha = math.radians(alpha_deg)
    seen = 0
    for prev, v, nxt, nodes in _corners(zones):
        u_in, u_out = _unit(v - prev), _unit(nxt - v)
        n_in = np.array([u_in[1], -u_in[0]])
        bis = _unit(n_in + np.array([u_out[1], -u_out[0]]))
        phi = _turn(u_in, u_out)
        if phi <= 0.0:
            assert nodes.shape[0] == 1
            assert np.allclose(nodes[0], v + OFFSET * bis, rtol=0, atol=1e-9)
            continue
        seen += 1
        single = r * (1.0 / math.cos(phi / 2.0) - 1.0) + OFFSET
        if phi <= alpha + 1e-12:
            assert nodes.shape[0] == (2 if single > 3.0 * r else 1)
        else:  # the fewest nodes turning at most alpha each
            assert nodes.shape[0] in {math.ceil(phi / alpha - 1e-6), math.ceil(phi / alpha + 1e-6)}
        nodes = _sorted_nodes(nodes, v, bis)
        stub = (0.5 * float(np.hypot(*(v - prev))), 0.5 * float(np.hypot(*(nxt - v))))
        path, turns, legs = _wrap_path(nodes, u_in, u_out, r, stub)
        assert min(turns) > 0.0
        assert max(turns) <= alpha
        assert math.isclose(sum(turns), phi, abs_tol=1e-9)
        for i, length in enumerate(legs):
            assert r * (math.tan(turns[i] / 2.0) + math.tan(turns[i + 1] / 2.0)) < length
        if not paths:
            continue
        line = shapely.LineString(path)
        assert float(shapely.distance(line, zones.merged)) >= OFFSET - TOL
        assert min(legs, default=math.inf) > DUPLICATE_M  # node generation keeps them all
        if min(legs, default=math.inf) > 3.0:
            # tight: it does not fly wide (beyond the surplus for the plane's distortion k - 1)
            wide = 2e-3 + (2e-6 + 10.0 * (zones.scale_bound - 1.0)) * r
            assert float(shapely.distance(line, shapely.Point(v))) <= OFFSET + wide
        if nodes.shape[0] == 1:
            _check_fillet_circle(prev, v, nxt, nodes[0], phi, r, zones.scale_bound)
    return seen


def _check_fillet_circle(
    prev: np.ndarray,
    v: np.ndarray,
    nxt: np.ndarray,
    node: np.ndarray,
    phi: float,
    r: float,
    k: float,
) -> None:
    """The single node's fillet: its midpoint passes the vertex at OFFSET, and the adjacent
    edge pieces within the arc's angular span lie inside its circle, OFFSET from the arc."""
    bis = _unit(node - v)
    centre = node - r / math.cos(phi / 2.0) * bis
    # R - OFFSET in the plane; in a mission's plane a little less (nodes for radius R k)
    low = r - OFFSET - 1e-6 - (k - 1.0) * r / math.cos(phi / 2.0)
    assert low <= float(np.hypot(*(centre - v))) <= r - OFFSET + 1e-6 + 1e-12 * r
    far = 10.0 * (r + float(np.hypot(*(nxt - prev))))
    a0 = math.atan2(bis[1], bis[0])
    ang = a0 + np.linspace(-phi / 2.0, phi / 2.0, 181)
    wedge = shapely.Polygon(
        np.vstack([centre, centre + far * np.column_stack([np.cos(ang), np.sin(ang)])])
    )
    pieces = shapely.intersection(shapely.LineString([prev, v, nxt]), wedge)
    pts = shapely.get_coordinates(pieces)
    assert pts.shape[0] > 0
    assert np.max(np.hypot(*(pts - centre).T)) <= r - OFFSET + 1e-6 + 1e-12 * r


def _plane_zones(poly: shapely.Geometry, r: float, alpha: float) -> ExpandedZones:
    return assemble_zones(
        [ZoneGeometry("z", ("z",), poly, poly, 0.0)],
        turn_radius_m=r,
        max_turn_deg=alpha,
        fillet_turns=True,
    )


@pytest.mark.parametrize(("r", "alpha"), SCALES)
@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_wrapping_fillets_clear_plane_shapes(shape: str, r: float, alpha: float) -> None:
    zones = _plane_zones(SHAPES[shape], r, alpha)
    assert zones.vertex_ring_index.dtype == np.int64
    assert zones.vertex_ring_index.shape == (zones.vertex_xy.shape[0],)
    assert np.all(np.diff(zones.vertex_ring_index) >= 0)
    assert set(zones.vertex_ring_index.tolist()) == set(range(zones.ring_xy.shape[0]))
    assert _check_corners(zones, r, alpha) == zones.ring_xy.shape[0]  # convex shapes


@pytest.mark.parametrize(("r", "alpha"), [(80.0, 180.0), (5.0, 180.0), (6000.0, 170.0)])
def test_a_spike_node_beyond_three_radii_is_split_in_two(r: float, alpha: float) -> None:
    zones = _plane_zones(_triangle(14.0, 400.0), r, alpha)  # phi = 166 deg at the apex
    assert _check_corners(zones, r, alpha) == 3
    apex = np.flatnonzero(np.all(zones.ring_xy == 0.0, axis=1))[0]
    nodes = zones.vertex_xy[zones.vertex_ring_index == apex]
    assert nodes.shape[0] == 2
    assert np.all(np.hypot(nodes[:, 0], nodes[:, 1]) <= 3.0 * r)


@pytest.mark.parametrize(("r", "alpha"), SCALES)
def test_reflex_corners_and_holes_keep_the_point_nodes(r: float, alpha: float) -> None:
    ell = shapely.Polygon([(0, 0), (2000, 0), (2000, 500), (500, 500), (500, 1800), (0, 1800)])
    frame = shapely.box(3000, 0, 5000, 2000).difference(shapely.box(3500, 500, 4500, 1500))
    zones = _plane_zones(shapely.union_all([ell, frame]), r, alpha)
    # the ell's reflex vertex and the square hole's four corners are reflex from outside;
    # a big fillet around the ell's convex corners may hit its other arm (no path check)
    assert _check_corners(zones, r, alpha, paths=r < 100.0) == zones.ring_xy.shape[0] - 5
    point = assemble_zones([ZoneGeometry("z", ("z",), g, g, 0.0) for g in (ell, frame)])
    reflex = [i for i in range(point.ring_xy.shape[0]) if np.sum(zones.vertex_ring_index == i) == 1]
    assert len(reflex) >= 5


def _old_vertex_xy(zones: ExpandedZones) -> np.ndarray:
    """The point-mode nodes by the original formula (each vertex 0.5 m out on its bisector)."""
    out = []
    for part in shapely.get_parts(zones.merged):
        for v in _rings(part):
            e_in = v - np.roll(v, 1, axis=0)
            e_out = np.roll(v, -1, axis=0) - v
            n_in = np.column_stack([e_in[:, 1], -e_in[:, 0]])
            n_out = np.column_stack([e_out[:, 1], -e_out[:, 0]])
            n_in /= np.maximum(np.hypot(n_in[:, 0], n_in[:, 1]), 1e-300)[:, None]
            n_out /= np.maximum(np.hypot(n_out[:, 0], n_out[:, 1]), 1e-300)[:, None]
            bis = n_in + n_out
            norm = np.hypot(bis[:, 0], bis[:, 1])
            bis[norm < 1e-9] = n_in[norm < 1e-9]
            norm[norm < 1e-9] = 1.0
            out.append(v + OFFSET * bis / norm[:, None])
    return np.concatenate(out)


START, END = (10.0, 45.0), (13.0, 46.5)
ZONES = (
    circle_zone("c", 11.5, 45.7, 6000.0),
    polygon_zone("box", [(12.0, 46.0), (12.3, 46.0), (12.3, 46.2), (12.0, 46.2)]),
    polygon_zone("tri", [(10.6, 45.9), (11.0, 46.0), (10.62, 45.95)]),
)


@pytest.mark.parametrize(
    "options",
    [{"turn_model": "point"}, {"algorithm": "paper"}, {"turn_model": "point", "routes": 1}],
)
def test_point_mode_keeps_the_old_vertex_nodes(options: dict[str, object]) -> None:
    m = mission(START, END, zones=ZONES, **options)
    assert not m.options.fillet_turns
    zones = expand_zones(m, LocalFrame.for_endpoints(START, END))
    assert np.array_equal(zones.vertex_xy, _old_vertex_xy(zones))
    assert np.array_equal(zones.vertex_ring_index, np.arange(zones.ring_xy.shape[0]))


@pytest.mark.parametrize(
    ("r", "alpha"), [(6000.0, 60.0), (6000.0, 90.0), (80.0, 90.0), (5.0, 90.0)]
)
def test_mission_zones_read_radius_turn_limit_and_mode(r: float, alpha: float) -> None:
    m = mission(START, END, zones=ZONES, turn_radius_m=r)
    m = replace(m, vehicle=replace(m.vehicle, max_turn_deg=alpha))
    assert m.options.fillet_turns
    zones = expand_zones(m, LocalFrame.for_endpoints(START, END))
    assert zones.scale_bound > 1.0
    assert zones.vertex_xy.shape[0] > zones.ring_xy.shape[0] or r < 100.0
    # the flown radius R is at most R * scale_bound in the plane: the check uses R
    assert _check_corners(zones, r, alpha) == zones.ring_xy.shape[0]


@pytest.mark.parametrize(("r", "alpha"), [(80.0, 60.0), (300.0, 90.0), (5.0, 90.0)])
def test_feasibility_with_far_vertex_nodes_matches_reference_and_shapely(
    r: float, alpha: float
) -> None:
    rng = np.random.default_rng(int(r))
    polys = [
        shapely.box(0, 0, 300, 200),
        _triangle(30.0, 60.0),
        shapely.box(400, -300, 1400, -290),
        shapely.Point(700, 400).buffer(120, quad_segs=8),
        shapely.Polygon([(900, 0), (1200, 0), (1200, 300), (1050, 100)]),
    ]
    zones = assemble_zones(
        [ZoneGeometry(f"p{i}", ("p", i), p, p, 0.0) for i, p in enumerate(polys)],
        turn_radius_m=r,
        max_turn_deg=alpha,
        fillet_turns=True,
    )
    pts = np.vstack([rng.uniform(-500, 1700, (80, 2)), zones.vertex_xy])
    pts = pts[~zones.contains_xy(pts)]
    assert pts.shape[0] > 100
    src, dst, _, _ = feasible_pairs(pts, zones)
    rs, rd, _, _ = feasible_pairs_reference(pts, zones)
    assert np.array_equal(src, rs) and np.array_equal(dst, rd)
    i, j = candidate_pairs(len(pts), 0, len(pts) - 1)
    crosses = shapely.relate_pattern(
        shapely.linestrings(np.stack([pts[i], pts[j]], axis=1)), zones.merged, "T********"
    )
    assert np.array_equal(src, i[~crosses]) and np.array_equal(dst, j[~crosses])


@pytest.mark.parametrize(("r", "alpha"), [(5.0, 8.0), (80.0, 20.0), (6000.0, 60.0)])
def test_graph_keeps_every_corner_node_outside_the_zones_and_in_range(
    r: float, alpha: float
) -> None:
    m = mission(START, END, zones=ZONES, turn_radius_m=r, ring_spacing_m=20000.0)
    m = replace(m, vehicle=replace(m.vehicle, max_turn_deg=alpha))
    g = build_graph(m)
    vx = g.zones.vertex_xy
    lon, lat = g.frame.to_lonlat(vx[:, 0], vx[:, 1])
    d_start = GEOD.inv(np.full(lon.shape, START[0]), np.full(lon.shape, START[1]), lon, lat)[2]
    d_end = GEOD.inv(lon, lat, np.full(lon.shape, END[0]), np.full(lon.shape, END[1]))[2]
    usable = ~g.zones.contains_xy(vx) & (d_start + d_end <= m.vehicle.max_range_m)
    usable &= d_start >= m.vehicle.takeoff_clearance
    assert int(np.count_nonzero(g.kinds == NodeKind.NOGO_VERTEX)) == int(np.count_nonzero(usable))
    assert int(np.count_nonzero(usable)) > g.zones.ring_xy.shape[0] // 2
