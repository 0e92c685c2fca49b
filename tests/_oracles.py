"""Independent brute-force oracle for the route searches: enumerate every path of a small DAG.

Imported by the search tests (``tests/test_search*.py``); its own checks are in
``tests/test_search_oracle.py``.

Plain Python (no numpy, no code shared with ``planner_core.search``): depth-first enumeration
of all source -> target paths, the turn rule of docs/architecture.md, sequential float sums,
the documented ranking (quantised cost, edge count, length) and the greedy share rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["QUANTUM", "Path", "all_paths", "as_problem", "k_best", "random_dag", "shared", "turn"]

QUANTUM = 1e-9


def turn(dep: float, arr: float) -> float:
    return abs(((dep - arr + 180.0) % 360.0) - 180.0)


@dataclass(frozen=True)
class Path:
    edges: tuple[int, ...]
    cost: float
    qcost: int
    length: float

    @property
    def rank_key(self) -> tuple[int, int, float]:
        return (self.qcost, len(self.edges), self.length)


def all_paths(g: dict[str, Any], *, turn_limit: float | None = None) -> list[Path]:
    """Every turn-feasible, usable path (no length filter), unsorted."""
    src = [int(x) for x in g["src"]]
    dst = [int(x) for x in g["dst"]]
    cost = [float(x) for x in g["cost"]]
    length = [float(x) for x in g["length_m"]]
    dep = [float(x) for x in g["azimuth_departure_deg"]]
    arr = [float(x) for x in g["azimuth_arrival_deg"]]
    alpha = g["max_turn_deg"] if turn_limit is None else turn_limit
    source = g.get("source", 0)
    target = g.get("target")
    target = g["n_nodes"] - 1 if target is None else target
    out: dict[int, list[int]] = {}
    for j, s in enumerate(src):
        out.setdefault(s, []).append(j)
    found: list[Path] = []

    def rec(path: list[int]) -> None:
        v = dst[path[-1]]
        if v == target:
            c = 0.0
            ln = 0.0
            for j in path:
                c += cost[j]
                ln += length[j]
            q = sum(round(cost[j] / QUANTUM) for j in path)
            found.append(Path(tuple(path), c, q, ln))
            return
        for j in out.get(v, []):
            if math.isinf(cost[j]):
                continue
            if turn(dep[j], arr[path[-1]]) <= alpha:
                path.append(j)
                rec(path)
                path.pop()

    for j in out.get(source, []):
        if not math.isinf(cost[j]):
            rec([j])
    return found


def shared(a: Path, b: Path, length: list[float]) -> float:
    common = set(a.edges) & set(b.edges)
    if not common:
        return 0.0
    if a.length <= 0.0:
        return 1.0
    return sum(length[j] for j in common) / a.length


def k_best(
    g: dict[str, Any], *, k: int, max_length_m: float = math.inf, max_share: float = 1.0
) -> list[Path]:
    """The ranked answer the exact search must give."""
    length = [float(x) for x in g["length_m"]]
    ranked = sorted((p for p in all_paths(g) if p.length <= max_length_m), key=lambda p: p.rank_key)
    chosen: list[Path] = []
    for p in ranked:
        if len(chosen) == k:
            break
        if max_share < 1.0 and any(shared(p, q, length) > max_share for q in chosen):
            continue
        chosen.append(p)
    return chosen


def random_dag(
    rng: np.random.Generator,
    *,
    n_nodes: int,
    density: float = 0.7,
    planar: bool = False,
    inf_fraction: float = 0.1,
    integer_costs: bool = False,
) -> dict[str, Any]:
    """A random DAG in the search's input format (edges sorted by (src, dst))."""
    pairs = [
        (i, j) for i in range(n_nodes) for j in range(i + 1, n_nodes) if rng.random() < density
    ]
    if not pairs:
        pairs = [(0, n_nodes - 1)]
    src = np.array([p[0] for p in pairs], dtype=np.int64)
    dst = np.array([p[1] for p in pairs], dtype=np.int64)
    e = src.size
    if planar:
        xy = rng.uniform(0.0, 100.0, size=(n_nodes, 2))
        xy = xy[np.argsort(np.hypot(xy[:, 0], xy[:, 1]))]
        d = xy[dst] - xy[src]
        length = np.hypot(d[:, 0], d[:, 1])
        dep = np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0
        arr = dep.copy()
    else:
        length = rng.uniform(1.0, 10.0, e)
        dep = rng.uniform(0.0, 360.0, e)
        arr = rng.uniform(0.0, 360.0, e)
    if integer_costs:
        cost = rng.integers(-2, 3, e).astype(np.float64) * 0.5
    else:
        cost = rng.normal(0.0, 1.0, e)
    cost[rng.random(e) < inf_fraction] = np.inf
    return {
        "n_nodes": n_nodes,
        "src": src,
        "dst": dst,
        "cost": cost,
        "length_m": length,
        "azimuth_departure_deg": dep,
        "azimuth_arrival_deg": arr,
        "max_turn_deg": 60.0,
    }


def as_problem(g: dict[str, Any]) -> Any:
    """The search's input (a ``SearchProblem``) for a graph in the oracle's dict format.

    The only place the oracle module touches the planner: the adapter the tests share.
    """
    from planner_core.search import SearchProblem

    return SearchProblem.from_arrays(
        g["n_nodes"],
        g["src"],
        g["dst"],
        g["cost"],
        g["length_m"],
        g["azimuth_departure_deg"],
        g["azimuth_arrival_deg"],
        source=g.get("source", 0),
        target=g.get("target"),
    )
