"""The request contract: parse_request, its JSON pointers and messages, and load_json_strict."""

from __future__ import annotations

import copy
import json
import math
import pathlib
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core import MissionValidationError
from service.request import RequestBodyError, RequestLimits, load_json_strict, parse_request
from service.request.pointers import to_pointer
from service.schemas.request import PlanRequest, paper_example

ROOT = pathlib.Path(__file__).resolve().parents[1]

SQUARE = [[10.4, 45.4], [10.6, 45.4], [10.6, 45.6], [10.4, 45.6], [10.4, 45.4]]


def point(role: str, coords: list[Any], **props: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": coords},
        "properties": {"role": role, **props},
    }


def polygon(rings: list[Any], **props: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": rings},
        "properties": {"role": "nogo", **props},
    }


def base_doc() -> dict[str, Any]:
    """0 start, 1 end, 2 polygon zone, 3 circle zone, 4 AOI, 5 waypoint."""
    return {
        "mission": {
            "type": "FeatureCollection",
            "features": [
                point("start", [10.0, 45.0]),
                point("end", [11.0, 46.0]),
                polygon([copy.deepcopy(SQUARE)]),
                point("nogo", [10.8, 45.2], radius_m=5000),
                point("aoi", [10.2, 45.8], radius_m=2000, value=0.5),
                point("waypoint", [10.5, 45.9]),
            ],
        },
        "vehicle": {
            "turn_radius_m": 5000,
            "max_turn_deg": 60,
            "cruise_speed_mps": 50,
            "max_range_m": 500000,
        },
    }


def feat(doc: dict[str, Any], i: int) -> dict[str, Any]:
    f: dict[str, Any] = doc["mission"]["features"][i]
    return f


def props(doc: dict[str, Any], i: int) -> dict[str, Any]:
    p: dict[str, Any] = feat(doc, i)["properties"]
    return p


def geom(doc: dict[str, Any], i: int) -> dict[str, Any]:
    g: dict[str, Any] = feat(doc, i)["geometry"]
    return g


def errors_of(doc: object, limits: RequestLimits | None = None) -> dict[str, str]:
    with pytest.raises(MissionValidationError) as info:
        parse_request(doc) if limits is None else parse_request(doc, limits=limits)
    return {to_pointer(e.field): e.detail for e in info.value.errors}


Mutation = Callable[[dict[str, Any]], object]


def setv(path: list[str | int], value: object) -> Mutation:
    def mutate(doc: dict[str, Any]) -> None:
        node: Any = doc
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value

    return mutate


def delete(path: list[str | int]) -> Mutation:
    def mutate(doc: dict[str, Any]) -> None:
        node: Any = doc
        for part in path[:-1]:
            node = node[part]
        del node[path[-1]]

    return mutate


F = ["mission", "features"]
BOWTIE = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]

