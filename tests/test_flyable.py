"""Fillet mode end to end: every route the planner returns can be flown with arcs of the
turn radius and stays out of every zone while doing so.

Judged by the independent oracle of ``tests/_track_oracle.py`` (fillets built on the
ellipsoid with ``pyproj.Geod``, clearance measured in a local azimuthal-equidistant plane at
every track point), never by the planner's own track: per route, each leg holds the
tangents of both its ends, each turn is within ``max_turn_deg``, and the flown track keeps
out of every original zone (and keeps ``min_clearance_m`` from it, a lower bound). A
mission the planner refuses must be refused with a documented error.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from _missions import GEOD, circle_zone, mission, polygon_zone, square
from _track_oracle import oracle_track, signed_clearance_m
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core import plan
from planner_core.errors import ComputeBudgetExceededError, InfeasibleMissionError
from planner_core.mission import Mission, NoGoZone

#: Scales: (turn radius m, mission length m, drift m/s)
SCALES = ((6000.0, 400_000.0, 0.05), (80.0, 8_000.0, 0.0), (5.0, 3_000.0, 0.0))


def _circle_clearance_m(points: np.ndarray, zone: NoGoZone) -> float:
    assert zone.circle is not None
    lon, lat, radius = zone.circle
    n = points.shape[0]
    _, _, d = GEOD.inv(np.full(n, lon), np.full(n, lat), points[:, 0], points[:, 1])
    return float(np.min(d)) - radius


def _zone_clearance_m(points: np.ndarray, zone: NoGoZone, step_m: float) -> float:
    if zone.circle is not None:
        return _circle_clearance_m(points, zone)
    return min(signed_clearance_m(points, poly[0], step_m=step_m) for poly in zone.polygons)


def assert_flyable(m: Mission, result: object) -> None:
    """The oracle's verdict on every route of a plan (see the module docstring)."""
    v = m.vehicle
    for route in result.routes:  # type: ignore[attr-defined]
        assert not route.margin_entries
        assert np.all(route.turn_angles_deg <= v.max_turn_deg + 1e-6)
        oracle = oracle_track(route.lonlat, v.turn_radius_m)
        _, _, legs = GEOD.inv(
            route.lonlat[:-1, 0], route.lonlat[:-1, 1], route.lonlat[1:, 0], route.lonlat[1:, 1]
        )
        t_out = [0.0, *oracle.tangent_out_m]
        t_in = [*oracle.tangent_in_m, 0.0]
        need = np.asarray(t_out) + np.asarray(t_in)
        assert np.all(need <= np.asarray(legs) + 0.01 + 1e-6 * v.turn_radius_m), (need, legs)
        for zone in m.nogo_zones:
            truth = _zone_clearance_m(oracle.points, zone, max(1.0, v.turn_radius_m / 50.0))
            assert truth > 0.0, f"route {route.rank} flies {-truth:.2f} m into {zone.id}"
            assert route.min_clearance_m is not None
            assert route.min_clearance_m <= truth + 0.05


def _wall_mission(radius: float, length: float, drift: float, *, turn: float = 90.0) -> Mission:
    """A wall across the straight line, longer on one side: the route must wrap its end."""
    deg = length / 111_000.0
    lat = 45.0
    start, end = (10.0, lat), (10.0 + deg, lat)
    half = 0.01 * deg
    wall = polygon_zone(
        "wall",
        [
            (10.0 + 0.5 * deg - half, lat - 0.15 * deg),
            (10.0 + 0.5 * deg + half, lat - 0.15 * deg),
            (10.0 + 0.5 * deg + half, lat + 0.3 * deg),
            (10.0 + 0.5 * deg - half, lat + 0.3 * deg),
        ],
    )
    m = mission(start, end, zones=(wall,), turn_radius_m=radius, drift_mps=drift, routes=2)
    return replace(m, vehicle=replace(m.vehicle, max_turn_deg=turn, max_range_m=2.0 * length))


@pytest.mark.parametrize(("radius", "length", "drift"), SCALES)
def test_corner_wrapping_routes_are_flyable_and_hug_the_corner(
    radius: float, length: float, drift: float
) -> None:
    m = _wall_mission(radius, length, drift)
    fillet = plan(m)
    assert_flyable(m, fillet)
    point = plan(replace(m, options=replace(m.options, turn_model="point")))
    # the point-mode route cuts the corner when flown; the fillet route pays only for arcs
    best, shortest = fillet.routes[0], point.routes[0]
    assert best.track is not None
    assert best.track_length_m <= 1.03 * shortest.length_m + 4.0 * radius * 0.05
    assert best.length_m >= shortest.length_m - 1e-6


