"""Node generation and removal against a brute-force recomputation with Geod."""

from __future__ import annotations

import numpy as np
import pytest
from _missions import GEOD, circle_zone, mission

from planner_core.errors import ComputeBudgetExceededError, InfeasibleMissionError
from planner_core.graph import build_graph
from planner_core.mission import AreaOfInterest, ManualWaypoint
from planner_core.nodes import NodeKind

START, END = (10.0, 45.0), (11.2, 45.9)


def _brute_regular(m, spacing: float, p: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    az_fi, _, d_if = GEOD.inv(*m.end, *m.start)
    out = []
    k = 1
    while k * spacing <= d_if:
        for i in range(p):
            lon, lat, _ = GEOD.fwd(*m.end, az_fi + (i + 0.5) * 180.0 / p - 90.0, k * spacing)
            out.append((lon, lat))
        k += 1
    return np.asarray(out)


@pytest.mark.parametrize("factor", [1.05, 1.2, 1.6])
def test_removal_counts_match_brute_force(factor: float) -> None:
    zone = circle_zone("z", 10.6, 45.45, 8000.0)
    m = mission(
        START, END, zones=(zone,), max_range_factor=factor, turn_radius_m=4000.0, points_per_ring=8
    )
    g = build_graph(m)
    regular = _brute_regular(m, 4000.0, 8)
    # brute force: reasons in order, Geod.inv for distances, expanded zone from the graph
    xy = np.column_stack(g.frame.to_xy(regular[:, 0], regular[:, 1]))
    import shapely

    inside = shapely.contains_xy(g.zones.merged, xy[:, 0], xy[:, 1])
    d_i = np.array([GEOD.inv(*m.start, lo, la)[2] for lo, la in regular])
    d_f = np.array([GEOD.inv(lo, la, *m.end)[2] for lo, la in regular])
    take = ~inside & (d_i < m.vehicle.takeoff_clearance)
    ell = ~inside & ~take & (d_i + d_f > m.vehicle.max_range_m)
    kept = ~(inside | take | ell)
    assert g.removed["takeoff_clearance"] == int(take.sum())
    assert g.removed["range_ellipse"] >= int(ell.sum())  # vertex nodes may also fall outside
    reg_nodes = g.lonlat[g.kinds == NodeKind.REGULAR]
    assert reg_nodes.shape[0] == int(kept.sum())
    # the surviving regular nodes are exactly the brute-force survivors
    _, _, d = GEOD.inv(
        np.repeat(reg_nodes[:, 0], kept.sum()),
        np.repeat(reg_nodes[:, 1], kept.sum()),
        np.tile(regular[kept, 0], len(reg_nodes)),
        np.tile(regular[kept, 1], len(reg_nodes)),
    )
    assert np.all(d.reshape(len(reg_nodes), -1).min(axis=1) < 1e-3)
    # survivors satisfy the rules (independent recomputation over all nodes)
    _, _, di = GEOD.inv(
        np.full(g.n_nodes, m.start[0]),
        np.full(g.n_nodes, m.start[1]),
        g.lonlat[:, 0],
        g.lonlat[:, 1],
    )
    _, _, df = GEOD.inv(
        g.lonlat[:, 0], g.lonlat[:, 1], np.full(g.n_nodes, m.end[0]), np.full(g.n_nodes, m.end[1])
    )
    assert np.all(di[1:-1] >= m.vehicle.takeoff_clearance)
    assert np.all(di + df <= m.vehicle.max_range_m + 1e-6)
    assert g.generated_nodes == g.n_nodes + sum(g.removed.values())
    assert set(g.removed) == {"inside_nogo", "takeoff_clearance", "range_ellipse", "duplicate"}


@pytest.mark.parametrize("spacing_m", [0.01, 1.1e-308])
def test_max_nodes_guard_refuses_before_allocating(spacing_m: float) -> None:
    # 0.01 m would be a 10^8-node grid; 1.1e-308 m overflows the ring count to infinity.
    m = mission((10.0, 45.0), (13.5, 46.5), ring_spacing_m=spacing_m)
    with pytest.raises(ComputeBudgetExceededError) as err:
        build_graph(m)
    assert err.value.limit == "max_nodes"
    assert "ring_spacing_m" in err.value.detail and "points_per_ring" in err.value.detail


def test_range_error() -> None:
    m = mission(START, END, max_range_factor=0.9)
    with pytest.raises(InfeasibleMissionError) as err:
        build_graph(m)
    assert err.value.constraint == "range"
    assert err.value.diagnostics["distance_m"] > err.value.diagnostics["max_range_m"]


def test_duplicates_keep_most_specific_and_indices() -> None:
    aois = (
        AreaOfInterest("a0", ("f", 2), 10.5, 45.5, 1000.0, 0.4),
        AreaOfInterest("a1", ("f", 3), 10.7, 45.3, 1000.0, 0.6),
    )
    wps = (
        ManualWaypoint("w0", ("f", 4), 10.5, 45.500001),
        ManualWaypoint("w1", ("f", 5), 10.9, 45.6),
    )
    g = build_graph(mission(START, END, aois=aois, waypoints=wps))
    assert g.removed["duplicate"] >= 1
    assert sorted(g.aoi_index[g.aoi_index >= 0].tolist()) == [0, 1]
    assert g.waypoint_index[g.waypoint_index >= 0].tolist() == [1]
    for k, a in enumerate(aois):
        (row,) = np.nonzero(g.aoi_index == k)[0]
        assert g.kinds[row] == NodeKind.AOI and np.allclose(g.lonlat[row], (a.lon, a.lat))
    assert g.kinds[0] == NodeKind.START and g.kinds[-1] == NodeKind.END


def test_far_aoi_and_waypoint_errors_name_the_feature() -> None:
    from planner_core.errors import MissionValidationError

    near = AreaOfInterest("a-ok", ("mission", "features", 2), 10.5, 45.5, 1000.0)
    far = AreaOfInterest("a-far", ("mission", "features", 3), 60.0, 10.0, 1000.0)
    with pytest.raises(MissionValidationError) as err:
        build_graph(mission(START, END, aois=(near, far)))
    assert err.value.errors[0].field == ("mission", "features", 3)
    assert "a-far" in err.value.errors[0].detail
    wp_far = ManualWaypoint("w-far", ("mission", "features", 5), -100.0, 40.0)
    wp_ok = ManualWaypoint("w-ok", ("mission", "features", 4), 10.6, 45.6)
    with pytest.raises(MissionValidationError) as err:
        build_graph(mission(START, END, waypoints=(wp_ok, wp_far)))
    assert err.value.errors[0].field == ("mission", "features", 5)


def test_unused_aois_and_waypoints_are_named_in_warnings() -> None:
    start, end = (10.0, 45.0), (11.0, 45.0)
    aois = (
        AreaOfInterest("near-start", ("f", 2), 10.01, 45.0, 500.0, 0.5),  # ~0.8 km < 5 km clearance
        AreaOfInterest("far-away", ("f", 3), 10.5, 47.0, 500.0, 0.5),  # far outside the ellipse
        AreaOfInterest("kept", ("f", 4), 10.5, 45.05, 500.0, 0.5),
    )
    wps = (ManualWaypoint("twin", ("f", 5), 10.5, 45.05),)  # same place as the AOI 'kept'
    g = build_graph(mission(start, end, aois=aois, waypoints=wps))
    by_field = {w.field: (w.code, w.detail) for w in g.warnings}
    assert by_field["f", 2][0] == "aoi-removed" and "takeoff_clearance_m" in by_field["f", 2][1]
    assert by_field["f", 3][0] == "aoi-removed" and "range ellipse" in by_field["f", 3][1]
    assert by_field["f", 5][0] == "waypoint-removed" and "merged" in by_field["f", 5][1]
    assert ("f", 4) not in by_field
    assert int(np.count_nonzero(g.aoi_index >= 0)) == 1
