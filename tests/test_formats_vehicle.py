"""Vehicle-aware exports: take-off and landing per ``vehicle.type`` and ``options.firmware``.

The .plan is checked with the rules QGroundControl applies when it loads a plan
(``tests/_qgc_rules.py``, written from its source), GPX is read back with gpxpy and KML with
fastkml (on lxml): the libraries the exports' consumers use. Glide slopes and distances are
recomputed with pyproj.Geod from the written coordinates.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import gpxpy
import numpy as np
import pyproj
import pytest
import shapely
from _qgc_rules import check_plan, firmware_class, vehicle_class
from fastkml import kml
from test_formats_e2e import MISSION

from planner_core import Mission, Options, Vehicle
from planner_core.planner import PlanResult, plan
from planner_core.routes import Route
from service.formats import render
from service.formats.geojson import plan_member
from service.formats.qgc import plan_document

GEOD = pyproj.Geod(ellps="WGS84")
TYPES = ("fixed_wing", "multirotor", "vtol")
FIRMWARES = ("px4", "ardupilot", "generic")
LAND, RTL, TAKEOFF, VTOL_TAKEOFF, VTOL_LAND, WAYPOINT = 21, 20, 22, 84, 85, 16


@pytest.fixture(scope="module")
def real() -> PlanResult:
    """A real plan (turn radius 10 km, legs of tens of km): its glides fit the last legs."""
    return plan(MISSION)


def with_vehicle(result: Any, **changes: Any) -> Any:
    """``result`` with vehicle fields (``type``, ...) and options (``firmware``, ...) changed."""
    mission = result.mission
    vehicle_keys = {"type", "max_glide_slope_deg", "turn_radius_m"}
    vehicle = replace(mission.vehicle, **{k: v for k, v in changes.items() if k in vehicle_keys})
    options = replace(
        mission.options, **{k: v for k, v in changes.items() if k not in vehicle_keys}
    )
    changed = replace(mission, vehicle=vehicle, options=options)
    if isinstance(result, SimpleNamespace):
        return SimpleNamespace(**{**vars(result), "mission": changed})
    return replace(result, mission=changed)


def hand_result(points: list[tuple[float, float]], *, vehicle: Vehicle, options: Options) -> Any:
    """A PlanResult look-alike with one route through ``points`` (no zones)."""
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    mission = Mission(
        start=points[0],
        end=points[-1],
        vehicle=vehicle,
        options=options,
        start_field=("mission", "features", 0),
        end_field=("mission", "features", 1),
    )
    length = float(sum(GEOD.inv(*a, *b)[2] for a, b in itertools.pairwise(pts)))
    route = Route(
        rank=1,
        nodes=np.arange(n),
        edges=np.arange(n - 1),
        lonlat=pts,
        cost=0.0,
        cost_terms={"length": 1.0, "aoi": 0.0, "waypoints": 0.0, "heading": 0.0},
        length_m=length,
        flight_time_s=length / vehicle.cruise_speed_mps,
        turn_angles_deg=np.zeros(n - 2),
        aois_visited=(),
        approach_azimuth_deg=0.0,
        min_clearance_m=1000.0,
    )
    graph = SimpleNamespace(
        lonlat=pts,
        kinds=np.zeros(n, dtype=np.int8),
        aoi_index=np.full(n, -1),
        waypoint_index=np.full(n, -1),
        zones=None,
        frame=None,
        n_nodes=n,
        n_edges=n - 1,
        candidate_edges=n - 1,
        removed={},
    )
    return SimpleNamespace(
        mission=mission,
        graph=graph,
        routes=(route,),
        exhaustive=True,
        timings_ms={"total": 1.0},
        warnings=[],
    )


def _go(point: tuple[float, float], az_deg: float, dist_m: float) -> tuple[float, float]:
    x, y, _ = GEOD.fwd(point[0], point[1], az_deg, dist_m)
    return float(x), float(y)


def measured_bug(**vehicle: Any) -> Any:
    """The issue's case: F 80 m after the last waypoint, flown at 100 m (a 51 deg drop)."""
    start = (8.0, 47.0)
    wp = _go(start, 0.0, 1500.0)
    wp2 = _go(wp, 90.0, 400.0)
    end = _go(wp2, 0.0, 80.0)
    v = Vehicle(50.0, 120.0, 20.0, 50_000.0, **vehicle)
    return hand_result([start, wp, wp2, end], vehicle=v, options=Options(altitude_m=100.0))


