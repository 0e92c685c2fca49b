"""Infeasible missions: one small mission built to fail for each blocking constraint.

Each test checks the constraint named, the numbers in ``diagnostics`` against an independent
computation (pyproj geodesics, the graph's own arrays, or re-planning with the limit the
diagnosis says would be enough), and that the SVG failure rendering carries the reason.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pyproj
import pytest
import shapely
from _missions import square

from planner_core import InfeasibleMissionError, Mission, NoGoZone, Options, Vehicle, Weights
from planner_core.cost import CostModel
from planner_core.diagnostics import diagnose_infeasible
from planner_core.graph import build_graph
from planner_core.mission import AreaOfInterest
from planner_core.planner import plan
from service.formats import render_failure

GEOD = pyproj.Geod(ellps="WGS84")
SVG = "{http://www.w3.org/2000/svg}"
START, END = (10.0, 45.0), (11.0, 45.3)
D_IF = float(GEOD.inv(*START, *END)[2])


BASE = Mission(
    start=START,
    end=END,
    vehicle=Vehicle(10_000.0, 60.0, 40.0, 150_000.0, 0.05),
    weights=Weights(length=1.0, aoi=1.0),
    options=Options(routes=3, points_per_ring=4),
    start_field=("mission", "features", 0),
    end_field=("mission", "features", 1),
)
BLOCK = NoGoZone("block", ("mission", "features", 2), polygons=((square(10.5, 45.15, 0.08),),))


def diagnose(mission: Mission) -> InfeasibleMissionError:
    """The improved diagnosis on the mission's own graph (after checking plan() fails)."""
    with pytest.raises(InfeasibleMissionError):
        plan(mission)
    graph = build_graph(mission)
    aoi_values = np.array([a.value for a in mission.aois], dtype=np.float64)
    costs = CostModel.from_mission(mission).edge_costs(graph, aoi_values)
    return diagnose_infeasible(mission, graph, costs)


def failure_text(mission: Mission, error: InfeasibleMissionError) -> str:
    root = ET.fromstring(render_failure(mission, None, error).body)
    ids = {el.get("id") for el in root.iter()}
    assert "failure" in ids and "route-1" not in ids
    return " ".join(t.text or "" for t in root.iter(f"{SVG}text"))


def test_end_beyond_max_range_in_a_straight_line() -> None:
    mission = replace(BASE, vehicle=replace(BASE.vehicle, max_range_m=0.8 * D_IF))
    with pytest.raises(InfeasibleMissionError) as info:
        plan(mission)
    err = info.value
    assert err.constraint == "range"
    numbers = err.diagnostics
    straight = numbers.get("straight_line_m", numbers.get("distance_m"))
    assert straight == pytest.approx(D_IF, abs=1.0)
    assert numbers["max_range_m"] == pytest.approx(0.8 * D_IF)
    assert f"{D_IF / 1000:.1f}" in err.detail
    assert "No feasible route" in failure_text(mission, err)


def test_approach_no_leg_can_meet() -> None:
    # F is approached from the south-west by every node of the semicircles; ask for an
    # arrival towards 250 deg. The approach-line nodes (beyond F, to the east-north-east) lie
    # outside a range ellipse this tight, so no leg into F can meet the tolerance.
    tight = replace(BASE.vehicle, max_range_m=D_IF + 15_000.0)
    mission = replace(BASE, vehicle=tight, approach_azimuth_deg=250.0, approach_tolerance_deg=10.0)
    err = diagnose(mission)
    assert err.constraint == "approach_tolerance"
    d = err.diagnostics
    assert d["edges_into_end_within_approach_tolerance"] == 0
    assert d["edges_into_end"] > 0
    assert d["closest_arrival_deviation_deg"] > 10.0
    # Independent: the deviation of the best leg into F, from the graph's arrays.
    graph = build_graph(mission)
    into = graph.dst == graph.n_nodes - 1
    dev = np.abs((graph.azimuth_arrival_deg[into] - 250.0 + 180.0) % 360.0 - 180.0)
    assert d["closest_arrival_deviation_deg"] == pytest.approx(float(dev.min()), abs=1e-9)
    assert "approach_tolerance_deg 10" in err.detail and "250" in err.detail
    assert "approach_tolerance" in failure_text(mission, err)