# (id, mutation, expected pointer, substrings the message must contain)
BAD: list[tuple[str, Mutation, str, list[str]]] = [
    (
        "radius-zero-vehicle",
        setv(["vehicle", "turn_radius_m"], 0),
        "/vehicle/turn_radius_m",
        ["vehicle.turn_radius_m must be > 0", "got 0"],
    ),
    (
        "string-number",
        setv(["vehicle", "turn_radius_m"], "5000"),
        "/vehicle/turn_radius_m",
        ["vehicle.turn_radius_m must be a number", "string"],
    ),
    (
        "bool-number",
        setv(["vehicle", "max_turn_deg"], True),
        "/vehicle/max_turn_deg",
        ["vehicle.max_turn_deg must be a number", "boolean"],
    ),
    (
        "turn-over-180",
        setv(["vehicle", "max_turn_deg"], 181),
        "/vehicle/max_turn_deg",
        ["vehicle.max_turn_deg must be <= 180"],
    ),
    (
        "nan-number",
        setv(["vehicle", "cruise_speed_mps"], math.nan),
        "/vehicle/cruise_speed_mps",
        ["vehicle.cruise_speed_mps must be a finite number"],
    ),
    (
        "safety-high",
        setv(["vehicle", "safety_factor"], 3),
        "/vehicle/safety_factor",
        ["vehicle.safety_factor must be <= 2.5"],
    ),
    (
        "safety-low",
        setv(["vehicle", "safety_factor"], 1.0),
        "/vehicle/safety_factor",
        ["vehicle.safety_factor must be >= 1.25"],
    ),
    (
        "drift-negative",
        setv(["vehicle", "nav_drift_mps"], -1),
        "/vehicle/nav_drift_mps",
        ["vehicle.nav_drift_mps must be >= 0"],
    ),
    (
        "clearance-negative",
        setv(["vehicle", "takeoff_clearance_m"], -5),
        "/vehicle/takeoff_clearance_m",
        ["vehicle.takeoff_clearance_m must be >= 0"],
    ),
    (
        "min-clearance-negative",
        setv(["vehicle", "min_clearance_m"], -50),
        "/vehicle/min_clearance_m",
        ["vehicle.min_clearance_m must be >= 0"],
    ),
    (
        "min-clearance-over-bound",
        setv(["vehicle", "min_clearance_m"], 100_000.5),
        "/vehicle/min_clearance_m",
        ["vehicle.min_clearance_m must be <= 100000"],
    ),
    (
        "min-clearance-string",
        setv(["vehicle", "min_clearance_m"], "50"),
        "/vehicle/min_clearance_m",
        ["vehicle.min_clearance_m must be a number", "string"],
    ),
    (
        "min-clearance-null",
        setv(["vehicle", "min_clearance_m"], None),
        "/vehicle/min_clearance_m",
        ["vehicle.min_clearance_m must be a number"],
    ),
    (
        "min-clearance-nan",
        setv(["vehicle", "min_clearance_m"], math.nan),
        "/vehicle/min_clearance_m",
        ["vehicle.min_clearance_m must be a finite number"],
    ),
    (
        "vehicle-missing-field",
        delete(["vehicle", "max_range_m"]),
        "/vehicle/max_range_m",
        ["vehicle.max_range_m is required"],
    ),
    (
        "vehicle-unknown",
        setv(["vehicle", "colour"], "red"),
        "/vehicle/colour",
        ["vehicle.colour is not a known member", "turn_radius_m"],
    ),
    ("vehicle-missing", delete(["vehicle"]), "/vehicle", ["vehicle is required"]),
    (
        "weights-zero",
        setv(["weights"], {"length": 0}),
        "/weights",
        ["weights", "at least one weight must be > 0"],
    ),
    (
        "weight-negative",
        setv(["weights"], {"aoi": -1}),
        "/weights/aoi",
        ["weights.aoi must be >= 0"],
    ),
    (
        "routes-zero",
        setv(["options"], {"routes": 0}),
        "/options/routes",
        ["options.routes must be >= 1"],
    ),
    (
        "routes-over-limit",
        setv(["options"], {"routes": 21}),
        "/options/routes",
        ["options.routes must be <= 20", "server limit"],
    ),
    (
        "routes-float",
        setv(["options"], {"routes": 2.5}),
        "/options/routes",
        ["options.routes must be an integer"],
    ),
    (
        "ppr-odd",
        setv(["options"], {"points_per_ring": 5}),
        "/options/points_per_ring",
        ["options.points_per_ring must be even"],
    ),
    (
        "include-enum",
        setv(["options"], {"include": ["routes"]}),
        "/options/include/0",
        ["options.include[0] must be 'graph'"],
    ),
    (
        "algorithm-enum",
        setv(["options"], {"algorithm": "fast"}),
        "/options/algorithm",
        ["options.algorithm must be", "'exact'", "'paper'"],
    ),
    (
        "share-zero",
        setv(["options"], {"max_share": 0}),
        "/options/max_share",
        ["options.max_share must be > 0"],
    ),
    (
        "nodes-over-cap",
        setv(["options"], {"max_nodes": 10_000}),
        "/options/max_nodes",
        ["options.max_nodes must be <= 5000", "server limit"],
    ),
    (
        "format-not-option",
        setv(["options"], {"format": "kml"}),
        "/options/format",
        ["options.format is not an option", "--format"],
    ),
    (
        "rank-over-routes",
        setv(["options"], {"routes": 2, "route_rank": 3}),
        "/options/route_rank",
        ["options.route_rank must be <= options.routes"],
    ),
    (
        "densify-zero",
        setv(["options"], {"densify_m": 0}),
        "/options/densify_m",
        ["options.densify_m must be > 0"],
    ),
    (
        "crs",
        setv(["mission", "crs"], {"type": "name"}),
        "/mission/crs",
        ["mission.crs is not allowed", "WGS84"],
    ),
    (
        "collection-type",
        setv(["mission", "type"], "Feature"),
        "/mission/type",
        ["mission.type must be 'FeatureCollection'"],
    ),
    (
        "features-not-list",
        setv([*F], {}),
        "/mission/features",
        ["mission.features must be an array"],
    ),
    (
        "feature-not-object",
        setv([*F, 2], "zone"),
        "/mission/features/2",
        ["mission.features[2] must be a GeoJSON Feature object"],
    ),
    (
        "feature-type",
        setv([*F, 5, "type"], "Point"),
        "/mission/features/5/type",
        ["mission.features[5].type must be 'Feature'"],
    ),
    (
        "feature-foreign-member",
        setv([*F, 5, "title"], "x"),
        "/mission/features/5/title",
        ["mission.features[5].title is not a known member", "geometry"],
    ),
    (
        "aoi-radius-zero",
        setv([*F, 4, "properties", "radius_m"], 0),
        "/mission/features/4/properties/radius_m",
        ["mission.features[4].properties.radius_m must be > 0"],
    ),
    (
        "aoi-radius-negative",
        setv([*F, 4, "properties", "radius_m"], -3),
        "/mission/features/4/properties/radius_m",
        ["must be > 0", "got -3"],
    ),
    (
        "radius-beyond-earth",
        setv([*F, 3, "properties", "radius_m"], 3e7),
        "/mission/features/3/properties/radius_m",
        ["mission.features[3].properties.radius_m must be <= 20000000"],
    ),
    (
        "aoi-value",
        setv([*F, 4, "properties", "value"], 1.5),
        "/mission/features/4/properties/value",
        ["mission.features[4].properties.value must be <= 1"],
    ),
    (
        "circle-no-radius",
        delete([*F, 3, "properties", "radius_m"]),
        "/mission/features/3/properties/radius_m",
        ["mission.features[3].properties.radius_m is required"],
    ),
    (
        "polygon-with-radius",
        setv([*F, 2, "properties", "radius_m"], 10),
        "/mission/features/2/properties/radius_m",
        ["mission.features[2].properties.radius_m is not a property of a nogo", "polygon"],
    ),
    (
        "start-linestring",
        setv([*F, 0, "geometry"], {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}),
        "/mission/features/0/geometry/type",
        ["mission.features[0].geometry.type 'LineString' is not allowed", "'start'", "Point"],
    ),
    (
        "nogo-collection",
        setv([*F, 2, "geometry"], {"type": "GeometryCollection", "geometries": []}),
        "/mission/features/2/geometry/type",
        ["'GeometryCollection' is not allowed", "'nogo'", "Polygon, MultiPolygon"],
    ),
    (
        "nogo-circle-type",
        setv([*F, 3, "geometry", "type"], "Circle"),
        "/mission/features/3/geometry/type",
        ["'Circle' is not allowed", "'nogo'"],
    ),
    (
        "aoi-polygon",
        setv([*F, 4, "geometry"], {"type": "Polygon", "coordinates": [SQUARE]}),
        "/mission/features/4/geometry/type",
        ["'Polygon' is not allowed", "'aoi'"],
    ),
    (
        "role-unknown",
        setv([*F, 5, "properties", "role"], "pilot"),
        "/mission/features/5/properties/role",
        ["mission.features[5].properties.role must be one of", "waypoint", "'pilot'"],
    ),
    (
        "role-missing",
        setv([*F, 5, "properties"], {}),
        "/mission/features/5/properties/role",
        ["mission.features[5].properties.role is required"],
    ),
    (
        "properties-null",
        setv([*F, 5, "properties"], None),
        "/mission/features/5/properties",
        ["mission.features[5].properties must be an object"],
    ),
    (
        "position-short",
        setv([*F, 0, "geometry", "coordinates"], [10]),
        "/mission/features/0/geometry/coordinates",
        ["mission.features[0].geometry.coordinates", "[lon, lat]", "got 1 items"],
    ),
    (
        "position-long",
        setv([*F, 0, "geometry", "coordinates"], [10, 45, 1, 2]),
        "/mission/features/0/geometry/coordinates",
        ["[lon, lat] or [lon, lat, altitude]"],
    ),
    (
        "longitude-range",
        setv([*F, 0, "geometry", "coordinates"], [200, 45]),
        "/mission/features/0/geometry/coordinates",
        ["longitude 200 is outside [-180, 180]"],
    ),
    (
        "latitude-range",
        setv([*F, 0, "geometry", "coordinates"], [10, 95]),
        "/mission/features/0/geometry/coordinates",
        ["latitude 95 is outside [-90, 90]"],
    ),
    (
        "coordinate-string",
        setv([*F, 0, "geometry", "coordinates"], ["10", 45]),
        "/mission/features/0/geometry/coordinates/0",
        ["mission.features[0].geometry.coordinates[0] must be a number"],
    ),
    (
        "coordinate-bool",
        setv([*F, 5, "geometry", "coordinates"], [10, False]),
        "/mission/features/5/geometry/coordinates/1",
        ["must be a number", "boolean"],
    ),
    (
        "coordinate-inf",
        setv([*F, 5, "geometry", "coordinates"], [math.inf, 45]),
        "/mission/features/5/geometry/coordinates/0",
        ["must be a finite number"],
    ),
    (
        "ring-open",
        setv([*F, 2, "geometry", "coordinates"], [[*SQUARE[:-1], [10.4, 45.5]]]),
        "/mission/features/2/geometry/coordinates/0",
        ["linear ring is not closed"],
    ),
    (
        "ring-short",
        setv([*F, 2, "geometry", "coordinates"], [[[0, 0], [1, 0], [0, 0]]]),
        "/mission/features/2/geometry/coordinates/0",
        ["at least 4 positions", "got 3"],
    ),
    (
        "polygon-no-rings",
        setv([*F, 2, "geometry", "coordinates"], []),
        "/mission/features/2/geometry/coordinates",
        ["shell"],
    ),
    (
        "self-intersection",
        setv([*F, 2, "geometry", "coordinates"], [BOWTIE]),
        "/mission/features/2/geometry/coordinates",
        ["mission.features[2].geometry.coordinates is not a valid polygon", "self-intersection"],
    ),
    (
        "hole-outside-shell",
        setv(
            [*F, 2, "geometry", "coordinates"],
            [SQUARE, [[20, 20], [21, 20], [21, 21], [20, 21], [20, 20]]],
        ),
        "/mission/features/2/geometry/coordinates",
        ["not a valid polygon", "hole lies outside"],
    ),
    (
        "all-vertices-equal",
        setv([*F, 2, "geometry", "coordinates"], [[[1, 1]] * 4]),
        "/mission/features/2/geometry/coordinates/0",
        ["all vertices are equal"],
    ),
    (
        "zero-area",
        setv([*F, 2, "geometry", "coordinates"], [[[0, 0], [1, 0], [2, 0], [0, 0]]]),
        "/mission/features/2/geometry/coordinates",
        ["not a valid polygon"],
    ),
    (
        "span-over-180",
        setv(
            [*F, 2, "geometry", "coordinates"],
            [[[-100, 0], [0, 0], [100, 0], [100, 5], [0, 5], [-100, 5], [-100, 0]]],
        ),
        "/mission/features/2/geometry/coordinates",
        ["spans", "180 deg"],
    ),
    (
        "encircles-pole",
        setv(
            [*F, 2, "geometry", "coordinates"], [[[0, 80], [90, 80], [180, 80], [-90, 80], [0, 80]]]
        ),
        "/mission/features/2/geometry/coordinates/0",
        ["north pole"],
    ),
    (
        "two-starts",
        setv([*F, 5], point("start", [10.1, 45.1])),
        "/mission/features",
        ["exactly one feature with role 'start'", "found 2"],
    ),
    (
        "no-end",
        delete([*F, 1]),
        "/mission/features",
        ["exactly one feature with role 'end'", "found none"],
    ),
    (
        "duplicate-ids",
        lambda d: (setv([*F, 2, "id"], "z")(d), setv([*F, 3, "id"], "z")(d)),
        "/mission/features/3/id",
        ["id 'z'", "already used by mission.features[2]"],
    ),
    (
        "default-id-collision",
        setv([*F, 2, "properties", "id"], "nogo-2"),
        "/mission/features/3",
        ["'nogo-2'", "default id", "mission.features[2]"],
    ),
    (
        "id-contradiction",
        lambda d: (setv([*F, 4, "id"], "a")(d), setv([*F, 4, "properties", "id"], "b")(d)),
        "/mission/features/4/properties/id",
        ["contradicts the Feature id"],
    ),
    (
        "id-empty",
        setv([*F, 5, "id"], ""),
        "/mission/features/5/id",
        ["mission.features[5].id must be a non-empty string or an integer"],
    ),
    (
        "id-bool",
        setv([*F, 5, "properties", "id"], True),
        "/mission/features/5/properties/id",
        ["non-empty string or an integer", "boolean"],
    ),
    (
        "azimuth-360",
        setv([*F, 1, "properties", "approach_azimuth_deg"], 360),
        "/mission/features/1/properties/approach_azimuth_deg",
        ["mission.features[1].properties.approach_azimuth_deg must be < 360"],
    ),
    (
        "tolerance-zero",
        setv([*F, 1, "properties", "approach_tolerance_deg"], 0),
        "/mission/features/1/properties/approach_tolerance_deg",
        ["must be > 0"],
    ),
    (
        "top-level-unknown",
        setv(["format"], "geojson"),
        "/format",
        ["format is not a known member of the request"],
    ),
]


