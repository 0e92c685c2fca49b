"""Re-planning in flight (``start.properties.heading_deg``) end to end over HTTP and the CLI.

Independent checks (pyproj.Geod, shapely, the fillet oracle of ``tests/_track_oracle.py``),
never the planner's own numbers: the planned start is the commit point ``D = R tan(min(
max_turn, 179) / 2)`` ahead along the course (fillet mode) or the position sent (point
turns); the initial turn, from the course at the planned start onto the first leg's
geodesic azimuth, is within ``max_turn_deg`` and is ``turn_angles_deg[0]``; the fillet
oracle flown from the position sent over the route starts its first arc at or after the
aircraft, and that arc (and the whole oracle track) stays out of every zone (shapely on the
densified circle, in an azimuthal-equidistant plane at the start); a course that makes the
no-heading plan's best route infeasible gives another route; an airborne start with a
heading exports no take-off; the lead-in into a zone is a problem naming heading_deg.
"""

from __future__ import annotations

import copy
import json
import math
import pathlib
import re
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pyproj
import pytest
import shapely
from _track_oracle import oracle_track

from service.cli import main
from service.http.app import create_app
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

GEOD = pyproj.Geod(ellps="WGS84")
S = (10.0, 45.0)
R = 2000.0
MAX_TURN = 90.0
#: a zone east of the start: a right turn of 90 deg from north at the commit point flies into it
ZONE = (10.03, 45.012, 600.0)


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, queue_length=4))) as c:
        yield c


def _point(role: str, lon: float, lat: float, **props: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [lon, lat]},
        "properties": {"role": role, **props},
    }


def _request(heading: float | None, *, turn_model: str = "fillet", **start: Any) -> dict[str, Any]:
    props = dict(start) | ({} if heading is None else {"heading_deg": heading})
    return {
        "mission": {
            "type": "FeatureCollection",
            "features": [
                _point("start", *S, **props),
                _point("end", 10.6, 45.0),
                _point("nogo", ZONE[0], ZONE[1], radius_m=ZONE[2]),
            ],
        },
        "vehicle": {
            "turn_radius_m": R,
            "max_turn_deg": MAX_TURN,
            "cruise_speed_mps": 40,
            "max_range_m": 200_000,
        },
        "options": {"routes": 2, "turn_model": turn_model, "include": ["track"]},
    }


def _routes(body: dict[str, Any]) -> list[dict[str, Any]]:
    return [f for f in body["features"] if f["properties"].get("role") == "route"]


def _track(body: dict[str, Any], rank: int) -> list[list[float]]:
    (t,) = [
        f
        for f in body["features"]
        if f["properties"].get("role") == "track" and f["properties"]["route_rank"] == rank
    ]
    coords: list[list[float]] = t["geometry"]["coordinates"]
    return coords


