"""Loops, a C-shaped zone and a landing approached from beyond the end, over HTTP and CLI.

Every route is checked independently of the planner: its GeoJSON vertices with pyproj (closed
at the start, turns within the limit, length within the range, the approach azimuth), the
AOIs it flies through (a vertex on the centre) against its AOI term (each value counted
once), and its flown track (``options.include: ["track"]``) against every zone's polygon
measured geodesically (tests/_track_oracle.py).
"""

from __future__ import annotations

import json
import pathlib
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pyproj
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.cli import main
from service.http.app import create_app
from service.settings import Settings
from tests._track_oracle import signed_clearance_m

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

GEOD = pyproj.Geod(ellps="WGS84")
S = (10.0, 45.0)


def _at(origin: tuple[float, float], az: float, d: float) -> list[float]:
    lon, lat, _ = GEOD.fwd(origin[0], origin[1], az, d)
    return [float(lon), float(lat)]


def _pt(role: str, xy: list[float] | tuple[float, float], fid: str | None = None, **p: Any) -> Any:
    f: dict[str, Any] = {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": list(xy)},
        "properties": {"role": role, **p},
    }
    if fid is not None:
        f["id"] = fid
    return f


def _zone(fid: str, ring: list[list[float]]) -> Any:
    return {
        "type": "Feature",
        "id": fid,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
        "properties": {"role": "nogo"},
    }


def _doc(features: list[Any], vehicle: dict[str, Any], weights: dict[str, Any], k: int) -> Any:
    return {
        "mission": {"type": "FeatureCollection", "features": features},
        "vehicle": vehicle,
        "weights": weights,
        "options": {"routes": k, "include": ["track"]},
    }


def loop_doc() -> Any:
    """Take off, survey two AOIs past a zone, land where it took off."""
    block = _at(S, 80, 12000)
    return _doc(
        [
            _pt("start", S),
            _pt("end", S),
            _pt("aoi", _at(S, 40, 15000), "mill", radius_m=1000, value=0.9),
            _pt("aoi", _at(S, 120, 20000), "bridge", radius_m=1000, value=0.7),
            _zone("range", [_at(block, b, 2500) for b in (45, 135, 225, 315, 45)]),
        ],
        {"turn_radius_m": 2000, "max_turn_deg": 90, "cruise_speed_mps": 30, "max_range_m": 80000},
        {"length": 1, "aoi": 1, "waypoints": 0.1},
        2,
    )


def c_shape_doc() -> Any:
    """An annulus round the start (8-12 km), open over 30 deg facing away from the end."""
    outer = [_at(S, a, 12000) for a in range(285, 616, 10)] + [_at(S, 255, 12000)]
    inner = [_at(S, 255, 8000)] + [_at(S, a, 8000) for a in range(245, -86, -10)]
    return _doc(
        [_pt("start", S), _pt("end", _at(S, 90, 50000)), _zone("c", [*outer, *inner, outer[0]])],
        {"turn_radius_m": 1000, "max_turn_deg": 90, "cruise_speed_mps": 30, "max_range_m": 150000},
        {"length": 1},
        1,
    )


def beyond_doc() -> Any:
    """Land heading west at an end 40 km east of the start: the approach comes from beyond."""
    end = _pt("end", _at(S, 90, 40000), approach_azimuth_deg=270, approach_tolerance_deg=20)
    return _doc(
        [_pt("start", S), end],
        {"turn_radius_m": 2000, "max_turn_deg": 90, "cruise_speed_mps": 30, "max_range_m": 80000},
        {"length": 1, "heading": 1},
        1,
    )


def maze_doc() -> Any:
    """Four corridors joined at alternate ends: the route turns back three times, which
    neither the forward order nor out and back allows (their 422s are checked below)."""

    def ll(x_km: float, y_km: float) -> list[float]:  # km east, km north of S
        return _at(_at(S, 90, x_km * 1000), 0, y_km * 1000)

    def wall(fid: str, x0: float, x1: float, y0: float, y1: float) -> Any:
        return _zone(fid, [ll(x0, y0), ll(x1, y0), ll(x1, y1), ll(x0, y1), ll(x0, y0)])

    return _doc(
        [
            _pt("start", ll(-8, 8.3)),
            _pt("end", ll(10, -4.3)),
            wall("top", 0, 45.6, 10, 10.6),
            wall("east", 45, 45.6, -7.2, 10.6),
            wall("bottom", 0, 45.6, -7.2, -6.6),
            wall("west", 0, 0.6, -7.2, 6.6),
            wall("wall-1", 0, 38, 6, 6.6),
            wall("wall-2", 12, 45, 1.7, 2.3),
            wall("wall-3", 0, 38, -2.6, -2.0),
        ],
        {
            "turn_radius_m": 300,
            "max_turn_deg": 120,
            "cruise_speed_mps": 30,
            "max_range_m": 300000,
            "nav_drift_mps": 0,
        },
        {"length": 1, "waypoints": 0.1},
        2,
    )


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, queue_length=4))) as c:
        yield c