@pytest.mark.parametrize(
    ("mutate", "pointer", "needles"), [b[1:] for b in BAD], ids=[b[0] for b in BAD]
)
def test_bad_input_names_field(mutate: Mutation, pointer: str, needles: list[str]) -> None:
    doc = base_doc()
    mutate(doc)
    errors = errors_of(doc)
    assert pointer in errors, errors
    for needle in needles:
        assert needle in errors[pointer], errors[pointer]


def test_not_an_object() -> None:
    assert "must be an object" in errors_of([1, 2])[""]


def test_every_problem_reported_once_each() -> None:
    doc = base_doc()
    doc["vehicle"]["turn_radius_m"] = -1
    props(doc, 4)["value"] = 2
    doc["options"] = {"routes": 0}
    assert set(errors_of(doc)) == {
        "/vehicle/turn_radius_m",
        "/mission/features/4/properties/value",
        "/options/routes",
    }


def test_wrong_geometry_type_reports_only_the_type() -> None:
    doc = base_doc()
    feat(doc, 0)["geometry"] = {"type": "Polygon", "coordinates": [SQUARE]}
    assert list(errors_of(doc)) == ["/mission/features/0/geometry/type"]


def test_feature_limit_names_field_and_limit() -> None:
    doc = base_doc()
    errors = errors_of(doc, RequestLimits(max_features=5))
    assert "limit is 5" in errors["/mission/features"]
    assert "6 features" in errors["/mission/features"]


