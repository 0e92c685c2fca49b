"""The free-order search against brute force: every walk of small directed graphs.

Random nodes in a plane, legs in both directions between random pairs (planar lengths and
azimuths), non-negative costs; the oracle enumerates every walk from the first node to the
last within the range (depth first, plain Python: the turn rule, and with fillets the
tangent rule ``t_in + t_out <= L`` of docs/turn-models.md) and ranks them by cost. The
search must return the k cheapest costs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.search.free import free_routes
from planner_core.search.problem import FilletTurns


def _graph(seed: int) -> dict[str, np.ndarray | int | float]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 8))
    xy = rng.uniform(0, 1000, (n, 2))
    xy[0], xy[-1] = (0.0, 500.0), (1000.0, 500.0)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.7]
    src, dst = [], []
    for i, j in pairs:
        src += [i, j]
        dst += [j, i]
    order = np.lexsort((dst, src))
    s, d = np.array(src)[order], np.array(dst)[order]
    vec = xy[d] - xy[s]
    length = np.hypot(vec[:, 0], vec[:, 1])
    az = np.degrees(np.arctan2(vec[:, 0], vec[:, 1])) % 360.0
    cost = length / 1000.0 + rng.uniform(0, 0.3, length.size) * (rng.random(length.size) < 0.5)
    to_go = np.hypot(*(xy - xy[-1]).T)
    return {
        "n": n, "src": s, "dst": d, "length": length, "az": az, "cost": cost, "to_go": to_go,
        "max_len": float(rng.uniform(1.5, 3.0) * 1000), "turn": float(rng.choice([90, 120, 150])),
        "radius": float(rng.choice([0.0, 60.0])),
    }  # fmt: skip


def _walks(g: dict, k: int, course: float | None = None, lead: float = 0.0) -> list[float]:
    n, src, dst = int(g["n"]), g["src"].tolist(), g["dst"].tolist()
    length, az, cost = g["length"].tolist(), g["az"].tolist(), g["cost"].tolist()
    out: dict[int, list[int]] = {}
    for e, u in enumerate(src):
        out.setdefault(u, []).append(e)
    costs: list[float] = []
    r = g["radius"]

    def turn(a: float, b: float) -> float:
        return abs((b - a + 180.0) % 360.0 - 180.0)

    def rec(e: int, c: float, ln: float, t0: float) -> None:
        v = dst[e]
        if v == n - 1:
            costs.append(c)
            return
        for f in out.get(v, []):
            th = turn(az[e], az[f])
            if th > g["turn"] + 1e-9 or ln + length[f] > g["max_len"]:
                continue
            t = r * math.tan(math.radians(th) / 2) if r > 0 else 0.0
            if t0 + t > length[e] * (1 + 1e-12) or t > length[f] * (1 + 1e-12):
                continue
            rec(f, c + cost[f], ln + length[f], t)

    for e in out.get(0, []):
        t0 = 0.0
        if course is not None:  # a re-plan in flight: the first leg turns from the course
            th = turn(course, az[e])
            t0 = r * math.tan(math.radians(th) / 2) if r > 0 else 0.0
            if th > g["turn"] + 1e-9 or t0 > lead or t0 > length[e] * (1 + 1e-12):
                continue
        if length[e] <= g["max_len"]:
            rec(e, cost[e], length[e], t0)
    return sorted(costs)[:k]


@pytest.mark.parametrize("seed", range(40))
def test_free_search_returns_the_k_cheapest_walks(seed: int) -> None:
    g = _graph(seed)
    k = 1 + seed % 4
    turns = None if g["radius"] == 0 else FilletTurns.without_obstacles(int(g["n"]), g["radius"])
    routes, exhaustive = free_routes(
        int(g["n"]), g["src"], g["dst"], g["cost"], g["length"], g["az"], g["az"],
        to_go_m=g["to_go"], max_turn_deg=g["turn"], max_length_m=g["max_len"], k=k, turns=turns,
    )  # fmt: skip
    expected = _walks(g, k)
    assert exhaustive
    assert [r.cost for r in routes] == pytest.approx(expected, abs=1e-9)
    for r in routes:
        assert r.nodes[0] == 0 and r.nodes[-1] == g["n"] - 1
        assert np.array_equal(g["src"][r.edges], r.nodes[:-1])


@pytest.mark.parametrize("seed", range(24))
def test_free_search_with_a_start_course_equals_brute_force(seed: int) -> None:
    g = _graph(100 + seed)
    k = 1 + seed % 3
    course, lead = float(seed * 37 % 360), float(seed % 4) * 40.0
    turns = None if g["radius"] == 0 else FilletTurns.without_obstacles(int(g["n"]), g["radius"])
    routes, exhaustive = free_routes(
        int(g["n"]), g["src"], g["dst"], g["cost"], g["length"], g["az"], g["az"],
        to_go_m=g["to_go"], max_turn_deg=g["turn"], max_length_m=g["max_len"], k=k, turns=turns,
        source_course_deg=course, source_lead_m=lead,
    )  # fmt: skip
    assert exhaustive
    assert [r.cost for r in routes] == pytest.approx(_walks(g, k, course, lead), abs=1e-9)


def test_free_search_refuses_negative_costs() -> None:
    one = np.ones(1)
    with pytest.raises(ValueError, match="cost"):
        free_routes(
            2, np.zeros(1, np.int64), np.ones(1, np.int64), -one, one, one, one,
            to_go_m=np.zeros(2), max_turn_deg=90.0, max_length_m=10.0, k=1,
        )  # fmt: skip


def test_the_label_budget_is_reported() -> None:
    g = _graph(3)
    routes, exhaustive = free_routes(
        int(g["n"]), g["src"], g["dst"], g["cost"], g["length"], g["az"], g["az"],
        to_go_m=g["to_go"], max_turn_deg=180.0, max_length_m=1e9, k=50, max_labels=20,
    )  # fmt: skip
    assert not exhaustive and len(routes) < 50