def _random_mission(data: st.DataObject) -> Mission:
    radius, length, drift = data.draw(st.sampled_from(SCALES))
    turn = data.draw(st.sampled_from([45.0, 60.0, 90.0, 120.0]))
    deg = length / 111_000.0
    lat = data.draw(st.floats(-60.0, 60.0))
    start, end = (10.0, lat), (10.0 + deg, lat + data.draw(st.floats(-0.3, 0.3)) * deg)
    zones: list[NoGoZone] = []
    for i in range(data.draw(st.integers(1, 4))):
        cx = 10.0 + data.draw(st.floats(0.2, 0.8)) * deg
        cy = lat + data.draw(st.floats(-0.25, 0.25)) * deg
        size = data.draw(st.floats(0.02, 0.12)) * deg
        if data.draw(st.booleans()):
            zones.append(
                circle_zone(f"c{i}", cx, cy, size * 111_000.0 * math.cos(math.radians(lat)))
            )
        else:
            zones.append(
                replace(polygon_zone(f"p{i}", [tuple(p) for p in square(cx, cy, size)[:-1]]))
            )
    m = mission(start, end, zones=tuple(zones), turn_radius_m=radius, drift_mps=drift, routes=2)
    return replace(m, vehicle=replace(m.vehicle, max_turn_deg=turn, max_range_m=1.6 * length))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_generated_missions_are_flown_out_of_every_zone(data: st.DataObject) -> None:
    m = _random_mission(data)
    try:
        result = plan(m)
    except InfeasibleMissionError as err:  # documented: names the blocking constraint
        assert err.constraint in {"range", "zones", "turn_limit", "turn_radius"}
        assert err.detail
        return
    except ComputeBudgetExceededError:  # documented: a guard, not a crash
        return
    assert_flyable(m, result)
    codes = {w.code for w in result.warnings}
    assert not codes & {"track-enters-margin", "leg-shorter-than-turns"}


def test_point_mode_keeps_the_paper_semantics() -> None:
    """``turn_model: "point"`` (and the paper's algorithm) plan polylines as before: the
    corner-cutting route of a box, with its warning."""
    zone = NoGoZone("box", ("zones", "box"), polygons=((square(0.0, 0.0, 0.01),),))
    m = mission((-0.03, -0.004), (0.03, 0.002), zones=(zone,), turn_radius_m=300.0,
                drift_mps=0.0, routes=1)  # fmt: skip
    point = plan(replace(m, options=replace(m.options, turn_model="point")))
    assert point.routes[0].margin_entries
    assert "track-enters-margin" in {w.code for w in point.warnings}
    fillet = plan(m)
    assert_flyable(m, fillet)
    paper = plan(replace(m, options=replace(m.options, algorithm="paper")))
    assert [r.lonlat.tolist() for r in paper.routes] == [
        r.lonlat.tolist()
        for r in plan(
            replace(m, options=replace(m.options, algorithm="paper", turn_model="point"))
        ).routes
    ]


def test_flyable_only_in_point_mode_is_a_422_with_the_numbers() -> None:
    """The end 1 km past the exit of an 890 m gap between two zones: point mode turns 66 deg
    there; fillets of 3 km cannot in the forward order, and the range forbids going around
    (out and back, a turn round past the end lands on it)."""
    a = polygon_zone("north", [(10.3, 45.004), (10.7, 45.004), (10.7, 45.3), (10.3, 45.3)])
    b = polygon_zone("south", [(10.3, 44.996), (10.7, 44.996), (10.7, 44.7), (10.3, 44.7)])
    m = mission((10.0, 45.0), (10.705, 45.012), zones=(a, b), turn_radius_m=3000.0,
                drift_mps=0.0, routes=1, ring_spacing_m=1000.0)  # fmt: skip
    m = replace(m, vehicle=replace(m.vehicle, max_turn_deg=120.0))
    point = plan(replace(m, options=replace(m.options, turn_model="point")))
    assert point.routes
    # out and back, the aircraft flies past the end and turns round onto it
    assert plan(m).graph.order == "out_and_back"
    with pytest.raises(InfeasibleMissionError) as info:
        plan(replace(m, options=replace(m.options, order="forward")))
    err = info.value
    assert err.constraint == "turn_radius"
    assert err.field == ("vehicle", "turn_radius_m")
    assert "flyable only with point turns" in err.detail
    assert (
        " m long but its turns need " in err.detail or "into an expanded no-go zone" in err.detail
    )
