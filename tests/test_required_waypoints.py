"""Required waypoints end to end over HTTP: on every returned route, or a 422 that names them.

Independent checks: a route flies through a waypoint when one of its GeoJSON vertices is the
waypoint's position (pyproj distance below a centimetre); its order along the route is read
from those vertices.
"""

from __future__ import annotations

import copy
import json
import pathlib
import re
import warnings
from collections.abc import Iterator
from typing import Any

import pyproj
import pytest

from service.http.app import create_app
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
GEOD = pyproj.Geod(ellps="WGS84")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, queue_length=4))) as c:
        yield c


def _readme() -> dict[str, Any]:
    (block,) = re.findall(r"```json\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    doc: dict[str, Any] = json.loads(block)
    return doc


def _with(*points: tuple[str, float, float, dict[str, Any]]) -> dict[str, Any]:
    doc = copy.deepcopy(_readme())
    for ident, lon, lat, props in points:
        doc["mission"]["features"].append(
            {
                "type": "Feature",
                "id": ident,
                "geometry": {"type": "Point", "coordinates": [lon, lat]},
                "properties": {"role": "waypoint", **props},
            }
        )
    return doc


def _visits(route: dict[str, Any], lon: float, lat: float) -> list[int]:
    coords = route["geometry"]["coordinates"]
    return [i for i, (x, y) in enumerate(coords) if GEOD.inv(x, y, lon, lat)[2] < 0.01]


def _routes(body: dict[str, Any]) -> list[dict[str, Any]]:
    return [f for f in body["features"] if "rank" in f["properties"]]


def test_every_route_flies_through_the_required_waypoints(client: TestClient) -> None:
    free = client.post("/v1/plans", json=_readme()).json()
    a, b = (10.5, 45.05), (10.75, 45.27)
    assert not any(_visits(r, *a) for r in _routes(free))  # off today's routes
    doc = _with(("a", *a, {"required": True}), ("b", *b, {"required": True}))
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200, r.text
    routes = _routes(r.json())
    assert len(routes) == 3 and r.json()["plan"]["exhaustive"] is True
    for route in routes:
        assert _visits(route, *a) and _visits(route, *b)
        assert route["properties"]["cost"] >= _routes(free)[0]["properties"]["cost"]


def test_a_sequence_orders_them_and_one_against_the_forward_order_is_named(
    client: TestClient,
) -> None:
    a, b = (10.5, 45.05), (10.75, 45.27)  # a lies before b in the forward order
    doc = _with(
        ("a", *a, {"required": True, "sequence": 1}), ("b", *b, {"required": True, "sequence": 2})
    )
    ok = client.post("/v1/plans", json=doc)
    assert ok.status_code == 200
    for route in _routes(ok.json()):
        assert _visits(route, *a)[0] < _visits(route, *b)[0]
    swapped = _with(
        ("a", *a, {"required": True, "sequence": 2}), ("b", *b, {"required": True, "sequence": 1})
    )
    bad = client.post("/v1/plans", json=swapped)
    assert bad.status_code == 422
    problem = bad.json()
    assert problem["constraint"] == "required_waypoint"
    assert "'b'" in problem["detail"] and "'a'" in problem["detail"]


def test_a_required_waypoint_inside_a_zone_is_a_validation_error_naming_both(
    client: TestClient,
) -> None:
    doc = _with(("inside", 10.5, 45.15, {"required": True}))  # in the range-area zone
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422
    errors = r.json()["errors"]
    assert any("'inside'" in e["detail"] and "'range-area'" in e["detail"] for e in errors)
    assert errors[0]["pointer"].startswith("/mission/features/5")
    # not required: dropped with a warning, as before
    r2 = client.post("/v1/plans", json=_with(("inside", 10.5, 45.15, {})))
    assert r2.status_code == 200
    assert "waypoint-inside-nogo" in {w["code"] for w in r2.json()["plan"]["warnings"]}


def test_an_unreachable_required_waypoint_is_a_422_naming_it(client: TestClient) -> None:
    doc = _with(("far", 12.5, 46.5, {"required": True}))  # outside the range ellipse
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422
    problem = r.json()
    assert problem["constraint"] == "required_waypoint" and "'far'" in problem["detail"]


def test_a_sequence_without_required_is_refused(client: TestClient) -> None:
    r = client.post("/v1/plans", json=_with(("x", 10.5, 45.05, {"sequence": 1})))
    assert r.status_code == 422
    assert any(e["pointer"].endswith("/properties/sequence") for e in r.json()["errors"])