def _turn(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _initial_turn(course_at_s: float, start: list[float], first: list[float]) -> float:
    """Course at the planned start (the geodesic from the position sent, when moved) and the
    first leg's departure azimuth there, by pyproj."""
    if math.dist(start[:2], S) > 1e-12:
        _, back, _ = GEOD.inv(S[0], S[1], start[0], start[1])
        course = (back + 180.0) % 360.0
    else:
        course = course_at_s
    dep, _, _ = GEOD.inv(start[0], start[1], first[0], first[1])
    return _turn(float(dep), course)


def _zone_clearance_m(points: np.ndarray) -> float:
    """Least distance (m, negative inside) of lon/lat points to the circular zone, in the
    aeqd plane at the start, the circle densified to 0.5 deg of arc."""
    lon, lat, radius = ZONE
    az = np.arange(0.0, 360.0, 0.5)
    clon, clat, _ = GEOD.fwd(
        np.full(az.size, lon), np.full(az.size, lat), az, np.full(az.size, radius)
    )
    proj = pyproj.Proj(proj="aeqd", lon_0=S[0], lat_0=S[1], ellps="WGS84")
    disk = shapely.Polygon(np.column_stack(proj(clon, clat)))
    x, y = proj(points[:, 0], points[:, 1])
    pts = shapely.points(np.column_stack([x, y]))
    d = shapely.distance(pts, disk.exterior)
    inside = shapely.contains(disk, pts)
    return float(np.min(np.where(inside, -d, d)))


@pytest.mark.parametrize("heading", [0.0, 45.0, 300.0])
def test_initial_turn_and_first_arc_checked_independently(
    client: TestClient, heading: float
) -> None:
    r = client.post("/v1/plans", json=_request(heading, airborne=True))
    assert r.status_code == 200, r.text
    body = r.json()
    lead = R * math.tan(math.radians(MAX_TURN) / 2.0)
    lon, lat, _ = GEOD.fwd(S[0], S[1], heading, lead)
    assert [w["code"] for w in body["plan"]["warnings"]].count("start-moved-ahead") == 1
    for route in _routes(body):
        coords = route["geometry"]["coordinates"]
        assert GEOD.inv(coords[0][0], coords[0][1], lon, lat)[2] < 0.01  # the commit point
        turn = _initial_turn(heading, coords[0], coords[1])
        assert turn <= MAX_TURN + 1e-6
        turns = route["properties"]["turn_angles_deg"]
        assert len(turns) == len(coords) - 1  # the initial turn, then each waypoint's
        assert turns[0] == pytest.approx(turn, abs=1e-6)
        # the fillet oracle flown from the position sent: the first arc starts on the lead-in
        oracle = oracle_track(np.array([S, *[c[:2] for c in coords]]), R)
        assert oracle.tangent_in_m[0] <= lead + 0.01
        assert _zone_clearance_m(oracle.arcs[0]) > 0.0
        assert _zone_clearance_m(oracle.points) > 0.0
        track = _track(body, route["properties"]["rank"])
        assert GEOD.inv(track[0][0], track[0][1], S[0], S[1])[2] < 0.01  # flown from S
        assert _zone_clearance_m(np.array(track)[:, :2]) > 0.0


def test_a_course_that_forbids_the_best_route_changes_it(client: TestClient) -> None:
    """Point turns (the start stays where it is): the best route of the plan without a
    course leaves at azimuth a0; flying a0 + 150 deg it needs a 150 deg turn, so the re-plan
    must return another route, its initial turn within the limit."""
    free = client.post("/v1/plans", json=_request(None, turn_model="point")).json()
    best = _routes(free)[0]["geometry"]["coordinates"]
    a0, _, _ = GEOD.inv(best[0][0], best[0][1], best[1][0], best[1][1])
    heading = (float(a0) + 150.0) % 360.0
    r = client.post("/v1/plans", json=_request(heading, turn_model="point"))
    assert r.status_code == 200, r.text
    body = r.json()
    assert "start-moved-ahead" not in [w["code"] for w in body["plan"]["warnings"]]
    for route in _routes(body):
        coords = route["geometry"]["coordinates"]
        assert coords[0][:2] == pytest.approx(list(S))
        assert coords != best
        assert _initial_turn(heading, coords[0], coords[1]) <= MAX_TURN + 1e-6
        assert route["properties"]["turn_angles_deg"][0] == pytest.approx(
            _initial_turn(heading, coords[0], coords[1]), abs=1e-6
        )
    assert _routes(body)[0]["properties"]["cost"] > _routes(free)[0]["properties"]["cost"]


@pytest.mark.parametrize("heading", [20.0, 200.0])
def test_the_papers_algorithm_honours_the_course(client: TestClient, heading: float) -> None:
    """options.algorithm "paper" (point turns, no commit point): every route's initial turn
    is within the limit, and a course that forbids its no-course best route changes it."""
    doc = _request(heading)
    doc["options"] |= {"algorithm": "paper", "turn_model": "point"}
    free = _request(None)
    free["options"] |= {"algorithm": "paper", "turn_model": "point"}
    best = _routes(client.post("/v1/plans", json=free).json())[0]["geometry"]["coordinates"]
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200, r.text
    for route in _routes(r.json()):
        coords = route["geometry"]["coordinates"]
        assert coords[0][:2] == pytest.approx(list(S))
        assert _initial_turn(heading, coords[0], coords[1]) < MAX_TURN
    a0, _, _ = GEOD.inv(best[0][0], best[0][1], best[1][0], best[1][1])
    assert (_turn(float(a0), heading) >= MAX_TURN) == (heading == 200.0)
    if heading == 200.0:
        assert _routes(r.json())[0]["geometry"]["coordinates"] != best


def test_an_airborne_start_with_a_heading_exports_no_take_off(client: TestClient) -> None:
    doc = _request(30.0, airborne=True)
    plan = client.post("/v1/plans/qgc-plan", json=doc).json()
    items = plan["mission"]["items"]
    assert not {22, 84} & {i.get("command") for i in items}
    lon, lat, _ = GEOD.fwd(S[0], S[1], 30.0, R * math.tan(math.radians(MAX_TURN) / 2.0))
    assert items[0]["command"] == 16
    assert items[0]["params"][4:6] == pytest.approx([lat, lon], abs=1e-7)
    for kind in ("gpx", "kml"):
        assert client.post(f"/v1/plans/{kind}", json=doc).status_code == 200


def test_a_lead_in_into_a_zone_names_heading_deg(client: TestClient) -> None:
    """A 300 m zone 1.5 km north, heading north: the 2 km lead-in crosses it (the commit
    point 2 km north is clear of it); heading 60 deg it plans."""
    doc = _request(0.0)
    lon, lat, _ = GEOD.fwd(S[0], S[1], 0.0, 1500.0)
    doc["mission"]["features"].append(_point("nogo", float(lon), float(lat), radius_m=300))
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422, r.text
    pointers = [e["pointer"] for e in r.json()["errors"]]
    assert "/mission/features/0/properties/heading_deg" in pointers
    doc["mission"]["features"][0]["properties"]["heading_deg"] = 60.0
    assert client.post("/v1/plans", json=doc).status_code == 200
    lon, lat, _ = GEOD.fwd(S[0], S[1], 0.0, 2000.0)  # a zone on the commit point itself
    doc["mission"]["features"][-1] = _point("nogo", float(lon), float(lat), radius_m=100)
    doc["mission"]["features"][0]["properties"]["heading_deg"] = 0.0
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422, r.text
    (error,) = r.json()["errors"]
    assert error["pointer"] == "/mission/features/0/properties/heading_deg"
    assert "ahead of the position sent" in error["detail"]


def test_a_course_no_route_can_turn_from_is_a_422_naming_heading_deg(client: TestClient) -> None:
    """The README mission (end to the north-east, 60 deg turn limit) flown westward: every
    forward route needs more than 60 deg at the start, none elsewhere."""
    root = pathlib.Path(__file__).resolve().parents[1]
    (block,) = re.findall(r"```json\n(.*?)```", (root / "README.md").read_text(), flags=re.S)
    doc = json.loads(block)
    assert client.post("/v1/plans", json=doc).status_code == 200
    doc["mission"]["features"][0]["properties"]["heading_deg"] = 270
    doc["options"]["order"] = "forward"
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["type"].endswith("no-feasible-route")
    assert "/mission/features/0/properties/heading_deg" in [e["pointer"] for e in body["errors"]]
    assert "heading_deg" in body["detail"]
    # out and back (the default falls back to it) the aircraft can turn round, but the
    # shortest such route is longer than the range: that is the 422 then
    del doc["options"]["order"]
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422 and r.json()["constraint"] == "range", r.text
    assert "respects the turn limit" in r.json()["detail"]


@pytest.mark.parametrize("bad", [360, -1, "north", 720.5, None])
def test_heading_out_of_range_is_a_problem_naming_it(client: TestClient, bad: Any) -> None:
    doc = _request(None)
    doc["mission"]["features"][0]["properties"]["heading_deg"] = bad
    r = client.post("/v1/plans", json=doc)
    if bad is None:  # null: no course, as when absent
        assert r.status_code == 200, r.text
        return
    assert r.status_code == 422
    assert r.headers["content-type"].startswith("application/problem+json")
    pointers = [e["pointer"] for e in r.json()["errors"]]
    assert "/mission/features/0/properties/heading_deg" in pointers


def test_cli_plans_from_a_heading(tmp_path: pathlib.Path) -> None:
    req = tmp_path / "req.json"
    req.write_text(json.dumps(_request(45.0, airborne=True)))
    out = tmp_path / "out.json"
    assert main(["plan", str(req), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    routes = _routes(doc)
    assert routes
    for route in routes:
        coords = route["geometry"]["coordinates"]
        turn = _initial_turn(45.0, coords[0], coords[1])
        assert turn <= MAX_TURN + 1e-6
        assert route["properties"]["turn_angles_deg"][0] == pytest.approx(turn, abs=1e-6)
    free = tmp_path / "free.json"
    free.write_text(json.dumps(copy.deepcopy(_request(None))))
    assert main(["plan", str(free), "-o", str(tmp_path / "free-out.json")]) == 0
    doc = json.loads((tmp_path / "free-out.json").read_text())
    for route in _routes(doc):  # no course: one turn per intermediate waypoint only
        n = len(route["geometry"]["coordinates"])
        assert len(route["properties"]["turn_angles_deg"]) == n - 2
