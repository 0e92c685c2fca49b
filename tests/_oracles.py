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

__all__ = [
    "QUANTUM",
    "Path",
    "all_paths",
    "as_problem",
    "flyable",
    "k_best",
    "random_dag",
    "shared",
    "turn",
]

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

    course = g.get("source_course_deg")  # a re-plan in flight: the source is a corner too
    for j in out.get(source, []):
        if not math.isinf(cost[j]) and (course is None or turn(dep[j], course) <= alpha):
            rec([j])
    return found


def shared(a: Path, b: Path, length: list[float]) -> float:
    common = set(a.edges) & set(b.edges)
    if not common:
        return 0.0
    if a.length <= 0.0:
        return 1.0
    return sum(length[j] for j in common) / a.length


def _arc_points(
    xy: tuple[float, float], a_in: float, a_out: float, radius: float, n: int = 2000
) -> list[tuple[float, float]]:
    """The fillet at a plane point ``xy`` (arrival ``a_in``, departure ``a_out``, deg from
    north), densified: the circle of ``radius`` tangent to both legs, walked by angle."""
    ui = (math.sin(math.radians(a_in)), math.cos(math.radians(a_in)))
    uo = (math.sin(math.radians(a_out)), math.cos(math.radians(a_out)))
    theta = math.radians(turn(a_out, a_in))
    t = radius * math.tan(theta / 2.0)
    left = ui[0] * uo[1] - ui[1] * uo[0] > 0.0  # counter-clockwise turn (x east, y north)
    normal = (-ui[1], ui[0]) if left else (ui[1], -ui[0])
    start = (xy[0] - t * ui[0], xy[1] - t * ui[1])
    centre = (start[0] + radius * normal[0], start[1] + radius * normal[1])
    phi0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
    sign = 1.0 if left else -1.0
    return [
        (
            centre[0] + radius * math.cos(phi0 + sign * theta * i / n),
            centre[1] + radius * math.sin(phi0 + sign * theta * i / n),
        )
        for i in range(n + 1)
    ]


def flyable(g: dict[str, Any], path: Path, *, tolerance_m: float = 1e-3) -> bool:
    """Whether a path can be flown with fillets of ``g["turn_radius_m"]``: every leg at
    least as long as the tangents ``R tan(turn / 2)`` of its two ends (none at the source
    and the target), and every fillet farther than ``tolerance_m`` from the plane segments
    ``g["obstacles"]`` (shapely on the densified arcs; node positions ``g["xy"]``).

    With ``g["source_course_deg"]`` (a re-plan in flight) the source is a corner from that
    course: its tangent counts on the first leg, must be at most ``g["source_lead_m"]``
    (default unbounded) and its arc must clear the obstacles too."""
    import shapely

    radius = float(g["turn_radius_m"])
    edges = path.edges
    course = g.get("source_course_deg")
    dep = [float(g["azimuth_departure_deg"][j]) for j in edges]
    arr = [float(g["azimuth_arrival_deg"][j]) for j in edges]
    corners = list(zip(arr[:-1], dep[1:], [int(g["dst"][j]) for j in edges[:-1]], strict=True))
    if course is not None:
        corners.insert(0, (float(course), dep[0], int(g["src"][edges[0]])))
    turns = [turn(d, a) for a, d, _ in corners]
    tangents = [radius * math.tan(math.radians(t) / 2.0) for t in turns]
    ends = [*([] if course is not None else [0.0]), *tangents, 0.0]
    if course is not None and ends[0] > float(g.get("source_lead_m", math.inf)):
        return False
    for i, j in enumerate(edges):
        if ends[i] + ends[i + 1] > float(g["length_m"][j]) * (1.0 + 1e-12):
            return False
    obstacles = g.get("obstacles") or []
    if not obstacles:
        return True
    walls = shapely.MultiLineString([[(x0, y0), (x1, y1)] for x0, y0, x1, y1 in obstacles])
    for a_in, a_out, v in corners:
        if turn(a_out, a_in) <= 0.0:
            continue
        xy = (float(g["xy"][v][0]), float(g["xy"][v][1]))
        arc = shapely.LineString(_arc_points(xy, a_in, a_out, radius))
        if shapely.distance(arc, walls) <= tolerance_m:
            return False
    return True


def k_best(
    g: dict[str, Any], *, k: int, max_length_m: float = math.inf, max_share: float = 1.0
) -> list[Path]:
    """The ranked answer the exact search must give (flyable paths only when ``g`` has a
    ``turn_radius_m``, see :func:`flyable`)."""
    length = [float(x) for x in g["length_m"]]
    paths = all_paths(g)
    if "turn_radius_m" in g:
        paths = [p for p in paths if flyable(g, p)]
    ranked = sorted((p for p in paths if p.length <= max_length_m), key=lambda p: p.rank_key)
    chosen: list[Path] = []
    for p in ranked:
        if len(chosen) == k:
            break
        if max_share < 1.0 and any(shared(p, q, length) > max_share for q in chosen):
            continue
        chosen.append(p)
    return chosen


def random_walls(rng: np.random.Generator, n: int) -> list[tuple[float, float, float, float]]:
    """``n`` random wall segments (x0, y0, x1, y1) in the 100 x 100 square of
    :func:`random_dag`, 4 to 30 long: obstacles for the fillet arcs."""
    walls = []
    for _ in range(n):
        x, y = rng.uniform(0.0, 100.0, 2)
        ang = rng.uniform(0.0, math.pi)
        half = rng.uniform(2.0, 15.0)
        walls.append((x - half * math.cos(ang), y - half * math.sin(ang),
                      x + half * math.cos(ang), y + half * math.sin(ang)))  # fmt: skip
    return walls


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
        **({"xy": xy} if planar else {}),
    }


def as_problem(g: dict[str, Any]) -> Any:
    """The search's input (a ``SearchProblem``) for a graph in the oracle's dict format.

    The only place the oracle module touches the planner: the adapter the tests share.
    """
    from planner_core.search import SearchProblem

    turns = _turns(g) if "turn_radius_m" in g else None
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
        turns=turns,
        source_course_deg=g.get("source_course_deg"),
        source_lead_m=g.get("source_lead_m", math.inf),
    )


def _turns(g: dict[str, Any]) -> Any:
    """The search's fillet input for ``g``: each node's obstacle segments shifted into its
    own frame, its clearance (shapely distance) in every direction."""
    import shapely

    from planner_core.search import FilletTurns
    from planner_core.search.problem import DIR_BINS

    n = int(g["n_nodes"])
    obstacles = np.asarray(g.get("obstacles") or np.zeros((0, 4)), dtype=np.float64).reshape(-1, 4)
    if obstacles.shape[0] == 0:
        return FilletTurns.without_obstacles(n, float(g["turn_radius_m"]))
    xy = np.asarray(g["xy"], dtype=np.float64)
    walls = shapely.MultiLineString([[(a, b), (c, d)] for a, b, c, d in obstacles])
    clearance = np.array([shapely.distance(shapely.Point(*p), walls) for p in xy])
    seg = np.concatenate([obstacles - np.tile(p, 2) for p in xy])
    return FilletTurns(
        turn_radius_m=float(g["turn_radius_m"]),
        clearance_m=clearance,
        dir_clearance_m=np.repeat(clearance[:, None], DIR_BINS, axis=1),
        seg_ptr=np.arange(n + 1, dtype=np.int64) * obstacles.shape[0],
        seg=np.ascontiguousarray(seg),
    )