def qgc(result: Any, **kw: Any) -> dict[str, Any]:
    plan_doc: dict[str, Any] = json.loads(render(result, fmt="qgc-plan", **kw).body)
    return plan_doc


def glide(landing: dict[str, Any]) -> tuple[float, tuple[float, float]]:
    """Slope (deg) and slope start ``(lon, lat)`` of a fwLandingPattern, from its written
    coordinates as QGroundControl derives them (``LandingComplexItem::_recalcFromCoordinateChange``:
    with a loiter, the tangent point at ``sqrt(d**2 - r**2)`` from the land point)."""
    a_lat, a_lon, a_alt = landing["landingApproachCoordinate"]
    l_lat, l_lon, l_alt = landing["landCoordinate"]
    az, _, d = GEOD.inv(l_lon, l_lat, a_lon, a_lat)
    if landing["useLoiterToAlt"]:
        r = landing["loiterRadius"]
        along = math.sqrt(d * d - r * r)
        az += math.degrees(math.asin(r / d)) * (1 if landing["loiterClockwise"] else -1)
    else:
        along = d
    lon, lat, _ = GEOD.fwd(l_lon, l_lat, az, along)
    return math.degrees(math.atan((a_alt - l_alt) / along)), (float(lon), float(lat))


# --------------------------------------------------------------------------- QGC rules


def test_checker_catches_what_qgroundcontrol_refuses(real: PlanResult) -> None:
    good = qgc(real)
    assert check_plan(good) == []
    broken = json.loads(json.dumps(good))
    broken["mission"]["items"][1]["params"] = broken["mission"]["items"][1]["params"][:6]
    broken["mission"]["items"][0]["Altitude"] = None
    broken["mission"]["firmwareType"] = 99
    del broken["mission"]["items"][-1]["loiterRadius"]
    broken["geoFence"]["circles"][0]["circle"]["radius"] = "5 km"
    problems = " | ".join(check_plan(broken))
    for what in ("params: 6 values", "Altitude", "firmwareType", "loiterRadius", "radius"):
        assert what in problems


@pytest.mark.parametrize(("kind", "firmware"), list(itertools.product(TYPES, FIRMWARES)))
def test_plan_loads_in_qgroundcontrol_for_every_vehicle(
    real: PlanResult, kind: str, firmware: str
) -> None:
    result = with_vehicle(real, type=kind, firmware=firmware)
    doc = qgc(result)
    assert check_plan(doc) == []
    mission = doc["mission"]
    assert firmware_class(mission["firmwareType"]) == firmware
    assert vehicle_class(mission["vehicleType"]) == kind
    items = mission["items"]
    first, last = items[0], items[-1]
    assert first["command"] == (VTOL_TAKEOFF if kind == "vtol" else TAKEOFF)
    assert first["params"][4:6] == [MISSION.start[1], MISSION.start[0]]
    end = [MISSION.end[1], MISSION.end[0]]
    if kind == "fixed_wing":
        assert last["type"] == "ComplexItem" and last["complexItemType"] == "fwLandingPattern"
        assert last["landCoordinate"] == [*end, 0.0]
    else:
        assert last["command"] == (VTOL_LAND if kind == "vtol" else LAND)
        assert last["params"][4:] == [*end, 0.0]
    assert all(i["command"] == WAYPOINT for i in items[1:-1])


# --------------------------------------------------------------------------- landing


def test_fixed_wing_glide_stays_on_a_long_last_leg(real: PlanResult) -> None:
    landing = qgc(real)["mission"]["items"][-1]
    assert landing["useLoiterToAlt"] is False
    slope, start = glide(landing)
    assert 0 < slope <= MISSION.vehicle.max_glide_slope_deg
    # the slope start lies on the route's last leg (straight part): distances add up
    route = real.routes[0]
    (plon, plat), (flon, flat) = route.lonlat[-2], route.lonlat[-1]
    leg = GEOD.inv(plon, plat, flon, flat)[2]
    split = GEOD.inv(plon, plat, *start)[2] + GEOD.inv(*start, flon, flat)[2]
    assert split == pytest.approx(leg, abs=1e-3)
    assert GEOD.inv(plon, plat, *start)[2] >= route.tangent_lengths_m[-1]  # after the fillet
    codes = [w["code"] for w in plan_member(real)["warnings"]]
    assert "landing-approach-extended" not in codes


