"""Plan time of a loop (return to launch) on the paper-scale map, and of a maze (issue 12).

``examples/paper_scenario.json`` with its end moved onto its start (and no approach azimuth):
take off, collect what the AOIs are worth within ``max_range_m``, land where it took off,
planned out and back (docs/loops.md). Prints the median plan time (validation excluded,
after one warm-up plan) for k = 1 and 3 with the default options, the graph's size, the
route's length and AOIs; then the same for ``examples/maze_scenario.json`` (four corridors
joined at alternate ends: the forward order and out and back have no route, ``"auto"`` falls
back to the free order), k = 1. Never asserts a time. Run with ``python -m bench loop``
(``BENCH_LOOP_REPEATS``, default 3).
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


def loop_mission(k: int) -> Mission:
    """The paper scenario as a loop from its start, ``k`` routes."""
    doc: dict[str, Any] = copy.deepcopy(
        json.loads((ROOT / "examples" / "paper_scenario.json").read_text())
    )
    feats = doc["mission"]["features"]
    start = next(f for f in feats if f["properties"]["role"] == "start")
    end = next(f for f in feats if f["properties"]["role"] == "end")
    end["geometry"]["coordinates"] = list(start["geometry"]["coordinates"])
    for key in ("approach_azimuth_deg", "approach_tolerance_deg"):
        end["properties"].pop(key, None)
    doc["options"] = {**doc.get("options", {}), "routes": k}
    return parse_request(doc)


def maze_mission() -> Mission:
    """``examples/maze_scenario.json``, one route."""
    doc: dict[str, Any] = json.loads((ROOT / "examples" / "maze_scenario.json").read_text())
    doc["options"] = {**doc.get("options", {}), "routes": 1}
    return parse_request(doc)


def main() -> None:
    """Print one line per mission and k."""
    repeats = int(os.environ.get("BENCH_LOOP_REPEATS", "3"))
    warm_up()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    for name, k, mission in (
        ("paper-scale loop", 1, loop_mission(1)),
        ("paper-scale loop", 3, loop_mission(3)),
        ("maze", 1, maze_mission()),
    ):
        times, result = times_ms(functools.partial(plan, mission), repeats)
        g, best = result.graph, result.routes[0]
        print(
            f"{name} k={k}: median {statistics.median(times):.1f} ms "
            f"(min {min(times):.1f}), order {g.order}, {g.n_nodes} nodes, {g.n_edges} edges, "
            f"{len(result.routes)} routes, exhaustive {result.exhaustive}; best "
            f"{best.length_m / 1000:.1f} km, {len(best.aois_visited)} AOIs, cost {best.cost:.4f}",
            flush=True,
        )
