"""``python -m bench graph``: median build_graph time on the example scenarios (no asserts)."""

from __future__ import annotations

import json
import pathlib
import statistics
import time

from planner_core.graph import build_graph

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def _mission(name: str):  # type: ignore[no-untyped-def]
    from service.request import parse_request

    return parse_request(json.loads((EXAMPLES / name).read_text()))


def run(name: str, repeats: int) -> None:
    m = _mission(name)
    build_graph(m)  # warm-up
    totals = []
    phases: dict[str, list[float]] = {}
    g = None
    for _ in range(repeats):
        t = time.perf_counter()
        g = build_graph(m)
        totals.append((time.perf_counter() - t) * 1e3)
        for k, v in g.timings_ms.items():
            phases.setdefault(k, []).append(v)
    assert g is not None
    ph = ", ".join(f"{k} {statistics.median(v):.1f}" for k, v in phases.items())
    print(
        f"{name}: median {statistics.median(totals):.1f} ms over {repeats} runs "
        f"(min {min(totals):.1f}); nodes {g.n_nodes} (generated {g.generated_nodes}), "
        f"edges {g.n_edges}, candidates {g.candidate_edges}; phases ms: {ph}; removed {g.removed}"
    )


def main() -> None:
    run("paper_scenario.json", 9)
    run("dense_scenario.json", 3)


if __name__ == "__main__":
    main()
