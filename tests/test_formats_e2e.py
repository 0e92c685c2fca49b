"""Every format rendered from a real plan (small mission), read back independently."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest
from _missions import square

from planner_core import (
    AreaOfInterest,
    InfeasibleMissionError,
    Mission,
    NoGoZone,
    Options,
    Vehicle,
    Weights,
)
from planner_core.graph import build_graph
from planner_core.planner import PlanResult, plan
from service.formats import FORMATS, render, render_failure

GPX = "{http://www.topografix.com/GPX/1/1}"
KML = "{http://www.opengis.net/kml/2.2}"
SVG = "{http://www.w3.org/2000/svg}"


MISSION = Mission(
    start=(10.0, 45.0),
    end=(11.0, 45.3),
    vehicle=Vehicle(10_000.0, 60.0, 40.0, 150_000.0, 0.05),
    weights=Weights(length=1.0, aoi=1.0),
    options=Options(routes=3, points_per_ring=4, include=frozenset({"graph"}), densify_m=100.0),
    approach_azimuth_deg=80.0,
    nogo_zones=(
        NoGoZone("block", ("mission", "features", 2), polygons=((square(10.5, 45.15, 0.05),),)),
        NoGoZone("disc", ("mission", "features", 5), circle=(10.6, 45.35, 4000.0)),
    ),
    aois=(
        AreaOfInterest("aoi-1", ("mission", "features", 3), 10.4, 45.3, 3000.0, 0.9),
        AreaOfInterest("aoi-2", ("mission", "features", 4), 10.7, 45.05, 3000.0, 0.6),
    ),
    start_field=("mission", "features", 0),
    end_field=("mission", "features", 1),
)


@pytest.fixture(scope="module")
def result() -> PlanResult:
    return plan(MISSION)


def test_all_formats_round_trip_real_routes(result: PlanResult) -> None:
    assert result.routes
    bodies = {fmt: render(result, fmt=fmt).body for fmt in FORMATS}
    doc = json.loads(bodies["geojson"])
    for feature, route in zip(doc["features"], result.routes, strict=True):
        coords = np.array(feature["geometry"]["coordinates"])
        np.testing.assert_allclose(
            coords[feature["properties"]["waypoint_indices"]], route.lonlat, atol=1e-12
        )
    *simple, landing = json.loads(bodies["qgc-plan"])["mission"]["items"]
    latlon = np.array([i["params"][4:6] for i in simple] + [landing["landCoordinate"][:2]])
    np.testing.assert_allclose(latlon[:, ::-1], result.routes[0].lonlat, atol=1e-12)
    gpx = ET.fromstring(bodies["gpx"])
    for rte, route in zip(gpx.findall(f"{GPX}rte"), result.routes, strict=True):
        pts = np.array(
            [[float(p.get("lon", "")), float(p.get("lat", ""))] for p in rte.iter(f"{GPX}rtept")]
        )
        np.testing.assert_allclose(pts, route.lonlat, atol=1e-9)
    kml = ET.fromstring(bodies["kml"])
    folders = {f.findtext(f"{KML}name"): f for f in kml.iter(f"{KML}Folder")}
    expanded = folders["No-go zones, expanded for navigation drift"].findall(f"{KML}Placemark")
    assert expanded  # the graph's expanded geometry, converted to lon/lat
    svg = ET.fromstring(bodies["svg"])
    ids = {el.get("id") for el in svg.iter()}
    assert {f"route-{r.rank}" for r in result.routes} <= ids
    fills = {el.get("fill") for el in svg.iter(f"{SVG}path")}
    assert "#ffcdd2" in fills  # expanded zones drawn
    nodes = [c for c in svg.iter(f"{SVG}circle") if c.get("fill") in ("#1f77b4", "#00bcd4")]
    assert len(nodes) >= 1  # graph nodes with include=graph


def test_failure_svg_with_the_real_graph() -> None:
    mission = replace(MISSION, approach_azimuth_deg=250.0, approach_tolerance_deg=10.0)
    with pytest.raises(InfeasibleMissionError) as info:
        plan(mission)
    out = render_failure(mission, build_graph(mission), info.value)
    text = " ".join(t.text or "" for t in ET.fromstring(out.body).iter(f"{SVG}text"))
    assert "No feasible route" in text and info.value.constraint in text
