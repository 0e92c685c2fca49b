"""Search benchmark: exact k-best (compiled kernel) vs the |in| x |out| numpy reference.

Synthetic complete forward DAGs: nodes at random points of a 300 km square, sorted by
distance from the square's south-west corner (node 0 = start, last = end), an edge for every
pair ``i < j``, planar azimuths, and an eq. 4 style cost mixing normalised length, AOI
rewards (10 % of the nodes, value U(0, 1)) and a per-waypoint constant, max turn 60 deg.

Prints the kernels' warm-up time (compile, or load from numba's cache), median wall times
(``time.perf_counter``) and process CPU times after one warm-up run (each run builds its
:class:`~planner_core.search.SearchProblem` from the arrays, as the planner does), the
quadratic/exact ratio (``planner_core.search._reference``) and the load average (the
machine is shared), then a cProfile summary of one exact run. Run with
``python -m bench search`` (about a minute).
"""

from __future__ import annotations

import cProfile
import io
import os
import pstats
import statistics
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner_core.search import SearchProblem, SearchResult, k_best_routes, paper_routes, warm_up
from planner_core.search._reference import k_best_routes_quadratic

__all__ = ["complete_dag", "main"]

SQUARE_M = 300_000.0
MAX_TURN_DEG = 60.0


def complete_dag(n_nodes: int, *, seed: int = 0) -> dict[str, object]:
    """The arrays of a complete forward DAG of ``n_nodes`` (``SearchProblem.from_arrays``).

    Complexity O(N^2) time and memory (N (N - 1) / 2 edges).
    """
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, SQUARE_M, size=(n_nodes, 2))
    xy = xy[np.argsort(np.hypot(xy[:, 0], xy[:, 1]), kind="stable")]
    src, dst = np.triu_indices(n_nodes, 1)
    d = xy[dst] - xy[src]
    length_m: NDArray[np.float64] = np.hypot(d[:, 0], d[:, 1])
    az: NDArray[np.float64] = np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0
    aoi = np.where(rng.random(n_nodes) < 0.1, rng.random(n_nodes), 0.0)
    aoi[[0, -1]] = 0.0
    l_max_m = 2.0 * SQUARE_M
    w_len, w_aoi, w_wp = 1.0, 1.0, 1.0
    cost = (w_len * length_m / l_max_m - w_aoi * aoi[dst] + w_wp / 20.0) / (w_len + w_aoi + w_wp)
    return {
        "n_nodes": n_nodes,
        "src": src.astype(np.int64),
        "dst": dst.astype(np.int64),
        "cost": cost,
        "length_m": length_m,
        "azimuth_departure_deg": az,
        "azimuth_arrival_deg": az.copy(),
    }


Search = Callable[..., SearchResult]


def _run(fn: Search, graph: dict[str, object], **options: object) -> SearchResult:
    """One search on a fresh problem (validation and derived arrays included)."""
    problem = SearchProblem.from_arrays(**graph)  # type: ignore[arg-type]
    return fn(problem, max_turn_deg=MAX_TURN_DEG, **options)


def _median_time(
    fn: Search, graph: dict[str, object], k: int, repeat: int
) -> tuple[float, float, SearchResult]:
    """Median wall time (s), median process CPU time (s) and the last result."""
    wall: list[float] = []
    cpu: list[float] = []
    result: SearchResult | None = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = _run(fn, graph, k=k)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    assert result is not None
    return statistics.median(wall), statistics.median(cpu), result


def _case(n_nodes: int, *, k: int, repeat_exact: int, repeat_quadratic: int) -> None:
    graph = complete_dag(n_nodes)
    n_edges = int(np.asarray(graph["src"]).size)
    _run(k_best_routes, graph, k=k)  # warm-up: first-touch page faults of the label arrays
    t_exact, c_exact, r_exact = _median_time(k_best_routes, graph, k, repeat_exact)
    t_quad, c_quad, r_quad = _median_time(k_best_routes_quadratic, graph, k, repeat_quadratic)
    edges = [r.edges.tolist() for r in r_exact.routes]
    same = edges == [r.edges.tolist() for r in r_quad.routes]
    costs = ", ".join(f"{r.cost:.6f}" for r in r_exact.routes)
    print(
        f"N={n_nodes} E={n_edges} k={k}: exact median {t_exact:.3f} s wall / {c_exact:.3f} s "
        f"cpu (n={repeat_exact}); quadratic median {t_quad:.3f} s wall / {c_quad:.3f} s cpu "
        f"(n={repeat_quadratic}); ratio quadratic/exact {t_quad / t_exact:.1f}x; same routes "
        f"{same}; costs [{costs}]; exhaustive {r_exact.exhaustive}; load average "
        f"{os.getloadavg()[0]:.2f}",
        flush=True,
    )


def _paper(n_nodes: int, *, k: int, repeat: int) -> None:
    graph = complete_dag(n_nodes)
    t_paper, c_paper, r_paper = _median_time(paper_routes, graph, k, repeat)
    r_exact = _run(k_best_routes, graph, k=k)
    print(
        f"paper algorithm N={n_nodes} E={np.asarray(graph['src']).size} k={k}: median "
        f"{t_paper:.3f} s wall / {c_paper:.3f} s cpu (n={repeat}), "
        f"{r_paper.stats['reverse_passes']} reverse passes; best cost paper "
        f"{r_paper.routes[0].cost:.6f} vs exact {r_exact.routes[0].cost:.6f}",
        flush=True,
    )


def _profile(n_nodes: int, *, k: int) -> None:
    graph = complete_dag(n_nodes)
    prof = cProfile.Profile()
    prof.enable()
    _run(k_best_routes, graph, k=k)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
    print(f"profile of one exact run, N={n_nodes} k={k} (top 12 by own time):")
    print("\n".join(line for line in buf.getvalue().splitlines() if line.strip()), flush=True)


def main() -> None:
    """Print the medians and ratios (no assertion: the machines are shared)."""
    print(f"kernel warm-up (compile or cache load): {warm_up():.3f} s", flush=True)
    _case(500, k=3, repeat_exact=5, repeat_quadratic=3)
    _case(2000, k=3, repeat_exact=3, repeat_quadratic=1)
    _paper(450, k=3, repeat=3)  # about 100k edges
    _profile(2000, k=3)


if __name__ == "__main__":
    main()
