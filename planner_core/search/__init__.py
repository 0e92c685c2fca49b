"""Turn-constrained route search over the planning DAG (paper section VI).

The public API: build a :class:`SearchProblem` (:meth:`SearchProblem.from_graph` or
:meth:`SearchProblem.from_arrays`), then

- :func:`ranked_routes`: routes in certified rank order, widening on demand (a generator);
- :func:`k_best_routes`: the exact k best (the first k of that stream);
- :func:`best_constrained_route`: the exact best route under extra additive constraints
  (e.g. how much it may share with routes already chosen);
- :func:`paper_routes` / :func:`paper_labels`: the paper's algorithm as written;
- :func:`rank_key`: the ranking as a sort key, for every sort of routes;
- :func:`warm_up`: compile the kernels at process start.

Modules: :mod:`.problem` (the types), :mod:`.exact` (the exact search), :mod:`.paper`,
:mod:`._kernels` (numba; :mod:`._fillet` and :mod:`._arc` in fillet mode),
:mod:`._reference` (numpy references for tests and benchmarks
only; never imported by the planner).
"""

from __future__ import annotations

from ._constrained import KeyBounds, key_bounds, side_key_bounds
from .exact import (
    DEFAULT_MAX_LABELS,
    LABEL_BUDGET,
    best_constrained_route,
    k_best_routes,
    ranked_routes,
    warm_up,
)
from .paper import PaperLabels, paper_labels, paper_routes
from .problem import (
    COST_QUANTUM,
    FilletTurns,
    RouteCandidate,
    SearchProblem,
    SearchResult,
    rank_key,
)

__all__ = [
    "COST_QUANTUM",
    "DEFAULT_MAX_LABELS",
    "LABEL_BUDGET",
    "FilletTurns",
    "KeyBounds",
    "PaperLabels",
    "RouteCandidate",
    "SearchProblem",
    "SearchResult",
    "best_constrained_route",
    "k_best_routes",
    "key_bounds",
    "paper_labels",
    "paper_routes",
    "rank_key",
    "ranked_routes",
    "side_key_bounds",
    "warm_up",
]