def _turn(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def check_routes(doc: Any, body: Any) -> list[dict[str, Any]]:
    """Every independent check of the module docstring; returns the routes."""
    feats = doc["mission"]["features"]
    start = next(f for f in feats if f["properties"]["role"] == "start")["geometry"]["coordinates"]
    end_f = next(f for f in feats if f["properties"]["role"] == "end")
    end = end_f["geometry"]["coordinates"]
    veh, w = doc["vehicle"], doc["weights"]
    routes = [f for f in body["features"] if f["properties"].get("role") == "route"]
    tracks = {
        f["properties"]["route_rank"]: f
        for f in body["features"]
        if f["properties"].get("role") == "track"
    }
    assert routes
    for r in routes:
        c = np.asarray(r["geometry"]["coordinates"])
        assert GEOD.inv(*c[0], *start)[2] < 0.01 and GEOD.inv(*c[-1], *end)[2] < 0.01
        fwd, back, dist = GEOD.inv(c[:-1, 0], c[:-1, 1], c[1:, 0], c[1:, 1])
        arrive = (np.asarray(back) + 180.0) % 360.0
        turns = [_turn(arrive[i], fwd[i + 1]) for i in range(len(fwd) - 1)]
        assert max(turns, default=0.0) <= veh["max_turn_deg"] + 1e-6
        assert float(np.sum(dist)) <= veh["max_range_m"] + 1e-6
        if "approach_azimuth_deg" in end_f["properties"]:
            dev = _turn(arrive[-1], end_f["properties"]["approach_azimuth_deg"])
            assert dev <= end_f["properties"]["approach_tolerance_deg"] + 1e-6
        visited = {
            f["id"]
            for f in feats
            if f["properties"]["role"] == "aoi"
            and any(GEOD.inv(*p, *f["geometry"]["coordinates"])[2] < 0.01 for p in c)
        }
        assert set(r["properties"]["aois_visited"]) == visited
        value = sum(f["properties"]["value"] for f in feats if f.get("id") in visited)
        wsum = sum(w.values())
        assert r["properties"]["cost_terms"]["aoi"] == pytest.approx(
            -w.get("aoi", 0) * value / wsum
        )
        track = np.asarray(tracks[r["properties"]["rank"]]["geometry"]["coordinates"])
        for f in feats:
            if f["properties"]["role"] == "nogo":
                ring = np.asarray(f["geometry"]["coordinates"][0])
                assert signed_clearance_m(track, ring, step_m=50.0) >= -0.01
    return routes


@pytest.mark.parametrize("make", [loop_doc, c_shape_doc, beyond_doc])
def test_out_and_back_missions_plan_over_http(client: TestClient, make: Any) -> None:
    doc = make()
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["plan"]["order"] == "out_and_back"
    check_routes(doc, body)
    codes = {x["code"] for x in body["plan"]["warnings"]}
    # the loop is chosen for what it is; the other two fall back from the forward order
    assert ("out-and-back-order" in codes) == (make is not loop_doc)
    if make is not loop_doc:
        forward = json.loads(json.dumps(doc))
        forward["options"]["order"] = "forward"
        refused = client.post("/v1/plans", json=forward)
        assert refused.status_code == 422, refused.text


def test_a_maze_plans_in_the_free_order_and_the_ordered_422s_are_true(
    client: TestClient,
) -> None:
    doc = maze_doc()
    root = pathlib.Path(__file__).resolve().parents[1]
    shipped = json.loads((root / "examples" / "maze_scenario.json").read_text())
    assert shipped == {**doc, "options": {"routes": 2}}  # the example is this mission
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["plan"]["order"] == "free"
    assert "free-order" in {w["code"] for w in body["plan"]["warnings"]}
    routes = check_routes(doc, body)
    # the best route turns back three times: its vertices go east, west, east, west
    c = np.asarray(routes[0]["geometry"]["coordinates"])
    east = np.sign(np.diff(c[:, 0]))
    assert np.count_nonzero(np.diff(east[east != 0])) >= 3
    for order in ("forward", "out_and_back"):
        doc["options"]["order"] = order
        refused = client.post("/v1/plans", json=doc)
        assert refused.status_code == 422 and refused.json()["constraint"] == "zones", order


def test_the_loop_visits_both_aois_once(client: TestClient) -> None:
    routes = check_routes(loop_doc(), client.post("/v1/plans", json=loop_doc()).json())
    assert all(sorted(r["properties"]["aois_visited"]) == ["bridge", "mill"] for r in routes)


@pytest.mark.parametrize("make", [loop_doc, c_shape_doc, beyond_doc, maze_doc])
def test_out_and_back_missions_plan_with_the_cli(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], make: Any
) -> None:
    doc = make()
    path = tmp_path / "req.json"
    path.write_text(json.dumps(doc))
    assert main(["plan", str(path)]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["plan"]["order"] == ("free" if make is maze_doc else "out_and_back")
    check_routes(doc, body)


def test_a_sequence_on_a_loop_is_a_422_naming_it(client: TestClient) -> None:
    doc = loop_doc()
    doc["mission"]["features"].append(
        _pt("waypoint", _at(S, 200, 9000), "w", required=True, sequence=1)
    )
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 422
    assert r.json()["constraint"] == "required_waypoint" and "'w'" in r.json()["detail"]
    del doc["mission"]["features"][-1]["properties"]["sequence"]
    ok = client.post("/v1/plans", json=doc)
    assert ok.status_code == 200, ok.text
    for route in check_routes(doc, ok.json()):
        c = route["geometry"]["coordinates"]
        assert any(GEOD.inv(*p, *_at(S, 200, 9000))[2] < 0.01 for p in c)


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    lon=st.floats(-60, 60),
    lat=st.floats(-60, 60),
    aois=st.lists(
        st.tuples(st.floats(0, 360), st.floats(6000, 20000), st.floats(0.1, 1.0)),
        min_size=1,
        max_size=3,
    ),
    zone=st.one_of(st.none(), st.tuples(st.floats(0, 360), st.floats(6000, 14000))),
    turn=st.sampled_from([60.0, 90.0, 120.0]),
)
def test_generated_loops_are_flyable_and_count_each_aoi_once(
    client: TestClient,
    lon: float,
    lat: float,
    aois: list[tuple[float, float, float]],
    zone: tuple[float, float] | None,
    turn: float,
) -> None:
    home = (lon, lat)
    feats = [_pt("start", home), _pt("end", home)]
    for i, (az, d, v) in enumerate(aois):
        feats.append(_pt("aoi", _at(home, az, d), f"a{i}", radius_m=500, value=round(v, 3)))
    if zone is not None:
        mid = _at(home, zone[0], zone[1])
        feats.append(_zone("z", [_at(mid, b, 2000) for b in (0, 90, 180, 270, 0)]))
    doc = _doc(
        feats,
        {"turn_radius_m": 1000, "max_turn_deg": turn, "cruise_speed_mps": 25, "max_range_m": 70000},
        {"length": 1, "aoi": 1, "waypoints": 0.1},
        2,
    )
    r = client.post("/v1/plans", json=doc)
    if r.status_code == 422:  # an AOI inside the zone, or no loop within the limits: said so
        assert r.json()["detail"]
        return
    assert r.status_code == 200, r.text
    assert r.json()["plan"]["order"] == "out_and_back"
    check_routes(doc, r.json())


def test_the_readme_loop_example_plans(client: TestClient) -> None:
    root = pathlib.Path(__file__).resolve().parents[1]
    doc = json.loads((root / "examples" / "loop_scenario.json").read_text())
    assert "examples/loop_scenario.json" in (root / "README.md").read_text()
    doc["options"]["include"] = ["track"]
    r = client.post("/v1/plans", json=doc)
    assert r.status_code == 200 and r.json()["plan"]["order"] == "out_and_back"
    check_routes(doc, r.json())
