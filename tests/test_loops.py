"""Loops and out-and-back routes against brute force over the rules of docs/loops.md.

The oracle takes only the planner's node *positions* (the physical nodes of the out-and-back
graph) and the mission; everything else is its own: geodesic distances and azimuths with
pyproj, leg feasibility with shapely against the expanded zones (slightly shrunk, so that
legs touching a zone's boundary at its vertex nodes count as clear), the turn limit, the
range, eq. 4 with every AOI's value counted once, and depth-first enumeration of every
route of the stated form: out from the start through nodes of strictly increasing distance
from the start, then back through nodes of strictly decreasing distance from the end.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pyproj
import pytest
import shapely

from planner_core.errors import InfeasibleMissionError
from planner_core.graph import build_graph
from planner_core.mission import AreaOfInterest, Mission, NoGoZone, Options, Vehicle, Weights
from planner_core.planner import plan

GEOD = pyproj.Geod(ellps="WGS84")


def _turn(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _loop_mission(seed: int) -> Mission:
    rng = np.random.default_rng(seed)
    start = (float(rng.uniform(-20, 20)), float(rng.uniform(-50, 50)))
    gap = float(rng.choice([0.0, 0.0, 3000.0]))  # a loop, or an end near the start
    end = start if gap == 0 else GEOD.fwd(*start, float(rng.uniform(0, 360)), gap)[:2]
    aois = []
    for i in range(int(rng.integers(2, 4))):
        lon, lat, _ = GEOD.fwd(*start, float(rng.uniform(0, 360)), float(rng.uniform(8e3, 20e3)))
        aois.append(
            AreaOfInterest(f"a{i}", ("f", i + 2), lon, lat, 300.0, float(rng.uniform(0.2, 1)))
        )
    zones: tuple[NoGoZone, ...] = ()
    if rng.random() < 0.6:
        clon, clat, _ = GEOD.fwd(*start, float(rng.uniform(0, 360)), float(rng.uniform(6e3, 12e3)))
        zones = (NoGoZone("z", ("f", 9), circle=(clon, clat, float(rng.uniform(1500, 3000)))),)
    return Mission(
        start=start,
        end=(float(end[0]), float(end[1])),
        vehicle=Vehicle(
            turn_radius_m=1000.0,
            max_turn_deg=float(rng.choice([90.0, 120.0])),
            cruise_speed_mps=30.0,
            max_range_m=float(rng.uniform(40e3, 70e3)),
            nav_drift_mps=0.0,
        ),
        weights=Weights(length=1.0, aoi=float(rng.choice([0.3, 1.0])), waypoints=0.1),
        options=Options(
            routes=1,
            points_per_ring=2,
            ring_spacing_m=9000.0,
            turn_model="point",
            order="auto" if gap == 0 else "out_and_back",  # a loop is out and back by itself
        ),
        aois=tuple(aois),
        nogo_zones=zones,
    )


def _physical_nodes(mission: Mission) -> tuple[np.ndarray, np.ndarray, np.ndarray, object]:
    """(lonlat, xy, AOI index) of the planner's distinct node positions, the start first
    and the end last, and the graph (for its expanded zones)."""
    g = build_graph(mission)
    assert g.order == "out_and_back" and g.base_node is not None
    s, f = int(g.base_node[0]), int(g.base_node[-1])
    bases = [s, *sorted(set(g.base_node.tolist()) - {s, f}), f]
    first = [int(np.flatnonzero(g.base_node == b)[0]) for b in bases]
    aoi = np.array([int(g.aoi_index[g.base_node == b].max()) for b in bases])
    return g.lonlat[first], g.xy[first], aoi, g


def _brute_force(mission: Mission) -> float:
    """The least eq. 4 cost over every out-and-back route of the mission's nodes."""
    return _brute_force_path(mission)[0]


