"""The brute-force oracle's own checks (hand-computed answers on a 4-node graph)."""

from __future__ import annotations

from typing import Any

import numpy as np
from _oracles import all_paths, k_best, turn


def _diamond() -> dict[str, Any]:
    # 0 -> 1 -> 3, 0 -> 2 -> 3, 0 -> 3; heading north, 1 is 90 deg east of the line
    return {
        "n_nodes": 4,
        "src": np.array([0, 0, 0, 1, 2]),
        "dst": np.array([1, 2, 3, 3, 3]),
        "cost": np.array([1.0, 2.0, 4.0, 1.0, 0.5]),
        "length_m": np.array([1.0, 1.0, 3.0, 1.0, 1.0]),
        "azimuth_departure_deg": np.array([90.0, 10.0, 0.0, 350.0, 20.0]),
        "azimuth_arrival_deg": np.array([90.0, 10.0, 0.0, 350.0, 20.0]),
        "max_turn_deg": 60.0,
    }


def test_oracle_enumerates_and_filters_turns() -> None:
    g = _diamond()
    # 0-1-3 turns 100 deg (infeasible at 60), 0-2-3 turns 10 deg, 0-3 has no turn
    assert sorted(p.edges for p in all_paths(g)) == [(1, 4), (2,)]
    assert sorted(p.edges for p in all_paths(g, turn_limit=180.0)) == [(0, 3), (1, 4), (2,)]
    best = k_best(g, k=5)
    assert [p.edges for p in best] == [(1, 4), (2,)]
    assert best[0].cost == 2.5


def test_oracle_turn_wraps() -> None:
    assert turn(359.0, 1.0) == 2.0
    assert turn(1.0, 359.0) == 2.0
    assert turn(180.0, 0.0) == 180.0
