"""Eq. 4 term by term, on hand-computable edges."""

from __future__ import annotations

import numpy as np
import pytest

from planner_core.cost import CostModel
from planner_core.geodesy import angle_difference_deg

LENGTHS = np.array([1000.0, 2500.0, 4000.0])
AOI = np.array([0.0, 0.8, 0.0])
INTO = np.array([False, False, True])
ARRIVAL = np.array([90.0, 180.0, 140.0])


def evaluate(model: CostModel):
    return model.evaluate(
        length_m=LENGTHS, aoi_value_at_dst=AOI, into_target=INTO, azimuth_arrival_deg=ARRIVAL
    )


def test_length_term_is_leg_over_max_range() -> None:
    c = evaluate(CostModel(weight_length=2.0, max_range_m=10_000.0))
    np.testing.assert_allclose(c.total, [0.1, 0.25, 0.4])
    np.testing.assert_allclose(c.terms[:, 0], c.total)


def test_aoi_term_is_minus_value_at_far_node() -> None:
    c = evaluate(CostModel(weight_length=0.0, weight_aoi=1.0, max_range_m=10_000.0))
    np.testing.assert_allclose(c.total, [0.0, -0.8, 0.0])


def test_waypoint_term_is_constant_over_max_waypoints() -> None:
    model = CostModel(
        weight_length=0.0, weight_waypoints=3.0, max_waypoints=20, waypoint_constant=2.0
    )
    np.testing.assert_allclose(evaluate(model).total, [0.1, 0.1, 0.1])


def test_heading_term_only_on_edges_into_end() -> None:
    model = CostModel(
        weight_length=0.0,
        weight_heading=1.0,
        approach_azimuth_deg=120.0,
        approach_tolerance_deg=90.0,
    )
    c = evaluate(model)
    # deviation 20 deg of 90: -(1 - 20/90)
    np.testing.assert_allclose(c.total, [0.0, 0.0, -(1 - 20 / 90)])
    assert c.approach_deviation_deg[2] == pytest.approx(20.0)
    assert np.isnan(c.approach_deviation_deg[:2]).all()


def test_edges_outside_approach_tolerance_are_infeasible() -> None:
    model = CostModel(approach_azimuth_deg=120.0, approach_tolerance_deg=15.0, max_range_m=1e4)
    c = evaluate(model)
    assert c.feasible.tolist() == [True, True, False]
    assert np.isinf(c.total[2]) and np.isfinite(c.total[:2]).all()


def test_no_approach_azimuth_means_no_heading_term_and_no_limit() -> None:
    c = evaluate(CostModel(weight_heading=5.0, weight_length=1.0, max_range_m=1e4))
    assert c.feasible.all()
    assert (c.terms[:, 3] == 0).all()


def test_mixed_weights_are_normalized_and_terms_sum_to_total() -> None:
    model = CostModel(
        weight_length=1.0,
        weight_aoi=1.0,
        weight_waypoints=20.0,
        weight_heading=10.0,
        max_range_m=10_000.0,
        max_waypoints=20,
        approach_azimuth_deg=120.0,
    )
    c = evaluate(model)
    s = 32.0
    expected = np.array(
        [
            (1 * 0.1 + 20 * (1 / 20)) / s,
            (1 * 0.25 - 0.8 + 20 * (1 / 20)) / s,
            (1 * 0.4 + 20 * (1 / 20) - 10 * (1 - 20 / 90)) / s,
        ]
    )
    np.testing.assert_allclose(c.total, expected)
    np.testing.assert_allclose(c.terms.sum(axis=1), c.total)


def test_angle_difference_wraps_at_north() -> None:
    np.testing.assert_allclose(
        angle_difference_deg(np.array([350.0, 10.0, 180.0, 0.0]), 10.0), [20.0, 0.0, 170.0, 10.0]
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        {"weight_length": 0.0},
        {"weight_length": -1.0, "weight_aoi": 2.0},
        {"weight_length": float("nan")},
        {"approach_tolerance_deg": 0.0},
        {"max_range_m": 0.0},
    ],
)
def test_invalid_models_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        CostModel(**kwargs)