def test_vertex_limit_counts_all_positions() -> None:
    doc = base_doc()  # 5 polygon positions + 5 points = 10
    assert parse_request(doc, limits=RequestLimits(max_vertices=10))
    errors = errors_of(doc, RequestLimits(max_vertices=9))
    assert "10 positions" in errors["/mission/features"]
    assert "limit is 9" in errors["/mission/features"]


def test_route_and_node_limits_follow_server_settings() -> None:
    doc = base_doc()
    doc["options"] = {"routes": 30, "max_nodes": 8000}
    limits = RequestLimits(max_routes=50, max_nodes=10_000)
    mission = parse_request(doc, limits=limits)
    assert (mission.options.routes, mission.options.max_nodes) == (30, 8000)
    errors = errors_of(doc, RequestLimits(max_routes=10, max_nodes=6000))
    assert "<= 10" in errors["/options/routes"]
    assert "<= 6000" in errors["/options/max_nodes"]


def test_default_max_nodes_is_capped_by_server_limit() -> None:
    mission = parse_request(base_doc(), limits=RequestLimits(max_nodes=1000))
    assert mission.options.max_nodes == 1000


# --------------------------------------------------------------------------- good documents


def test_base_document_maps_to_mission() -> None:
    m = parse_request(base_doc())
    assert m.start == (10.0, 45.0) and m.end == (11.0, 46.0)
    assert (m.start_field, m.end_field) == (("mission", "features", 0), ("mission", "features", 1))
    assert m.vehicle.turn_radius_m == 5000 and m.vehicle.max_turn_deg == 60
    assert m.vehicle.safety_factor == 1.5 and m.vehicle.nav_drift_mps == 0
    assert m.vehicle.takeoff_clearance == 5000  # default R
    assert m.vehicle.min_clearance_m == 0
    assert (m.weights.length, m.weights.aoi, m.weights.waypoints, m.weights.heading) == (
        1,
        0,
        0,
        0,
    )
    assert m.options.routes == 3 and m.options.points_per_ring == 6
    assert m.options.include == frozenset() and m.options.algorithm == "exact"
    assert m.approach_azimuth_deg is None and m.approach_tolerance_deg == 90
    poly, circle = m.nogo_zones
    assert (poly.id, to_pointer(poly.field)) == ("nogo-1", "/mission/features/2")
    assert poly.circle is None and len(poly.polygons) == 1 and len(poly.polygons[0]) == 1
    ring = poly.polygons[0][0]
    assert ring.dtype == np.float64 and ring.shape == (5, 2)
    np.testing.assert_array_equal(ring, np.array(SQUARE))
    assert (circle.id, to_pointer(circle.field), circle.circle) == (
        "nogo-2",
        "/mission/features/3",
        (10.8, 45.2, 5000.0),
    )
    (aoi,) = m.aois
    assert (aoi.id, to_pointer(aoi.field), aoi.lon, aoi.lat, aoi.radius_m, aoi.value) == (
        "aoi-1",
        "/mission/features/4",
        10.2,
        45.8,
        2000.0,
        0.5,
    )
    (wp,) = m.waypoints
    assert (wp.id, to_pointer(wp.field), wp.lon, wp.lat) == (
        "waypoint-1",
        "/mission/features/5",
        10.5,
        45.9,
    )
    assert m.warnings == ()


