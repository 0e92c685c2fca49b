"""The exact search under side constraints against brute force.

:func:`~planner_core.search.best_constrained_route` finds the cheapest turn-feasible route
whose sum of every row of a side-resource matrix is at most 0 (how the alternatives bound
their share of a better route's corridor). The oracle (``tests/_oracles.py``) enumerates
every path of small random DAGs (point and fillet mode, with obstacles), filters it by the
range and by the side sums computed here from the path's edges, and takes the cheapest.
Side values are multiples of 0.25, so sums land exactly on 0 (allowed) as well.
"""

from __future__ import annotations

import numpy as np
import pytest
from _oracles import QUANTUM, as_problem
from test_search_range import _graph

from planner_core.search import best_constrained_route


def _side(seed: int, n_edges: int, rows: int) -> np.ndarray:
    rng = np.random.default_rng(7000 + seed)
    return rng.integers(-4, 5, size=(rows, n_edges)).astype(np.float64) * 0.25


def _qkey(g: dict, edges: np.ndarray) -> int:
    return sum(round(float(g["cost"][j]) / QUANTUM) for j in edges)


@pytest.mark.parametrize("seed", range(120))
def test_the_best_route_under_side_constraints_is_exact(seed: int) -> None:
    g, every = _graph(seed)
    problem = as_problem(g)
    side = _side(seed, problem.n_edges, rows=1 + seed % 3)
    ranged = seed % 4 == 0
    limit = sorted(p.length for p in every)[len(every) // 2] if ranged else np.inf
    feasible = [
        p for p in every if p.length <= limit and np.all(side[:, list(p.edges)].sum(axis=1) <= 0.0)
    ]
    result = best_constrained_route(
        problem, max_turn_deg=g["max_turn_deg"], side=side, max_length_m=limit
    )
    assert result.exhaustive
    if not feasible:
        assert result.routes == ()
        return
    best = min(p.qcost for p in feasible)
    (route,) = result.routes
    assert route.certified and _qkey(g, route.edges) == best
    assert np.all(side[:, route.edges].sum(axis=1) <= 1e-9) and route.length_m <= limit
    # a known feasible route's key as the bound prunes nothing that matters
    worst = max(int(problem.ekey[list(p.edges)].sum()) for p in feasible)  # search keys
    bounded = best_constrained_route(
        problem, max_turn_deg=g["max_turn_deg"], side=side, max_length_m=limit, ub_key=worst
    )
    assert bounded.exhaustive and _qkey(g, bounded.routes[0].edges) == best


def test_a_spent_budget_is_not_a_proof() -> None:
    g, _ = _graph(3)
    problem = as_problem(g)
    side = _side(3, problem.n_edges, rows=2)
    result = best_constrained_route(problem, max_turn_deg=g["max_turn_deg"], side=side, max_work=0)
    assert result.routes == () and result.exhaustive is False
    skipped = best_constrained_route(
        problem, max_turn_deg=g["max_turn_deg"], side=side, max_pairs=0
    )
    assert skipped.routes == () and skipped.exhaustive is False