def test_turn_limit_so_tight_no_route_exists() -> None:
    # point turns: in fillet mode the corner nodes depend on the turn limit (a 2 deg limit
    # gets dozens of nodes a corner, and a route around the block)
    point = replace(BASE.options, turn_model="point")
    mission = replace(
        BASE,
        nogo_zones=(BLOCK,),
        vehicle=replace(BASE.vehicle, max_turn_deg=2.0),
        options=point,
    )
    err = diagnose(mission)
    assert err.constraint == "turn_limit"
    needed = err.diagnostics["min_turn_limit_needed_deg"]
    assert 2.0 < needed <= 180.0
    assert f"{needed:.1f}" in err.detail
    # Independent: with the limit the diagnosis names the mission plans; 1 deg less it fails.
    wide = replace(BASE.vehicle, max_turn_deg=needed, max_range_m=3 * D_IF)
    routes = plan(replace(mission, vehicle=wide)).routes
    assert max(float(np.max(r.turn_angles_deg, initial=0.0)) for r in routes) <= needed + 1e-9
    with pytest.raises(InfeasibleMissionError):
        plan(replace(mission, vehicle=replace(wide, max_turn_deg=needed - 1.0)))


def test_zones_seal_off_the_end() -> None:
    moat = NoGoZone(
        "moat",
        ("mission", "features", 2),
        polygons=((square(11.0, 45.3, 0.3), square(11.0, 45.3, 0.15)[::-1]),),
    )
    mission = replace(BASE, nogo_zones=(moat,))
    err = diagnose(mission)
    assert err.constraint == "zones"
    assert err.diagnostics["edges_into_end"] >= 0
    assert "seal off the end" in err.detail
    assert err.diagnostics["checks"]["zones"].startswith("blocks")


def _moat(zid: str, at: tuple[float, float], field: int) -> NoGoZone:
    lon, lat = at
    return NoGoZone(
        zid,
        ("mission", "features", field),
        polygons=((square(lon, lat, 0.2), square(lon, lat, 0.1)[::-1]),),
    )


def _enclosed(point: tuple[float, float], zones: tuple[NoGoZone, ...]) -> bool:
    """Independently, in lon/lat: the point lies in a bounded hole of the zones' union."""
    union = shapely.union_all(
        [shapely.Polygon(p[0], holes=p[1:]) for z in zones for p in z.polygons]
    )
    here = shapely.Point(point)
    pieces = getattr(union, "geoms", [union])
    return any(shapely.Polygon(r).contains(here) for g in pieces for r in g.interiors)


def test_a_start_sealed_in_a_hole_is_named_with_its_zone() -> None:
    zones = (_moat("home-moat", START, 2),)
    assert _enclosed(START, zones) and not _enclosed(END, zones)
    err = diagnose(replace(BASE, nogo_zones=zones))
    assert err.constraint == "zones"
    assert "seal off the start (enclosed by zone 'home-moat')" in err.detail
    assert "the end" not in err.detail
    assert err.diagnostics["sealed_sides"] == {"start": ["home-moat"]}
    assert err.field == ("mission", "features", 2)


def test_an_end_ringed_by_four_zones_names_all_four() -> None:
    lon, lat = END
    walls = [  # four bars that together close a ring round the end
        NoGoZone("n", ("mission", "features", 2), polygons=((_box(lon, lat + 0.15, 0.2, 0.03),),)),
        NoGoZone("s", ("mission", "features", 3), polygons=((_box(lon, lat - 0.15, 0.2, 0.03),),)),
        NoGoZone("e", ("mission", "features", 4), polygons=((_box(lon + 0.15, lat, 0.03, 0.2),),)),
        NoGoZone("w", ("mission", "features", 5), polygons=((_box(lon - 0.15, lat, 0.03, 0.2),),)),
    ]
    zones = tuple(walls)
    assert _enclosed(END, zones) and not any(_enclosed(END, (z,)) for z in zones)
    err = diagnose(replace(BASE, nogo_zones=zones))
    assert err.constraint == "zones"
    assert sorted(err.diagnostics["sealed_sides"]["end"]) == ["e", "n", "s", "w"]
    assert "seal off the end (enclosed by zones " in err.detail