def test_all_options_and_weights_are_carried() -> None:
    doc = base_doc()
    doc["weights"] = {"length": 0.5, "aoi": 2, "waypoints": 0.1, "heading": 0.2}
    doc["options"] = {
        "routes": 5,
        "ring_spacing_m": 2500,
        "points_per_ring": 8,
        "include": ["graph"],
        "algorithm": "paper",
        "waypoint_constant": 2,
        "max_waypoints": 12,
        "max_share": 0.6,
        "max_nodes": 400,
        "densify_m": 100,
        "altitude_m": 120,
        "route_rank": 2,
    }
    doc["vehicle"].update(
        nav_drift_mps=0.5, safety_factor=2, takeoff_clearance_m=0, min_clearance_m=50
    )
    props(doc, 1).update(approach_azimuth_deg=270, approach_tolerance_deg=45)
    m = parse_request(doc)
    o = m.options
    assert (o.routes, o.ring_spacing_m, o.points_per_ring, o.include, o.algorithm) == (
        5,
        2500,
        8,
        frozenset({"graph"}),
        "paper",
    )
    assert (o.waypoint_constant, o.max_waypoints, o.max_share, o.max_nodes) == (2, 12, 0.6, 400)
    assert (o.densify_m, o.altitude_m, o.route_rank) == (100, 120, 2)
    assert (m.weights.aoi, m.weights.heading) == (2, 0.2)
    assert (m.vehicle.nav_drift_mps, m.vehicle.safety_factor) == (0.5, 2)
    assert m.vehicle.takeoff_clearance == 0
    assert m.vehicle.min_clearance_m == 50
    assert (m.approach_azimuth_deg, m.approach_tolerance_deg) == (270, 45)


