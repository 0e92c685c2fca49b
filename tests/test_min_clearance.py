"""vehicle.min_clearance_m end to end: a zero-drift mission keeps the buffer from every zone.

Distances are measured independently of the planner: every leg densified along the true
geodesic (pyproj ``Geod.npts``, about 1 m apart) and every zone's edges likewise, both
projected into an azimuthal-equidistant plane centred on the zone (exact distances from the
centre, negligible distortion over a few hundred metres), then shapely's distance.
"""

from __future__ import annotations

import copy
import itertools
import json
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pyproj
import pytest
import shapely
from _missions import EXAMPLES

from planner_core.planner import plan
from service.http.app import create_app
from service.request import parse_request
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

GEOD = pyproj.Geod(ellps="WGS84")


def _drone_doc(**vehicle: Any) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((EXAMPLES / "drone_scenario.json").read_text())
    doc["vehicle"].update(vehicle)
    return doc


def _densify(lonlat: np.ndarray, step_m: float = 1.0) -> np.ndarray:
    pts = [lonlat[0]]
    for (lo1, la1), (lo2, la2) in itertools.pairwise(lonlat):
        n = int(GEOD.inv(lo1, la1, lo2, la2)[2] // step_m)
        pts.extend(GEOD.npts(lo1, la1, lo2, la2, n))
        pts.append((lo2, la2))
    return np.asarray(pts, dtype=np.float64)


def _aeqd(lon0: float, lat0: float) -> pyproj.Transformer:
    return pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +ellps=WGS84"
    )


def distances_to_zones(route_lonlat: np.ndarray, doc: dict[str, Any]) -> dict[str, float]:
    """True least distance (m) from the flown geodesic legs to every original zone."""
    track = _densify(np.asarray(route_lonlat, dtype=np.float64))
    out: dict[str, float] = {}
    for f in doc["mission"]["features"]:
        p = f["properties"]
        if p["role"] != "nogo":
            continue
        g = f["geometry"]
        if g["type"] == "Point":
            clon, clat = g["coordinates"]
            tr = _aeqd(clon, clat)
            x, y = tr.transform(track[:, 0], track[:, 1])
            line = shapely.LineString(np.column_stack([x, y]))
            out[f["id"]] = float(shapely.distance(line, shapely.Point(0, 0))) - p["radius_m"]
        else:
            ring = np.asarray(g["coordinates"][0], dtype=np.float64)
            clon, clat = ring[:-1].mean(axis=0)
            tr = _aeqd(float(clon), float(clat))
            rx, ry = tr.transform(*_densify(ring).T)
            x, y = tr.transform(track[:, 0], track[:, 1])
            line = shapely.LineString(np.column_stack([x, y]))
            out[f["id"]] = float(shapely.distance(line, shapely.Polygon(np.column_stack([rx, ry]))))
    return out


def test_without_a_buffer_the_drone_route_hugs_the_zones() -> None:
    doc = _drone_doc()
    result = plan(parse_request(doc))
    d = distances_to_zones(np.asarray(result.routes[0].lonlat), doc)
    assert min(d.values()) < 5.0  # so the next test is not vacuous


@pytest.mark.parametrize("buffer_m", [20.0, 50.0])
def test_zero_drift_route_keeps_min_clearance_from_every_zone(buffer_m: float) -> None:
    doc = _drone_doc(nav_drift_mps=0.0, min_clearance_m=buffer_m)
    result = plan(parse_request(doc))
    assert result.routes
    for route in result.routes:
        d = distances_to_zones(np.asarray(route.lonlat), doc)
        assert min(d.values()) >= buffer_m - 1e-3, (route.rank, d)
        # the reported clearance is a true lower bound, and at least the buffer
        assert route.min_clearance_m is not None
        assert buffer_m - 1e-3 <= route.min_clearance_m <= min(d.values()) + 1e-3
    for zone in result.graph.zones.zones:
        assert zone.clearance_m == pytest.approx(buffer_m)


def test_min_clearance_adds_to_the_drift_margin() -> None:
    doc = _drone_doc(nav_drift_mps=0.01, min_clearance_m=30.0)
    result = plan(parse_request(doc))
    rate = 0.01 * 1.5 / 10.0
    for zone in result.graph.zones.zones:
        assert zone.clearance_m > 30.0
        assert zone.clearance_m - 30.0 < rate * 3200.0  # drift part: d_i at most ~3.2 km
    d = distances_to_zones(np.asarray(result.routes[0].lonlat), doc)
    for zone in result.graph.zones.zones:
        assert d[zone.id] >= zone.clearance_m - 1e-3


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    settings = Settings(workers=1, queue_length=4, plan_time_budget_s=30.0)
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        (-1, "must be >= 0"),
        (-1e-9, "must be >= 0"),
        (100_001, "must be <= 100000"),
        (1e30, "must be <="),
        ("50", "must be a number"),
        (True, "must be a number"),
        (None, "must be a number"),
        ([50], "must be a number"),
    ],
)
def test_bad_min_clearance_is_a_422_at_its_pointer(
    client: TestClient, value: object, needle: str
) -> None:
    doc = copy.deepcopy(_drone_doc())
    doc["vehicle"]["min_clearance_m"] = value
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422, r.text
    problem = r.json()
    assert problem["type"].endswith(":invalid-request")
    first = problem["errors"][0]
    assert first["pointer"] == "/vehicle/min_clearance_m", problem
    assert needle in first["detail"], first


def test_min_clearance_is_accepted_and_used_over_http(client: TestClient) -> None:
    doc = _drone_doc(min_clearance_m=25)
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200, r.text[:500]
    body = r.json()
    assert body["plan"]["ring_spacing"]["source"] == "derived"
    for feature in body["features"]:
        assert feature["properties"]["min_clearance_m"] >= 25.0 - 1e-3


def test_a_start_within_the_buffer_is_named_with_the_buffer() -> None:
    from planner_core.errors import MissionValidationError

    doc = _drone_doc(min_clearance_m=250.0)  # zone-1 lies about 210 m from the start
    with pytest.raises(MissionValidationError) as err:
        plan(parse_request(doc))
    first = err.value.errors[0]
    assert first.field == ("mission", "features", 0)
    assert "'zone-1'" in first.detail and "vehicle.min_clearance_m 250 m included" in first.detail
