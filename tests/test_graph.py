"""build_graph end to end: example scenario, antimeridian, high latitude."""

from __future__ import annotations

import numpy as np
import pytest
from _missions import (
    GEOD,
    circle_zone,
    geodesic_polyline_xy,
    interior_overlap_m,
    load_example,
    mission,
    polygon_zone,
)

from planner_core.errors import ComputeBudgetExceededError, Deadline
from planner_core.graph import build_graph
from planner_core.nodes import NodeKind


def _check_graph(g, sample: int = 1500) -> None:  # type: ignore[no-untyped-def]
    assert g.kinds[0] == NodeKind.START and g.kinds[-1] == NodeKind.END
    assert np.all(g.src < g.dst) and np.all(np.diff(g.src) >= 0)
    assert {"zones", "nodes", "edges"} <= set(g.timings_ms)
    rng = np.random.default_rng(0)
    pick = rng.choice(g.n_edges, size=min(sample, g.n_edges), replace=False)
    lines = geodesic_polyline_xy(g.frame, g.lonlat[g.src[pick]], g.lonlat[g.dst[pick]], n=25)
    assert np.all(interior_overlap_m(lines, g.zones.merged) < 1e-3)
    # a sample of rejected pairs really crosses
    feasible = np.zeros((g.n_nodes, g.n_nodes), dtype=bool)
    feasible[g.src, g.dst] = True
    i, j = np.nonzero(np.triu(~feasible, 1))
    if i.size:
        k = rng.choice(i.size, size=min(300, i.size), replace=False)
        rej = geodesic_polyline_xy(g.frame, g.lonlat[i[k]], g.lonlat[j[k]], n=25)
        assert np.all(interior_overlap_m(rej, g.zones.merged) > 0)
    _, _, d = GEOD.inv(
        g.lonlat[g.src[pick], 0],
        g.lonlat[g.src[pick], 1],
        g.lonlat[g.dst[pick], 0],
        g.lonlat[g.dst[pick], 1],
    )
    assert np.allclose(g.length_m[pick], d)


def test_paper_scenario() -> None:
    m = load_example("paper_scenario.json")
    g = build_graph(m)
    assert 200 < g.n_nodes < 1000
    assert g.candidate_edges == g.n_nodes * (g.n_nodes - 1) // 2
    assert 0 < g.n_edges < g.candidate_edges
    assert (g.kinds == NodeKind.NOGO_VERTEX).sum() > 20
    assert (g.kinds == NodeKind.AOI).sum() >= 18
    _check_graph(g)


def test_antimeridian_mission() -> None:
    start, end = (179.5, -16.0), (-179.5, -17.2)
    zone = polygon_zone(
        "dateline", [(179.9, -16.9), (-179.8, -16.9), (-179.8, -16.3), (179.9, -16.3)]
    )
    g = build_graph(mission(start, end, zones=(zone,), turn_radius_m=8000.0))
    assert g.n_nodes > 20 and g.n_edges > 0
    assert np.all(np.abs(g.lonlat[:, 0]) <= 180.0)
    assert np.all(np.isfinite(g.xy))
    # nodes on both sides of the antimeridian, all close to it
    assert (g.lonlat[:, 0] > 0).any() and (g.lonlat[:, 0] < 0).any()
    _, _, d = GEOD.inv(*start, *end)
    assert g.length_m.max() < 1.4 * d
    _check_graph(g)


def test_high_latitude_500km_legs() -> None:
    start, end = (5.0, 65.0), (15.5, 65.0)
    _, _, d = GEOD.inv(*start, *end)
    assert d > 490_000
    zones = (
        circle_zone("c", 10.2, 65.2, 30000.0),
        polygon_zone("p", [(8.0, 64.6), (8.6, 64.6), (8.6, 65.3), (8.0, 65.3)]),
    )
    g = build_graph(mission(start, end, zones=zones, turn_radius_m=20000.0))
    assert g.length_m.max() > 450_000
    assert not np.any((g.src == 0) & (g.dst == g.n_nodes - 1))  # straight leg blocked by the circle
    _check_graph(g)


def test_deadline_is_honoured() -> None:
    m = mission((10.0, 45.0), (11.2, 45.9), zones=(circle_zone("c", 10.5, 45.4, 9000.0),))
    with pytest.raises(ComputeBudgetExceededError) as err:
        build_graph(m, deadline=Deadline(at=0.0, budget_s=0.0))
    assert err.value.limit == "time_budget_s"