@pytest.mark.parametrize("max_slope", [6.0, 3.0, 12.0])
def test_short_last_leg_gets_an_extended_pattern_and_a_warning(max_slope: float) -> None:
    result = measured_bug(max_glide_slope_deg=max_slope)
    doc = qgc(result)
    assert check_plan(doc) == []
    landing = doc["mission"]["items"][-1]
    assert landing["useLoiterToAlt"] is True and landing["loiterRadius"] == 50.0
    slope, start = glide(landing)
    assert slope <= max_slope + 1e-9
    assert slope > max_slope - 0.1  # no longer than needed (rounded up to the metre)
    # the glide starts on the approach line, beyond the last waypoint
    (wlon, wlat), (flon, flat) = result.routes[0].lonlat[-2], result.routes[0].lonlat[-1]
    az_wp, _, d_wp = GEOD.inv(flon, flat, wlon, wlat)
    az_start, _, d_start = GEOD.inv(flon, flat, *start)
    assert az_start == pytest.approx(az_wp, abs=1e-3)
    assert d_start > d_wp
    (warning,) = plan_member(result)["warnings"]
    assert warning["code"] == "landing-approach-extended"
    assert warning["pointer"] == "/mission/features/1"
    assert "not checked against the no-go zones" in warning["detail"]


def _extension_samples(landing: dict[str, Any], end: Any) -> list[tuple[float, float]]:
    """Points of the glide line and of the loiter circle's disk, on the ellipsoid."""
    _, start = glide(landing)
    line = GEOD.npts(*start, float(end[0]), float(end[1]), 300)
    c_lat, c_lon, _ = landing["landingApproachCoordinate"]
    disk = [
        GEOD.fwd(c_lon, c_lat, az, landing["loiterRadius"] * k / 8)[:2]
        for k in range(9)
        for az in range(0, 360, 3)
    ]
    return [(float(x), float(y)) for x, y in [*line, *disk]]


@pytest.mark.parametrize(("altitude_m", "verdict"), [(1500.0, "touches"), (5000.0, "stays out")])
def test_extension_is_checked_against_the_expanded_zones(
    real: PlanResult, altitude_m: float, verdict: str
) -> None:
    # at 2 deg: 43 km and 143 km glides, beyond the real plan's last leg
    result = with_vehicle(real, altitude_m=altitude_m, max_glide_slope_deg=2.0)
    warnings = [w for w in plan_member(result)["warnings"] if w["code"].startswith("landing")]
    warned = {int(w["detail"].split(":")[0].split()[1]) for w in warnings}
    assert any(verdict in w["detail"] for w in warnings)  # this altitude's case is met
    for route in real.routes:  # a route without the warning glides on its last leg
        if route.rank not in warned:
            leg = GEOD.inv(*route.lonlat[-2], *route.lonlat[-1])[2]
            straight = leg - float(route.tangent_lengths_m[-1])
            assert straight >= altitude_m / math.tan(math.radians(2.0)) - 1.0
    frame = real.graph.frame
    expanded = {}
    for z in real.graph.zones.zones:  # the planner's zones, sampled in lon/lat
        ring = np.asarray(z.expanded.exterior.coords)
        lon, lat = frame.to_lonlat(ring[:, 0], ring[:, 1])
        expanded[z.id] = shapely.Polygon(np.column_stack([lon, lat]))
    by_rank = {r.rank: r for r in real.routes}
    for warning in warnings:
        route = by_rank[int(warning["detail"].split(":")[0].split()[1])]
        assert f"route {route.rank}:" in warning["detail"]
        stays = "stays out" in warning["detail"]
        assert stays or "touches" in warning["detail"]
        landing = plan_document(replace(result, routes=(route,)))["mission"]["items"][-1]
        # the extra flight: from the last waypoint into the loiter, round it, down the glide
        samples = [*_extension_samples(landing, route.lonlat[-1]), tuple(route.lonlat[-2])]
        hull = shapely.MultiPoint(samples).convex_hull
        near = {
            zid: poly.distance(hull) * 111_000.0  # deg -> m, roughly
            for zid, poly in expanded.items()
        }
        if stays:
            assert min(near.values()) > 0
        else:  # the named zone is reached (within the conservative enlargement of the disk)
            named = warning["detail"].split("zone(s) ")[1].split(":")[0].split(", ")
            assert all(near[zid] < 100.0 for zid in named)


