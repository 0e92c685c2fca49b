"""The scale-aware default ring spacing (options.ring_spacing_m unset) and its report."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from _missions import EXAMPLES, load_example, mission

from planner_core.errors import ComputeBudgetExceededError
from planner_core.graph import build_graph
from planner_core.nodes import (
    FAR_REGULAR_NODES,
    TARGET_REGULAR_NODES,
    NodeKind,
    check_range,
    ring_spacing,
    target_regular_nodes,
)
from planner_core.planner import plan
from service.formats.geojson import document
from service.request import parse_request
from service.schemas.response import PlanResponse


def _drone_doc() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((EXAMPLES / "drone_scenario.json").read_text())
    return doc


def _drone(**options: Any) -> Any:
    doc = _drone_doc()
    doc["options"] = {**doc["options"], **options}
    return parse_request(doc)


def test_paper_scenario_keeps_the_turn_radius_exactly() -> None:
    m = load_example("paper_scenario.json")
    d = check_range(m)
    rs = ring_spacing(m, d)
    assert rs.spacing_m == m.vehicle.turn_radius_m == 5000.0
    assert rs.source == "turn_radius" and rs.derived
    # with margin: the paper needs 407.6 regular nodes at spacing R
    assert d * m.options.points_per_ring / m.vehicle.turn_radius_m < 0.98 * TARGET_REGULAR_NODES
    g = build_graph(m)
    assert g.ring_spacing == rs and rs.rings == 67


def test_paper_figure_settings_keep_the_turn_radius() -> None:
    # fig. 4 adds an approach-line point to every ring: not counted by the rule
    for name in ("paper_scenario.json",):
        doc = json.loads((EXAMPLES / name).read_text())
        for f in doc["mission"]["features"]:
            if f["properties"]["role"] == "end":
                f["properties"]["approach_azimuth_deg"] = 120.0
        m = parse_request(doc)
        assert ring_spacing(m, check_range(m)).spacing_m == 5000.0


def test_drone_scale_spacing_is_derived_from_the_mission_size() -> None:
    m = _drone()
    d = check_range(m)
    rs = ring_spacing(m, d)
    assert rs.source == "derived"
    target = target_regular_nodes(d, m.vehicle.turn_radius_m, 6)
    assert rs.spacing_m == pytest.approx(d * 6 / target)
    assert rs.spacing_m > m.vehicle.turn_radius_m
    # 3 km * 6 / (300 + 120 * 350 m / 3 km) = 3 km * 6 / 314
    assert 55.0 < rs.spacing_m < 60.0
    assert rs.rings * m.options.points_per_ring <= target


def test_the_target_falls_continuously_with_the_mission_length() -> None:
    r, ppr = 5.0, 6
    d0 = TARGET_REGULAR_NODES * r / ppr  # 350 m: where the spacing leaves R
    ds = np.linspace(0.5 * d0, 2000.0 * d0, 4001)
    targets = np.array([target_regular_nodes(float(d), r, ppr) for d in ds])
    assert np.all(targets[ds <= d0] == TARGET_REGULAR_NODES)
    assert np.all(np.diff(targets) <= 0.0) and targets[-1] > FAR_REGULAR_NODES
    assert targets[-1] < FAR_REGULAR_NODES + 0.1
    spacing = np.maximum(r, ds * ppr / targets)
    assert np.all(np.diff(spacing) >= 0.0)  # never finer on a longer mission
    assert np.max(np.abs(np.diff(spacing))) < 2.0 * (ds[1] - ds[0]) * ppr / FAR_REGULAR_NODES


@pytest.mark.parametrize("ppr", [2, 4, 6, 8, 16])
@pytest.mark.parametrize("km", [1.0, 3.0, 5.0, 20.0])
def test_regular_nodes_stay_under_the_target(ppr: int, km: float) -> None:
    import pyproj

    end = pyproj.Geod(ellps="WGS84").fwd(8.5, 47.3, 30.0, km * 1000.0)[:2]
    m = mission((8.5, 47.3), end, turn_radius_m=5.0, drift_mps=0.0, points_per_ring=ppr)
    d = check_range(m)
    rs = ring_spacing(m, d)
    assert rs.spacing_m >= m.vehicle.turn_radius_m
    target = target_regular_nodes(d, m.vehicle.turn_radius_m, ppr)
    assert FAR_REGULAR_NODES <= target <= TARGET_REGULAR_NODES
    assert rs.rings * ppr <= target + 1e-6
    if rs.source == "derived":  # near the target, not far under
        assert rs.rings * ppr > target - 2 * ppr
    else:
        assert rs.spacing_m == m.vehicle.turn_radius_m
    g = build_graph(m)
    assert int(np.count_nonzero(g.kinds == NodeKind.REGULAR)) <= TARGET_REGULAR_NODES
    assert g.ring_spacing is not None and g.ring_spacing.rings == rs.rings


def test_never_below_the_turn_radius() -> None:
    # 3 km with R = 100 m: 3000 * 6 / 420 = 42.9 m < R, so R
    m = replace(_drone(), vehicle=replace(_drone().vehicle, turn_radius_m=100.0))
    rs = ring_spacing(m, check_range(m))
    assert (rs.spacing_m, rs.source) == (100.0, "turn_radius")


def test_an_explicit_spacing_wins() -> None:
    for given in (5.0, 17.0, 1000.0):
        m = _drone(ring_spacing_m=given)
        rs = ring_spacing(m, check_range(m))
        assert (rs.spacing_m, rs.source, rs.derived) == (given, "given", False)
    m = replace(load_example("paper_scenario.json"))
    m = replace(m, options=replace(m.options, ring_spacing_m=7000.0))
    assert ring_spacing(m, check_range(m)).spacing_m == 7000.0


def test_budget_hint_is_right_for_a_derived_spacing() -> None:
    m = _drone(max_nodes=300)
    with pytest.raises(ComputeBudgetExceededError) as err:
        build_graph(m)
    detail = err.value.detail
    assert "derived from the mission's size" in detail
    assert "points_per_ring" not in detail  # fewer points per ring give as many nodes
    hint = float(detail.split("set options.ring_spacing_m to at least ")[1].split(" m")[0])
    fixed = replace(m, options=replace(m.options, ring_spacing_m=hint))
    g = build_graph(fixed)  # following the hint fits
    assert g.generated_nodes <= 300


def test_budget_hint_is_right_for_a_given_spacing() -> None:
    m = _drone(ring_spacing_m=5.0, max_nodes=2000)  # the old default: 3,600 regular nodes
    with pytest.raises(ComputeBudgetExceededError) as err:
        build_graph(m)
    detail = err.value.detail
    assert "raise options.ring_spacing_m to at least" in detail
    assert "or lower options.points_per_ring" in detail
    hint = float(detail.split("at least ")[1].split(" m")[0])
    build_graph(replace(m, options=replace(m.options, ring_spacing_m=hint)))


def test_drone_mission_plans_by_default_as_well_as_a_fine_spacing() -> None:
    m = _drone()
    default = plan(m)
    assert default.graph.ring_spacing is not None
    assert default.graph.ring_spacing.source == "derived"
    assert default.graph.n_nodes < 600  # 3,600 regular candidates at the old default
    fine = plan(_drone(ring_spacing_m=15.0, routes=1))
    assert fine.graph.n_nodes > 2 * default.graph.n_nodes
    best, ref = default.routes[0].length_m, fine.routes[0].length_m
    assert best <= 1.02 * ref, (best, ref)
    assert len(default.routes) == 3


def test_plan_member_reports_the_spacing() -> None:
    result = plan(_drone(routes=1))
    doc = document(result)
    rs = doc["plan"]["ring_spacing"]
    assert rs["source"] == "derived" and rs["rings"] == 52  # 3 km / 57.3 m
    assert rs["spacing_m"] == pytest.approx(result.graph.ring_spacing.spacing_m)  # type: ignore[union-attr]
    PlanResponse.model_validate(doc)
    given = document(plan(_drone(routes=1, ring_spacing_m=100.0)))["plan"]["ring_spacing"]
    assert given == {"spacing_m": 100.0, "source": "given", "rings": 30}


def test_tiny_turn_radius_plans_with_a_derived_spacing() -> None:
    # a 1e-308 m turn radius used to be a 2**62-ring grid; the derived spacing ignores it
    doc = copy.deepcopy(_drone_doc())
    doc["vehicle"]["turn_radius_m"] = 1.1e-308
    doc["options"] = {"routes": 1}
    result = plan(parse_request(doc))
    assert result.graph.ring_spacing is not None
    # R -> 0: the target tends to FAR_REGULAR_NODES (50 rings of 6 points)
    assert math.isclose(result.graph.ring_spacing.spacing_m, check_range(result.mission) / 50)