def test_multipolygon_with_hole() -> None:
    doc = base_doc()
    shell = [[12, 44], [13, 44], [13, 45], [12, 45], [12, 44]]
    hole = [[12.4, 44.4], [12.4, 44.6], [12.6, 44.6], [12.6, 44.4], [12.4, 44.4]]
    feat(doc, 2)["geometry"] = {"type": "MultiPolygon", "coordinates": [[shell, hole], [SQUARE]]}
    feat(doc, 2)["id"] = "zone-A"
    zone = parse_request(doc).nogo_zones[0]
    assert zone.id == "zone-A"
    assert [len(p) for p in zone.polygons] == [2, 1]
    np.testing.assert_array_equal(zone.polygons[0][1], np.array(hole, dtype=float))
    np.testing.assert_array_equal(zone.polygons[1][0], np.array(SQUARE))


def test_either_winding_accepted() -> None:
    doc = base_doc()
    geom(doc, 2)["coordinates"] = [SQUARE[::-1]]
    np.testing.assert_array_equal(parse_request(doc).nogo_zones[0].polygons[0][0], SQUARE[::-1])


def test_antimeridian_polygon_keeps_original_coordinates() -> None:
    doc = base_doc()
    shell = [[179, -1], [-179, -1], [-179, 1], [179, 1], [179, -1]]
    hole = [[179.5, -0.5], [179.5, 0.5], [-179.5, 0.5], [-179.5, -0.5], [179.5, -0.5]]
    geom(doc, 2)["coordinates"] = [shell, hole]
    zone = parse_request(doc).nogo_zones[0]
    np.testing.assert_array_equal(zone.polygons[0][0], np.array(shell, dtype=float))
    np.testing.assert_array_equal(zone.polygons[0][1], np.array(hole, dtype=float))