def test_names_are_echoed_where_a_feature_is_named() -> None:
    moat = replace(_moat("home-moat", START, 2), name="Home lake")
    err = diagnose(replace(BASE, nogo_zones=(moat,)))
    assert """enclosed by zone 'home-moat' ("Home lake")""" in err.detail
    block = replace(BLOCK, name="Range block")
    mill = AreaOfInterest(
        "a1", ("mission", "features", 3), 10.5, 45.15, 500.0, 0.5, properties={"name": "Mill"}
    )
    result = plan(replace(BASE, nogo_zones=(block,), aois=(mill,)))
    (inside,) = [w for w in result.warnings if w.code == "aoi-inside-nogo"]
    assert """AOI 'a1' ("Mill") lies inside no-go zone 'block' ("Range block")""" in inside.detail


def test_both_sides_sealed() -> None:
    zones = (_moat("a", START, 2), _moat("b", END, 3))
    err = diagnose(replace(BASE, nogo_zones=zones))
    assert err.diagnostics["sealed_sides"] == {"start": ["a"], "end": ["b"]}
    assert "the start (enclosed by zone 'a') and the end (enclosed by zone 'b')" in err.detail


def test_an_open_c_shape_is_not_called_a_seal() -> None:
    # a C round the start, its opening facing away from the end: a way round exists (out
    # through the opening, back past the C), but not with forward legs only
    lon, lat = START
    ring = shapely.Polygon(square(lon, lat, 0.2), holes=[square(lon, lat, 0.1)])
    gap = shapely.box(lon - 0.25, lat - 0.02, lon - 0.05, lat + 0.02)  # west, away from F
    c_shape = shapely.difference(ring, gap)
    zone = NoGoZone(
        "c",
        ("mission", "features", 2),
        polygons=((np.asarray(c_shape.exterior.coords),),),
    )
    assert not _enclosed(START, (zone,)) and not _enclosed(END, (zone,))
    outside = shapely.difference(shapely.box(9.0, 44.0, 12.0, 46.0), c_shape)
    assert outside.geom_type == "Polygon"  # start and end in one free region
    assert outside.contains(shapely.Point(START)) and outside.contains(shapely.Point(END))
    err = diagnose(replace(BASE, nogo_zones=(zone,)))
    assert err.constraint == "zones"
    assert "seal off" not in err.detail and "neither start nor end is enclosed" in err.detail
    assert "round the no-go zones 'c':" in err.detail
    assert err.diagnostics["sealed_sides"] == {}


def _box(lon: float, lat: float, half_lon: float, half_lat: float) -> np.ndarray:
    return np.array(
        [
            [lon - half_lon, lat - half_lat],
            [lon + half_lon, lat - half_lat],
            [lon + half_lon, lat + half_lat],
            [lon - half_lon, lat + half_lat],
            [lon - half_lon, lat - half_lat],
        ]
    )


def test_route_exists_but_longer_than_max_range() -> None:
    # The block forces a detour of a few km; max_range_m allows only 1 % over |IF|.
    mission = replace(
        BASE, nogo_zones=(BLOCK,), vehicle=replace(BASE.vehicle, max_range_m=1.01 * D_IF)
    )
    err = diagnose(mission)
    assert err.constraint == "range"
    shortest = err.diagnostics["shortest_feasible_length_m"]
    assert shortest > mission.vehicle.max_range_m
    assert err.diagnostics["straight_line_m"] == pytest.approx(D_IF, abs=1.0)
    assert f"{shortest / 1000:.1f} km" in err.detail
    # Independent: with max_range_m just above the reported length the mission plans, and
    # no route found is shorter than the reported shortest.
    roomy = replace(mission, vehicle=replace(mission.vehicle, max_range_m=shortest * 1.001))
    routes = plan(roomy).routes
    assert min(r.length_m for r in routes) >= shortest - 1.0
    for family in ("zones", "turn_limit"):
        assert err.diagnostics["checks"][family].startswith("passes")
