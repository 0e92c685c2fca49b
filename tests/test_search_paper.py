"""The paper's algorithm: a literal transcription of its pseudo-code, the trap it falls into,
and brute-force sanity where the turn limit never binds."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from _oracles import all_paths, as_problem, k_best, random_dag
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.geodesy import angle_difference_deg
from planner_core.search import SearchResult, k_best_routes, paper_labels, paper_routes


def run(fn: Any, g: dict[str, Any], **kw: Any) -> SearchResult:
    result: SearchResult = fn(as_problem(g), max_turn_deg=g["max_turn_deg"], **kw)
    return result


def literal_paper(g: dict[str, Any]) -> dict[str, Any]:
    """Section VI pseudo-code, edge by edge, in plain Python (0-based edges, -1 = none)."""
    n = g["n_nodes"]
    src = [int(x) for x in g["src"]]
    dst = [int(x) for x in g["dst"]]
    cost = [float(x) for x in g["cost"]]
    dep = [float(x) for x in g["azimuth_departure_deg"]]
    arr = [float(x) for x in g["azimuth_arrival_deg"]]
    alpha = g["max_turn_deg"]
    first, last = 0, n - 1

    def beta(d: float, a: float) -> float:
        return 180.0 - abs(((d - a + 180.0) % 360.0) - 180.0)

    e = len(src)
    # forward
    r, p = [math.inf] * n, [-1] * n
    cr, cp = [math.inf] * e, [-1] * e
    r[first] = 0.0
    for _ in range(n):
        treated = False
        for j in range(e):
            if src[j] == first:
                if cost[j] < r[dst[j]]:
                    r[dst[j]], p[dst[j]], cr[j] = cost[j], j, cost[j]
                    treated = True
            elif p[src[j]] != -1:  # noqa: SIM102 - mirrors the pseudo-code
                if beta(dep[j], arr[p[src[j]]]) > 180.0 - alpha:
                    c = r[src[j]] + cost[j]
                    if c < r[dst[j]]:
                        r[dst[j]], p[dst[j]] = c, j
                        cr[j], cp[j] = c, p[src[j]]
                        treated = True
                    elif c < cr[j]:
                        cr[j], cp[j] = c, p[src[j]]
                        treated = True
        if not treated:
            break
    # reverse: b/e and I/F swapped
    rr, rp = [math.inf] * n, [-1] * n
    rcr, rcp = [math.inf] * e, [-1] * e
    rr[last] = 0.0
    for _ in range(n):
        treated = False
        for j in range(e):
            if dst[j] == last:
                if cost[j] < rr[src[j]]:
                    rr[src[j]], rp[src[j]], rcr[j] = cost[j], j, cost[j]
                    treated = True
            elif rp[dst[j]] != -1:  # noqa: SIM102 - mirrors the pseudo-code
                if beta(dep[rp[dst[j]]], arr[j]) > 180.0 - alpha:
                    c = rr[dst[j]] + cost[j]
                    if c < rr[src[j]]:
                        rr[src[j]], rp[src[j]] = c, j
                        rcr[j], rcp[j] = c, rp[dst[j]]
                        treated = True
                    elif c < rcr[j]:
                        rcr[j], rcp[j] = c, rp[dst[j]]
                        treated = True
        if not treated:
            break
    return {"r": r, "p": p, "cr": cr, "cp": cp, "rr": rr, "rp": rp, "rcr": rcr, "rcp": rcp}


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 12),
    alpha=st.sampled_from([20.0, 45.0, 60.0, 90.0, 150.0, 180.0]),
    planar=st.booleans(),
)
def test_vectorized_labels_equal_literal_pseudo_code(
    seed: int, n: int, alpha: float, planar: bool
) -> None:
    rng = np.random.default_rng(seed)
    g = random_dag(rng, n_nodes=n, density=0.7, planar=planar, inf_fraction=0.1)
    g["max_turn_deg"] = alpha
    want = literal_paper(g)
    got = paper_labels(as_problem(g), max_turn_deg=alpha)
    np.testing.assert_array_equal(got.node_cost, want["r"])
    np.testing.assert_array_equal(got.node_pred, want["p"])
    np.testing.assert_array_equal(got.edge_cost, want["cr"])
    np.testing.assert_array_equal(got.edge_pred, want["cp"])
    np.testing.assert_array_equal(got.rev_node_cost, want["rr"])
    np.testing.assert_array_equal(got.rev_node_next, want["rp"])
    np.testing.assert_array_equal(got.rev_edge_cost, want["rcr"])
    np.testing.assert_array_equal(got.rev_edge_next, want["rcp"])


def trap_graph() -> dict[str, Any]:
    """I=0, A=1, X=2, B=3, C=4, Y=5, F=6; the optimum I-A-B-C-F heads north throughout.

    X -> B (arriving east-bound) is the cheapest way into B but cannot turn north to C;
    B -> Y (leaving west-bound) is the cheapest way from B to F but A -> B cannot turn into it.
    So B's forward label points at X -> B and its reverse label at B -> Y: no edge label of
    the optimum survives on both sides, and the paper falls back to the direct leg I -> F.
    """
    edges = [  # (src, dst, cost, azimuth)
        (0, 1, 1.0, 0.0),  # I -> A
        (0, 2, 0.0, 90.0),  # I -> X
        (0, 6, 10.0, 0.0),  # I -> F, expensive
        (1, 3, 1.0, 0.0),  # A -> B
        (2, 3, 0.0, 90.0),  # X -> B
        (3, 4, 1.0, 0.0),  # B -> C
        (3, 5, 0.0, 270.0),  # B -> Y
        (4, 6, 1.0, 0.0),  # C -> F
        (5, 6, 0.0, 270.0),  # Y -> F
    ]
    a = np.array(edges)
    return {
        "n_nodes": 7,
        "src": a[:, 0].astype(np.int64),
        "dst": a[:, 1].astype(np.int64),
        "cost": a[:, 2],
        "length_m": np.ones(len(edges)),
        "azimuth_departure_deg": a[:, 3],
        "azimuth_arrival_deg": a[:, 3].copy(),
        "max_turn_deg": 60.0,
    }


def test_paper_labels_miss_the_optimum_exact_finds_it() -> None:
    g = trap_graph()
    brute = k_best(g, k=5)
    assert [p.edges for p in brute] == [(0, 3, 5, 7), (2,)]
    exact = run(k_best_routes, g, k=5)
    assert [r.edges.tolist() for r in exact.routes] == [[0, 3, 5, 7], [2]]
    assert exact.routes[0].cost == 4.0 and exact.exhaustive
    labels = paper_labels(as_problem(g), max_turn_deg=60.0)
    assert labels.node_cost[6] == 10.0  # the forward label of F: the direct leg
    assert labels.node_pred[3] == 4  # B's best arrival is X -> B ...
    assert math.isinf(labels.edge_cost[5])  # ... so B -> C never gets a forward label
    assert labels.rev_node_next[3] == 6  # B's best way out is B -> Y ...
    assert math.isinf(labels.rev_edge_cost[3])  # ... so A -> B never gets a reverse label
    paper = run(paper_routes, g, k=5)
    assert [r.edges.tolist() for r in paper.routes] == [[2]]
    assert paper.routes[0].cost == 10.0
    assert not paper.exhaustive


def test_paper_turn_test_is_strict() -> None:
    g = trap_graph()
    g["azimuth_departure_deg"] = g["azimuth_departure_deg"].copy()
    g["azimuth_departure_deg"][5] = 90.0  # B -> C departs east: X -> B continues straight
    g["azimuth_arrival_deg"] = g["azimuth_arrival_deg"].copy()
    g["azimuth_arrival_deg"][5] = 60.0  # ... and arrives at C 60 deg right of C -> F (0)
    exact = run(k_best_routes, g, k=1)  # turn exactly 60 <= 60 is allowed
    assert exact.routes[0].edges.tolist() == [1, 4, 5, 7]
    paper = run(paper_routes, g, k=1)  # beta = 120 is not > 120
    assert paper.routes[0].edges.tolist() != [1, 4, 5, 7]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 9), k=st.integers(1, 5))
def test_paper_equals_brute_force_when_turns_never_bind(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_dag(rng, n_nodes=n, density=0.8, inf_fraction=0.1)
    g["max_turn_deg"] = 180.0  # random azimuths: no turn is exactly 180
    paths = all_paths(g)
    result = run(paper_routes, g, k=k)
    if not paths:
        assert result.routes == ()
        return
    best = min(p.cost for p in paths)
    assert result.routes[0].cost == pytest.approx(best, abs=1e-9)
    assert result.stats["forward_cost"] == pytest.approx(best, abs=1e-9)
    # each candidate edge's paper cost is the best route through that edge
    lab = paper_labels(as_problem(g), max_turn_deg=180.0)
    with np.errstate(invalid="ignore"):
        vector = lab.edge_cost - g["cost"] + lab.rev_edge_cost
    for j in range(g["src"].size):
        through = [p.cost for p in paths if j in p.edges]
        if through:
            assert vector[j] == pytest.approx(min(through), abs=1e-9)
        else:
            assert not np.isfinite(vector[j])
    # returned routes: distinct real paths, in the order of their costs, one per best edge
    got = [tuple(r.edges.tolist()) for r in result.routes]
    assert len(set(got)) == len(got)
    known = {p.edges: p.cost for p in paths}
    for r in result.routes:
        assert tuple(r.edges.tolist()) in known
        assert r.cost == pytest.approx(known[tuple(r.edges.tolist())], abs=1e-12)
    costs = [r.cost for r in result.routes]
    assert all(b >= a - 1e-9 for a, b in itertools.pairwise(costs))
    best_through = {
        min((p for p in paths if j in p.edges), key=lambda p: p.cost).edges
        for j in range(g["src"].size)
        if any(j in p.edges for p in paths)
    }
    assert set(got) <= best_through
    assert len(got) == min(k, len(best_through))


def test_combined_routes_are_turn_feasible_and_within_length() -> None:
    rng = np.random.default_rng(4)
    for _ in range(30):
        g = random_dag(rng, n_nodes=12, density=0.6, planar=True, inf_fraction=0.05)
        g["max_turn_deg"] = float(rng.uniform(20.0, 120.0))
        lmax = float(rng.uniform(80.0, 300.0))
        result = run(paper_routes, g, k=6, max_length_m=lmax)
        for r in result.routes:
            e = r.edges
            assert g["src"][e[0]] == 0 and g["dst"][e[-1]] == 11
            assert np.all(g["dst"][e[:-1]] == g["src"][e[1:]])
            turns = angle_difference_deg(
                g["azimuth_departure_deg"][e[1:]], g["azimuth_arrival_deg"][e[:-1]]
            )
            assert np.all(turns < g["max_turn_deg"])
            assert r.length_m <= lmax
        exact = run(k_best_routes, g, k=1, max_length_m=lmax)
        if result.routes:  # the paper can never beat the exact optimum
            assert exact.routes and exact.routes[0].cost <= result.routes[0].cost + 1e-9


def test_parallel_edges_are_rejected() -> None:
    g = trap_graph()
    g2 = {**g, "src": np.array([0, 0, *g["src"][1:]]), "dst": np.array([1, 1, *g["dst"][1:]])}
    for key in ("cost", "length_m", "azimuth_departure_deg", "azimuth_arrival_deg"):
        g2[key] = np.concatenate((g[key][:1], g[key]))
    with pytest.raises(ValueError, match="one edge per"):
        run(paper_routes, g2, k=1)