def test_antimeridian_hole_outside_shell_still_detected() -> None:
    doc = base_doc()
    shell = [[179, -1], [-179, -1], [-179, 1], [179, 1], [179, -1]]
    hole = [[170, -0.5], [170, 0.5], [171, 0.5], [171, -0.5], [170, -0.5]]
    geom(doc, 2)["coordinates"] = [shell, hole]
    assert "hole lies outside" in errors_of(doc)["/mission/features/2/geometry/coordinates"]


def test_altitude_dropped_with_warning_naming_features() -> None:
    doc = base_doc()
    geom(doc, 0)["coordinates"] = [10.0, 45.0, 350.0]
    geom(doc, 2)["coordinates"] = [[[*p, 10.0] for p in SQUARE]]
    m = parse_request(doc)
    assert m.start == (10.0, 45.0)
    assert m.nogo_zones[0].polygons[0][0].shape == (5, 2)
    (warning,) = m.warnings
    code, pointer, detail = warning.code, to_pointer(warning.field), warning.detail
    assert code == "altitude-ignored" and pointer == "/mission/features"
    assert "mission.features[0]" in detail and "mission.features[2]" in detail


def test_bbox_is_ignored_with_a_warning() -> None:
    doc = base_doc()
    geom(doc, 2)["bbox"] = [0.0, 0.0, 1.0, 1.0]  # informational, and here even wrong
    first, *_ = parse_request(doc).warnings
    code, pointer, detail = first.code, to_pointer(first.field), first.detail
    assert code == "bbox-ignored" and pointer == "/mission/features/2/geometry/bbox"
    assert "mission.features[2].geometry.bbox" in detail


def test_tolerance_without_azimuth_warns() -> None:
    doc = base_doc()
    props(doc, 1)["approach_tolerance_deg"] = 30
    (warning,) = parse_request(doc).warnings
    code, pointer = warning.code, to_pointer(warning.field)
    assert code == "approach-tolerance-ignored"
    assert pointer == "/mission/features/1/properties/approach_tolerance_deg"


def test_ids_from_feature_or_properties_and_numbering_per_role() -> None:
    doc = base_doc()
    feat(doc, 3)["id"] = 7
    doc["mission"]["features"].append(point("aoi", [10.3, 45.3], radius_m=1, id="far"))
    doc["mission"]["features"].append(point("aoi", [10.3, 45.35], radius_m=1))
    m = parse_request(doc)
    assert [z.id for z in m.nogo_zones] == ["nogo-1", "7"]
    assert [a.id for a in m.aois] == ["aoi-1", "far", "aoi-3"]


def test_integer_and_string_ids_that_render_equal_collide() -> None:
    doc = base_doc()
    feat(doc, 2)["id"] = 1
    feat(doc, 3)["id"] = "1"
    assert "already used" in errors_of(doc)["/mission/features/3/id"]


def test_paper_example_parses_and_matches_packaged_copy() -> None:
    shipped = json.loads((ROOT / "service" / "data" / "paper_scenario.json").read_text())
    source = json.loads((ROOT / "examples" / "paper_scenario.json").read_text())
    assert shipped == source, "run: cp examples/paper_scenario.json service/data/"
    assert paper_example() == source
    mission = parse_request(paper_example())
    assert len(mission.nogo_zones) >= 1 and len(mission.aois) >= 1


