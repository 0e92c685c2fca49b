"""Plan time for k = 1, 3, 5 alternatives (issue 11: "alternatives are slow").

On ``examples/paper_scenario.json`` (3 x 3 deg, 8 zones, 20 AOIs, range binding) and
``examples/dense_scenario.json``, prints the median plan time (validation excluded, after one
warm-up plan) for ``options.routes`` k = 1, 3, 5, with the default options (``max_share``
0.6: distinct alternatives) and with ``max_share: 1`` (the exact k-best ranking), the ratio of
each to k = 1 and of distinct to exact, and how many routes and candidates each plan got.
Never asserts a time (the machine is shared). Run with ``python -m bench k``
(``BENCH_K_REPEATS`` sets the repeats, default 5).
"""

from __future__ import annotations

import copy
import functools
import json
import os
import pathlib
import statistics
from typing import Any

from planner_core import Mission, plan
from planner_core.planner import warm_up
from service.request import parse_request

from ._timing import times_ms

__all__ = ["main"]

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = ("paper_scenario.json", "dense_scenario.json")
KS = (1, 3, 5)


def _mission(name: str, **options: Any) -> Mission:
    doc: dict[str, Any] = copy.deepcopy(json.loads((ROOT / "examples" / name).read_text()))
    doc["options"] = {**doc.get("options", {}), **options}
    return parse_request(doc)


def main() -> None:
    """Print the table (a minute or two: 2 scenarios x 3 k x 2 settings x repeats)."""
    repeats = int(os.environ.get("BENCH_K_REPEATS", "5"))
    warm_up()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    for name in SCENARIOS:
        medians: dict[tuple[str, int], float] = {}
        for label, options in (("default", {}), ("max_share 1", {"max_share": 1})):
            for k in KS:
                mission = _mission(name, routes=k, **options)
                times, result = times_ms(functools.partial(plan, mission), repeats)
                ms = statistics.median(times)
                medians[(label, k)] = ms
                s = result.search.stats
                print(
                    f"{name:<22} {label:<12} k={k} | plan median {ms:8.1f} ms "
                    f"(x{ms / medians[(label, 1)]:4.2f} of k=1) | search "
                    f"{result.timings_ms.get('search', 0.0):7.1f} ms | routes "
                    f"{len(result.routes)} of {k}, candidates {s.get('selection_examined', '?')}"
                    f", exhaustive {result.exhaustive}",
                    flush=True,
                )
        ratios = ", ".join(
            f"k={k} x{medians[('default', k)] / medians[('max_share 1', k)]:.2f}" for k in KS
        )
        print(f"{name:<22} default / max_share 1: {ratios}", flush=True)


if __name__ == "__main__":
    main()