def test_the_old_landing_was_the_measured_51_deg_drop() -> None:
    # what a simple land item at F after the last waypoint meant (the figure)
    result = measured_bug(type="multirotor")
    items = qgc(result)["mission"]["items"]
    wp, land = items[-2], items[-1]
    d = GEOD.inv(wp["params"][5], wp["params"][4], land["params"][5], land["params"][4])[2]
    assert math.degrees(math.atan(wp["Altitude"] / d)) == pytest.approx(51.3, abs=0.1)
    assert land["command"] == LAND  # vertical landing: fine for a multirotor
    assert plan_member(result)["warnings"] == []  # no glide, no landing warning


def test_multirotor_loop_returns_to_launch() -> None:
    start = (8.0, 47.0)
    a = _go(start, 0.0, 800.0)
    b = _go(a, 90.0, 800.0)
    copter = Vehicle(20.0, 150.0, 10.0, 20_000.0, type="multirotor")
    result = hand_result([start, a, b, start], vehicle=copter, options=Options(firmware="px4"))
    doc = qgc(result)
    assert check_plan(doc) == []
    last = doc["mission"]["items"][-1]
    assert last["command"] == RTL and last["frame"] == 2 and "Altitude" not in last
    fixed = with_vehicle(result, type="fixed_wing")  # a loop still lands with a pattern
    assert qgc(fixed)["mission"]["items"][-1]["complexItemType"] == "fwLandingPattern"


def test_airborne_start_has_no_take_off(real: PlanResult) -> None:
    for kind in TYPES:
        doc = qgc(with_vehicle(real, type=kind), airborne_start=True)
        assert check_plan(doc) == []
        commands = [i.get("command") for i in doc["mission"]["items"]]
        assert TAKEOFF not in commands and VTOL_TAKEOFF not in commands
        first = doc["mission"]["items"][0]
        assert first["command"] == WAYPOINT
        assert first["Altitude"] == MISSION.options.altitude_m
    gpx = gpxpy.parse(render(real, fmt="gpx", airborne_start=True).body.decode())
    assert gpx.routes[0].points[0].elevation == MISSION.options.altitude_m


# --------------------------------------------------------------------------- GPX, KML


def test_gpx_points_carry_the_mission_altitude_and_ground_at_the_ends(real: PlanResult) -> None:
    result = with_vehicle(real, altitude_m=75.0)
    gpx = gpxpy.parse(render(result, fmt="gpx").body.decode())
    assert "above the take-off point" in (gpx.description or "")
    assert len(gpx.routes) == len(real.routes)
    for rte, route in zip(gpx.routes, real.routes, strict=True):
        got = np.array([[p.longitude, p.latitude] for p in rte.points])
        np.testing.assert_allclose(got, route.lonlat, atol=1e-9)
        eles = [p.elevation for p in rte.points]
        assert eles == [0.0] + [75.0] * (len(eles) - 2) + [0.0]


def _placemarks(doc: Any, folder_name: str) -> list[Any]:
    (folder,) = [f for f in doc.features if f.name == folder_name]
    return list(folder.features)


def _data(pm: Any) -> dict[str, str]:
    return {d.name: d.value for d in pm.extended_data.elements}


def test_kml_keeps_every_zone_id_and_name(real: PlanResult) -> None:
    (doc,) = kml.KML.from_string(render(real, fmt="kml").body).features
    original = _placemarks(doc, "No-go zones")
    expanded = _placemarks(doc, "No-go zones, expanded for navigation drift")
    ids = [z.id for z in MISSION.nogo_zones]
    assert [pm.name for pm in original] == ids
    assert [_data(pm) for pm in original] == [{"zone_id": i, "kind": "original"} for i in ids]
    assert [pm.name for pm in expanded] == [f"{i} (expanded)" for i in ids]
    for pm, zone in zip(expanded, MISSION.nogo_zones, strict=True):
        data = _data(pm)
        assert data["zone_id"] == zone.id and data["kind"] == "expanded"
        assert float(data["clearance_m"]) > 0
        area = shapely.geometry.shape(pm.geometry)
        # the expanded zone contains the zone as given (its vertices / its centre)
        inner = zone.polygons[0][0] if zone.polygons else [zone.circle[:2]]
        assert all(area.contains(shapely.Point(p)) for p in inner)