def test_json_schema_is_a_usable_contract() -> None:
    schema = PlanRequest.model_json_schema()
    assert set(schema["required"]) == {"mission", "vehicle"}
    assert schema["additionalProperties"] is False
    vehicle = schema["$defs"]["VehicleModel"]["properties"]
    assert vehicle["max_turn_deg"]["maximum"] == 180
    assert vehicle["turn_radius_m"]["exclusiveMinimum"] == 0
    assert "(m)" in vehicle["turn_radius_m"]["description"]
    clearance = vehicle["min_clearance_m"]
    assert (clearance["minimum"], clearance["maximum"], clearance["default"]) == (0, 100_000, 0)
    assert "every no-go zone" in clearance["description"]
    for example in schema["examples"]:
        assert parse_request(example).vehicle.turn_radius_m > 0
    point_schema = schema["$defs"]["PointGeometry"]["properties"]["coordinates"]
    assert point_schema["prefixItems"][0]["maximum"] == 180
    json.dumps(schema)


# --------------------------------------------------------------------------- strict JSON


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('{"a": 1, "a": 2}', "duplicate key 'a'"),
        ('{"a": NaN}', "NaN"),
        ('{"a": Infinity}', "Infinity"),
        ('{"a": -Infinity}', "-Infinity"),
        ('{"a": 1e400}', "1e400"),
        ('{"a": 1,}', "line 1 column"),
        ("", "not valid JSON"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_load_json_strict_rejects(text: str, needle: str) -> None:
    with pytest.raises(RequestBodyError) as info:
        load_json_strict(text)
    assert needle in str(info.value)


def test_load_json_strict_bytes() -> None:
    assert load_json_strict(b'\xef\xbb\xbf{"x": [1, 2.5]}') == {"x": [1, 2.5]}
    with pytest.raises(RequestBodyError, match="UTF-8"):
        load_json_strict(b'{"x": "\xff"}')


# --------------------------------------------------------------------------- robustness


def _paths(node: object, prefix: tuple[str | int, ...] = ()) -> list[tuple[str | int, ...]]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=False)
    | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)
DOC_PATHS = [p for p in _paths(base_doc()) if p]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(DOC_PATHS), value=JSON_VALUES)
def test_any_replacement_is_a_mission_or_pointed_errors(
    path: tuple[str | int, ...], value: object
) -> None:
    doc = base_doc()
    setv(list(path), value)(doc)
    try:
        parse_request(doc)
    except MissionValidationError as exc:
        for err in exc.errors:
            assert err.detail
            parts = list(err.field)
            node: Any = doc
            for part in parts[:-1]:  # the parent always exists (a missing member's parent)
                node = node[int(part)] if isinstance(node, list) else node[part]


# --------------------------------------------------------------------------- building blocks


def test_every_formatter_names_a_pydantic_error_type_or_a_schema_union() -> None:
    import typing

    import pydantic_core

    from service.request.messages import FORMATTERS

    known = set(typing.get_args(pydantic_core.core_schema.ErrorType))
    custom = {"feature_role", "geometry_type"}  # the discriminated unions of schemas.request
    assert set(FORMATTERS) - known == custom


def test_field_paths_as_pointers_and_dotted_names() -> None:
    from service.request.pointers import dotted, from_pointer, value_at

    field = ("mission", "features", 3, "properties", "a/b~c")
    assert to_pointer(field) == "/mission/features/3/properties/a~1b~0c"
    assert from_pointer(to_pointer(field)) == field
    assert to_pointer(()) == "" and from_pointer("") == ()
    assert dotted(field) == "mission.features[3].properties.a/b~c"
    assert dotted(()) == "request" and dotted(("options", "7")) == "options[7]"
    # the approach limits are properties of the end feature in the document
    end = ("mission", "features", 1)
    assert to_pointer(("approach_tolerance_deg",), end_field=end) == (
        "/mission/features/1/properties/approach_tolerance_deg"
    )
    doc = {"mission": {"features": [{"id": "x"}]}}
    assert value_at(doc, ("mission", "features", 0, "id")) == "x"
    assert value_at(doc, ("mission", "features", 1)) is None
    assert value_at(doc, ("mission", "features", "0")) is None  # a list takes indices only