def _brute_force_path(mission: Mission) -> tuple[float, list[int]]:
    """The least eq. 4 cost over every out-and-back route, and that route (node list)."""
    lonlat, xy, aoi, g = _physical_nodes(mission)
    n = lonlat.shape[0]
    shrunk = shapely.buffer(g.zones.merged, -0.05) if not g.zones.is_empty else None
    lon, lat = lonlat[:, 0], lonlat[:, 1]
    d_s = np.array([GEOD.inv(*mission.start, lon[i], lat[i])[2] for i in range(n)])
    d_f = np.array([GEOD.inv(lon[i], lat[i], *mission.end)[2] for i in range(n)])
    leg: dict[tuple[int, int], tuple[float, float, float]] = {}
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            az1, az2, dist = GEOD.inv(lon[i], lat[i], lon[j], lat[j])
            if dist <= 0:
                continue
            line = shapely.LineString([xy[i], xy[j]])
            if shrunk is not None and shapely.intersects(line, shrunk):
                continue
            leg[i, j] = (az1 % 360.0, (az2 + 180.0) % 360.0, dist)  # az2: back azimuth
    v, w = mission.vehicle, mission.weights
    wsum = w.length + w.aoi + w.waypoints + w.heading
    per_leg = w.waypoints * (mission.options.waypoint_constant / mission.options.max_waypoints)
    values = [a.value for a in mission.aois]
    best, best_path = math.inf, []

    def finish(path: list[int], length: float) -> None:
        nonlocal best, best_path
        got = {int(aoi[p]) for p in path if aoi[p] >= 0}
        cost = (
            w.length * length / v.max_range_m
            + per_leg * (len(path) - 1)
            - w.aoi * sum(values[a] for a in got)
        ) / wsum
        if cost < best:
            best, best_path = cost, path

    def walk(path: list[int], length: float, back: bool) -> None:
        u = path[-1]
        for x in range(1, n):
            if (u, x) not in leg:
                continue
            az1, _, dist = leg[u, x]
            if len(path) > 1 and _turn(leg[path[-2], u][1], az1) > v.max_turn_deg + 1e-9:
                continue
            if length + dist > v.max_range_m:
                continue
            if x == n - 1:
                finish([*path, x], length + dist)
                continue
            # out: strictly further from the start; back: strictly nearer the end
            if not back and d_s[x] > d_s[u] and u != n - 1:
                walk([*path, x], length + dist, False)
            if (not back or d_f[x] < d_f[u]) and x != 0:
                walk([*path, x], length + dist, True)

    walk([0], 0.0, False)
    return best, best_path


SEEDS = range(16)


def test_loop_is_optimal_against_brute_force() -> None:
    planned = 0
    for seed in SEEDS:
        mission = _loop_mission(seed)
        oracle = _brute_force(mission)
        try:
            result = plan(mission)
        except InfeasibleMissionError as exc:  # the oracle must agree nothing is feasible
            assert math.isinf(oracle), f"seed {seed}: refused ({exc}), the oracle found {oracle}"
            continue
        assert result.graph.order == "out_and_back"
        assert result.routes[0].cost == pytest.approx(oracle, abs=1e-9), seed
        planned += 1
    assert planned >= 10  # most seeds are feasible: the comparison is not vacuous


def test_an_aoi_passed_out_and_back_counts_once() -> None:
    # one AOI, straight out and back: the value is collected once, whatever the route
    start = (10.0, 45.0)
    lon, lat, _ = GEOD.fwd(*start, 90.0, 12e3)
    aoi = AreaOfInterest("a", ("f", 2), lon, lat, 300.0, 1.0)
    m = replace(_loop_mission(0), aois=(aoi,), nogo_zones=(), start=start, end=start)
    m = replace(
        m,
        weights=Weights(length=0.1, aoi=1.0, waypoints=0.0),
        vehicle=replace(m.vehicle, max_turn_deg=120.0),
        options=replace(m.options, points_per_ring=4),
    )
    result = plan(m)
    r = result.routes[0]
    assert r.aois_visited == ("a",)
    assert r.cost_terms["aoi"] == pytest.approx(-1.0 / 1.1)
    assert r.cost == pytest.approx(_brute_force(m), abs=1e-9)
