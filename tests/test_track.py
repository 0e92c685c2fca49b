"""The flown track (planner_core.track) against an independent oracle (tests/_track_oracle).

Tolerances (measured, see the oracle's docstring for how it differs): tangent lengths and
track lengths agree within 1e-5 R + 1 mm per turn (measured: 1.1 cm at R = 6 km and 120 deg,
0.25 mm at R = 80 m); the flown track's ``min_clearance_m`` is a lower bound of the oracle's
true clearance and within twice the arc chords' sagitta + 1 % + 0.1 m of it (measured:
under 1 mm at R = 80 m where the nearest point is on a straight part, 1.5 m at R = 600 m
where it is on an arc with a 0.8 m sagitta); the depth of a fillet cutting
into a zone agrees with the oracle's within the sagitta (8.97 m against 8.76 m at R = 300 m).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from _missions import mission, square
from _track_oracle import GEOD, oracle_track, signed_clearance_m
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core import plan
from planner_core.errors import MissionValidationError
from planner_core.mission import NoGoZone
from planner_core.track import build_track, margin_entries, track_clearance_m
from service.formats import render
from service.schemas.response import PlanResponse

SITES = [(10.0, 45.0), (179.999, -20.0), (25.0, 65.0)]  # mid-latitude, antimeridian, 65 N
RADII = [6000.0, 80.0, 5.0]
TURNS = [0.0, 60.0, 120.0]


def _tol(radius_m: float) -> float:
    return 1e-5 * radius_m + 1e-3


def corner(lon: float, lat: float, turn_deg: float, leg_m: float, az0: float = 30.0) -> np.ndarray:
    """Start, waypoint (lon, lat), end: arriving at azimuth az0, leaving turned by turn_deg."""
    s = GEOD.fwd(lon, lat, az0 + 180.0, leg_m)[:2]
    e = GEOD.fwd(lon, lat, az0 + turn_deg, leg_m)[:2]
    return np.array([s, [lon, lat], e], dtype=np.float64)


@pytest.mark.parametrize("site", SITES)
@pytest.mark.parametrize("radius", RADII)
@pytest.mark.parametrize("turn", TURNS)
def test_hand_made_corner_agrees_with_the_oracle(
    site: tuple[float, float], radius: float, turn: float
) -> None:
    ll = corner(*site, turn, 4.0 * radius + 50.0)
    track = build_track(ll, turn_radius_m=radius)
    oracle = oracle_track(ll, radius)
    t = radius * math.tan(math.radians(turn) / 2.0)
    assert track.tangent_lengths_m[0] == pytest.approx(t, abs=_tol(radius))
    assert track.tangent_lengths_m[0] == pytest.approx(oracle.tangent_in_m[0], abs=_tol(radius))
    assert track.tangent_lengths_m[0] == pytest.approx(oracle.tangent_out_m[0], abs=_tol(radius))
    assert track.track_length_m == pytest.approx(oracle.track_length_m, abs=_tol(radius))
    legs = float(np.sum(track.leg_lengths_m))
    expected = legs - 2.0 * t + radius * math.radians(turn)
    assert track.track_length_m == pytest.approx(expected, abs=_tol(radius))
    if turn > 0.0:
        # the arc's middle passes R (1/cos(theta/2) - 1) inside the corner
        fine = build_track(ll, turn_radius_m=radius, densify_m=radius * 1e-7)
        a, b = fine.arc_slices[0]
        arc = fine.lonlat[a:b]
        bulge = float(
            np.min(
                GEOD.inv(np.full(b - a, site[0]), np.full(b - a, site[1]), arc[:, 0], arc[:, 1])[2]
            )
        )
        want = radius * (1.0 / math.cos(math.radians(turn) / 2.0) - 1.0)
        assert bulge == pytest.approx(want, abs=fine.max_sagitta_m + _tol(radius))
        a, b = track.arc_slices[0]
        arc = track.lonlat[a:b]
        # every arc vertex lies on the oracle's geodesic circle
        oracle_arc = oracle.arcs[0]
        for q in arc:
            d = GEOD.inv(
                np.full(len(oracle_arc), q[0]),
                np.full(len(oracle_arc), q[1]),
                oracle_arc[:, 0],
                oracle_arc[:, 1],
            )[2]
            assert float(np.min(d)) < _tol(radius) + radius * 1e-4
    assert np.all(np.abs(track.lonlat[:, 0]) <= 180.0)


def _random_route(rng: np.random.Generator, radius: float) -> np.ndarray:
    lon, lat = float(rng.uniform(-179, 179)), float(rng.uniform(-70, 70))
    az = float(rng.uniform(0, 360))
    pts = [(lon, lat)]
    for _ in range(int(rng.integers(2, 6))):
        leg = float(rng.uniform(4.0, 12.0)) * radius
        lon, lat, _ = GEOD.fwd(lon, lat, az, leg)
        pts.append((float(lon), float(lat)))
        az += float(rng.choice([-1, 1]) * rng.uniform(0.0, 120.0))
    return np.asarray(pts)


@pytest.mark.parametrize("seed", range(12))
def test_generated_routes_agree_with_the_oracle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    radius = float(rng.choice(RADII))
    ll = _random_route(rng, radius)
    track = build_track(ll, turn_radius_m=radius)
    oracle = oracle_track(ll, radius)
    n_turns = len(ll) - 2
    assert not track.clamped.any()
    np.testing.assert_allclose(track.tangent_lengths_m, oracle.tangent_in_m, atol=_tol(radius))
    np.testing.assert_allclose(track.tangent_lengths_m, oracle.tangent_out_m, atol=_tol(radius))
    assert track.track_length_m == pytest.approx(
        oracle.track_length_m, abs=_tol(radius) * max(n_turns, 1)
    )
    assert track.track_length_m <= float(np.sum(track.leg_lengths_m)) + 1e-6


def test_short_leg_clamps_the_tangents_consistently() -> None:
    # two 90-degree turns with R = 5 km around a 2.2 km leg (the leg-shorter-than-turns case)
    ll = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.02], [1.0, 0.02]])
    track = build_track(ll, turn_radius_m=5000.0)
    assert track.clamped.tolist() == [True, True]
    assert track.tangent_lengths_m.sum() == pytest.approx(track.leg_lengths_m[1], rel=1e-9)
    assert np.all(track.arc_radii_m < 5000.0)
    theta = np.radians(track.turn_angles_deg)
    expected = track.leg_lengths_m.sum() - 2 * track.tangent_lengths_m.sum()
    expected += float(np.sum(track.arc_radii_m * theta))
    assert track.track_length_m == pytest.approx(expected)


def test_zero_radius_or_no_turn_is_the_polyline() -> None:
    ll = corner(10.0, 45.0, 60.0, 1000.0)
    track = build_track(ll, turn_radius_m=0.0)
    assert track.track_length_m == pytest.approx(float(np.sum(track.leg_lengths_m)))
    np.testing.assert_array_equal(track.lonlat, ll)
    two = build_track(ll[:2], turn_radius_m=80.0)
    assert two.tangent_lengths_m.size == 0 and two.lonlat.shape == (2, 2)


def test_vertex_budget_coarsens_the_arcs() -> None:
    ll = corner(10.0, 45.0, 120.0, 40_000.0)
    fine = build_track(ll, turn_radius_m=6000.0, densify_m=0.001, max_vertices=50)
    assert fine.lonlat.shape[0] <= 50
    assert fine.track_length_m == pytest.approx(
        build_track(ll, turn_radius_m=6000.0).track_length_m
    )


# --------------------------------------------------------------------------- planned missions


def _box_mission(*, drift: float, radius: float = 300.0, **options: object):  # type: ignore[no-untyped-def]
    """A box the route wraps; point turns unless asked (the arcs then cut its corners)."""
    options.setdefault("turn_model", "point")
    zone = NoGoZone("box", ("zones", "box"), polygons=((square(0.0, 0.0, 0.01),),))
    m = mission(
        (-0.03, -0.004),
        (0.03, 0.002),
        zones=(zone,),
        turn_radius_m=radius,
        drift_mps=drift,
        **options,
    )
    return m, square(0.0, 0.0, 0.01)


def test_corner_cutting_route_warns_with_the_depth_the_oracle_measures() -> None:
    m, ring = _box_mission(drift=0.0, routes=1)
    result = plan(m)
    route = result.routes[0]
    assert route.margin_entries, "the 300 m fillets cut the box corners"
    codes = [w.code for w in result.warnings]
    assert "track-enters-margin" in codes
    warning = next(w for w in result.warnings if w.code == "track-enters-margin")
    assert warning.field == ("vehicle", "turn_radius_m")
    worst = max(e.zone_depth_m for e in route.margin_entries)
    assert f"{worst:.1f} m inside the no-go zone" in warning.detail
    assert route.min_clearance_m == 0.0
    # the oracle's signed clearance is minus the depth: the arcs are inside the zone
    assert route.track is not None
    oracle = oracle_track(route.lonlat, 300.0)
    signed = signed_clearance_m(oracle.points, ring)
    assert signed < 0.0
    assert -signed - 0.05 <= worst <= -signed + route.track.max_sagitta_m + 0.05
    # and the legs alone stay out of it (the route is certified on its legs)
    legs_only = oracle_track(route.lonlat, 1e-6)
    assert signed_clearance_m(legs_only.points, ring) > -1e-3


@pytest.mark.parametrize(("drift", "radius"), [(0.6, 80.0), (0.3, 600.0), (0.6, 300.0)])
def test_track_clearance_is_a_tight_lower_bound_of_the_oracle(drift: float, radius: float) -> None:
    m, ring = _box_mission(drift=drift, radius=radius, routes=2)
    result = plan(m)
    assert result.routes
    for route in result.routes:
        assert route.track is not None and route.min_clearance_m is not None
        truth = signed_clearance_m(oracle_track(route.lonlat, radius).points, ring)
        if truth <= 0.0:  # point turns: an arc inside the zone is reported with its depth
            worst = max(e.zone_depth_m for e in route.margin_entries)
            assert route.min_clearance_m == 0.0
            assert -truth - 0.05 <= worst <= -truth + route.track.max_sagitta_m + 0.05
            continue
        assert route.min_clearance_m <= truth + 1e-3
        slack = 2.0 * route.track.max_sagitta_m + 0.01 * truth + 0.1
        assert route.min_clearance_m >= truth - slack
        assert route.flight_time_s == pytest.approx(
            route.track_length_m / m.vehicle.cruise_speed_mps
        )
        assert route.track_length_m < route.length_m


def test_margin_only_entry_is_reported_outside_the_zone() -> None:
    # with drift the expanded zone is larger; a wide turn cuts the margin, not the zone
    m, _ = _box_mission(drift=0.3, radius=600.0, routes=1)
    result = plan(m)
    route = result.routes[0]
    assert route.track is not None
    entries = margin_entries(route.track, result.graph.zones, result.graph.frame)
    assert entries == list(route.margin_entries)
    for e in entries:
        assert e.depth_m > 0.0 and e.zone_depth_m <= e.depth_m
    clearance = track_clearance_m(route.track, result.graph.zones, result.graph.frame)
    assert clearance == route.min_clearance_m


# --------------------------------------------------------------------------- outputs


def _result(**options: object):  # type: ignore[no-untyped-def]
    m, _ = _box_mission(drift=0.0, routes=2, **options)
    return plan(m)


def test_include_track_feature_round_trips() -> None:
    result = _result(include=frozenset({"track"}))
    doc = json.loads(render(result, fmt="geojson").body)
    PlanResponse.model_validate(doc)
    routes = [f for f in doc["features"] if f["properties"]["role"] == "route"]
    tracks = [f for f in doc["features"] if f["properties"]["role"] == "track"]
    assert len(tracks) == len(routes) == len(result.routes)
    for feat, route in zip(tracks, result.routes, strict=True):
        assert route.track is not None
        assert feat["properties"]["route_rank"] == route.rank
        assert feat["geometry"]["type"] == "LineString"
        np.testing.assert_allclose(feat["geometry"]["coordinates"], route.track.lonlat)
    for feat, route in zip(routes, result.routes, strict=True):
        p = feat["properties"]
        assert p["turn_radius_m"] == 300.0
        assert p["tangent_lengths_m"] == pytest.approx(route.tangent_lengths_m.tolist())
        assert p["track_length_m"] == pytest.approx(route.track_length_m)
        assert p["length_m"] == pytest.approx(route.length_m)
        assert p["min_clearance_m"] == route.min_clearance_m
    plain = json.loads(render(_result(), fmt="geojson").body)
    assert all(f["properties"]["role"] == "route" for f in plain["features"])


def test_track_feature_is_cut_at_the_antimeridian() -> None:
    m = mission(
        (179.9, 0.0),
        (-179.9, 0.02),
        turn_radius_m=300.0,
        drift_mps=0.0,
        routes=1,
        include=frozenset({"track"}),
    )
    result = plan(m)
    doc = json.loads(render(result, fmt="geojson").body)
    track = next(f for f in doc["features"] if f["properties"]["role"] == "track")
    route = next(f for f in doc["features"] if f["properties"]["role"] == "route")
    assert track["geometry"]["type"] == route["geometry"]["type"] == "MultiLineString"
    for part in track["geometry"]["coordinates"]:
        assert all(-180.0 <= lon <= 180.0 for lon, _ in part)


def test_gpx_carries_a_track_per_route() -> None:
    result = _result()
    root = ET.fromstring(render(result, fmt="gpx").body)
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    trks = root.findall("g:trk", ns)
    assert len(trks) == len(root.findall("g:rte", ns)) == len(result.routes)
    children = [c.tag.split("}")[1] for c in root]
    assert children.index("trk") > max(i for i, t in enumerate(children) if t == "rte")
    for trk, route in zip(trks, result.routes, strict=True):
        assert route.track is not None
        assert trk.find("g:number", ns).text == str(route.rank)  # type: ignore[union-attr]
        pts = [(float(p.get("lon")), float(p.get("lat"))) for p in trk.iterfind(".//g:trkpt", ns)]  # type: ignore[arg-type]
        np.testing.assert_allclose(pts, route.track.lonlat, atol=1e-8)


def test_kml_carries_a_track_placemark_per_route() -> None:
    result = _result()
    root = ET.fromstring(render(result, fmt="kml").body)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    for route in result.routes:
        assert route.track is not None
        pm = root.find(f".//k:Placemark[@id='track-{route.rank}']", ns)
        assert pm is not None
        text = pm.find(".//k:LineString/k:coordinates", ns).text  # type: ignore[union-attr]
        coords = np.array([[float(v) for v in c.split(",")[:2]] for c in text.split()])  # type: ignore[union-attr]
        np.testing.assert_allclose(coords, route.track.lonlat, atol=1e-7)


def test_svg_draws_the_track_over_each_route() -> None:
    result = _result()
    root = ET.fromstring(render(result, fmt="svg").body)
    ids = [el.get("id") for el in root.iter()]
    for route in result.routes:
        assert ids.index(f"track-{route.rank}") > ids.index(f"route-{route.rank}")


def test_qgc_acceptance_radius_is_the_tangent_length() -> None:
    result = _result()
    plan_doc = json.loads(render(result, fmt="qgc-plan").body)
    items = plan_doc["mission"]["items"]
    waypoints = [i for i in items if i.get("command") == 16]
    route = result.routes[0]
    assert len(waypoints) == route.waypoint_count > 0
    assert [w["params"][1] for w in waypoints] == pytest.approx(route.tangent_lengths_m.tolist())
    assert items[0]["params"][1] == 0  # the take-off (the landing is a landing pattern)


# --------------------------------------------------------------------------- generated


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lon=st.floats(-180.0, 180.0),
    lat=st.floats(-75.0, 75.0),
    radius=st.sampled_from(RADII),
    az0=st.floats(0.0, 360.0),
    turns=st.lists(st.floats(-150.0, 150.0), min_size=1, max_size=4),
    legs=st.lists(st.floats(3.0, 20.0), min_size=5, max_size=5),
)
def test_generated_polylines_agree_with_the_oracle(
    lon: float,
    lat: float,
    radius: float,
    az0: float,
    turns: list[float],
    legs: list[float],
) -> None:
    pts = [(lon, lat)]
    az = az0
    for k, turn in enumerate([0.0, *turns]):
        az += turn
        # legs of at least 3 R: no fillets overlap below 150 deg (t <= 3.73 R ... clamped then)
        lo, la, _ = GEOD.fwd(pts[-1][0], pts[-1][1], az, legs[k] * radius)
        pts.append((float(lo), float(la)))
    ll = np.asarray(pts)
    track = build_track(ll, turn_radius_m=radius)
    oracle = oracle_track(ll, radius)
    ok = ~track.clamped
    tol = _tol(radius)
    np.testing.assert_allclose(
        track.tangent_lengths_m[ok], np.array(oracle.tangent_in_m)[ok], atol=tol
    )
    if ok.all():
        # the per-waypoint plane is exact at the waypoint; its distortion grows with the
        # square of the distance, so tangent points 3.7 R away (150 deg turns) add ~2e-6 t
        slack = tol * len(turns) + 4e-6 * float(np.sum(track.tangent_lengths_m))
        assert track.track_length_m == pytest.approx(oracle.track_length_m, abs=slack)
    # the clamp keeps every leg's two tangents within it
    run = np.concatenate([[0.0], track.tangent_lengths_m, [0.0]])
    assert np.all(run[:-1] + run[1:] <= track.leg_lengths_m * (1 + 1e-12))


def test_include_track_is_accepted_by_the_request_schema() -> None:
    from _missions import EXAMPLES

    from service.request import parse_request

    doc = json.loads((EXAMPLES / "paper_scenario.json").read_text())
    doc["options"]["include"] = ["track", "graph"]
    m = parse_request(doc)
    assert m.options.include == frozenset({"track", "graph"})
    doc["options"]["include"] = ["tracks"]
    with pytest.raises(MissionValidationError) as info:
        parse_request(doc)
    assert info.value.errors[0].field[:2] == ("options", "include")


@pytest.mark.parametrize("site", SITES)
@pytest.mark.parametrize("radius", RADII)
@pytest.mark.parametrize("turn", [0.0, 45.0, 90.0])
def test_start_course_flies_the_initial_turn_as_the_oracle(
    site: tuple[float, float], radius: float, turn: float
) -> None:
    """A re-plan in flight: from the position sent P on course h, the planned start S is
    ``lead`` ahead; the track starts at P and turns at S as the oracle flies the polyline
    P, S, ... (pyproj course at S from the geodesic P -> S)."""
    lead = radius * math.tan(math.radians(90.0) / 2.0)
    h = 30.0
    p = site
    s = GEOD.fwd(p[0], p[1], h, lead)[:2]
    course = (GEOD.inv(p[0], p[1], s[0], s[1])[1] + 180.0) % 360.0
    rest = [GEOD.fwd(s[0], s[1], course + turn, 4.0 * radius + 50.0)[:2]]
    az = GEOD.inv(s[0], s[1], rest[0][0], rest[0][1])[1] + 180.0
    rest.append(GEOD.fwd(rest[0][0], rest[0][1], az - 40.0, 4.0 * radius + 50.0)[:2])
    ll = np.array([s, *rest], dtype=np.float64)
    track = build_track(ll, turn_radius_m=radius, start_course_deg=course, lead_in_m=lead)
    oracle = oracle_track(np.array([p, *ll]), radius)
    assert track.start_turn_deg == pytest.approx(turn, abs=1e-6)
    assert track.start_tangent_m == pytest.approx(oracle.tangent_in_m[0], abs=_tol(radius))
    assert track.start_tangent_m <= lead + 1e-6
    np.testing.assert_allclose(track.tangent_lengths_m, oracle.tangent_in_m[1:], atol=_tol(radius))
    assert track.track_length_m == pytest.approx(oracle.track_length_m, abs=2 * _tol(radius))
    assert GEOD.inv(track.lonlat[0, 0], track.lonlat[0, 1], p[0], p[1])[2] < 1e-3
    assert track.turn_angles_deg.shape == (1,) and len(track.arc_slices) == 1
    if turn > 0.0:
        assert track.start_arc_slice is not None
        a, b = track.start_arc_slice
        oracle_arc = oracle.arcs[0]
        for q in track.lonlat[a:b]:
            n = len(oracle_arc)
            d = GEOD.inv(np.full(n, q[0]), np.full(n, q[1]), oracle_arc[:, 0], oracle_arc[:, 1])[2]
            assert float(np.min(d)) < _tol(radius) + radius * 1e-4
    point = build_track(ll, turn_radius_m=0.0, start_course_deg=course)
    assert point.start_turn_deg == pytest.approx(turn, abs=1e-6)
    assert point.lonlat.shape == ll.shape
