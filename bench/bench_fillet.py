"""Fillet mode beside point mode (issue targets: paper-scale fillet plan within 1.5x of point
mode; the dense ~2,000-node plan under 2 s; the drone-scale mission under 0.1 s).

For each example mission (the paper scenario with the paper's three weight settings, the
dense scenario, the drone hop) plans once per turn model, then times the whole plan
(validation excluded) in both, interleaved so that both see the same machine load; prints
the medians, their ratio and, for the best route of each mode, its leg length, flown-track
length, flight time, clearance of the flown track and the deepest entry of a flown arc into
an expanded zone (0 in fillet mode by construction). Run with ``python -m bench fillet``.
"""

from __future__ import annotations

import copy
import json
import os
import pathlib
import statistics
import time
from typing import Any

from planner_core import Mission, plan
from planner_core.planner import PlanResult, warm_up
from service.request import parse_request

__all__ = ["CASES", "main", "mission"]

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: (label, example file, weights (length, aoi, waypoints, heading) or None, approach azimuth)
CASES: tuple[tuple[str, str, tuple[float, float, float, float] | None, float | None], ...] = (
    ("paper fig3 W=0/1/0/0", "paper_scenario.json", (0.0, 1.0, 0.0, 0.0), None),
    ("paper fig4 W=0/1/0/10", "paper_scenario.json", (0.0, 1.0, 0.0, 10.0), 120.0),
    ("paper fig5 W=1/1/20/0", "paper_scenario.json", (1.0, 1.0, 20.0, 0.0), None),
    ("dense W=1/1/20/0", "dense_scenario.json", (1.0, 1.0, 20.0, 0.0), None),
    ("drone (defaults)", "drone_scenario.json", None, None),
)


def mission(
    name: str,
    weights: tuple[float, float, float, float] | None,
    approach: float | None,
    turn_model: str,
) -> Mission:
    """The example ``name`` with the given weights, approach azimuth and turn model."""
    doc: dict[str, Any] = copy.deepcopy(json.loads((ROOT / "examples" / name).read_text()))
    if weights is not None:
        doc["weights"] = dict(zip(("length", "aoi", "waypoints", "heading"), weights, strict=True))
    if approach is not None:
        for f in doc["mission"]["features"]:
            if f["properties"]["role"] == "end":
                f["properties"]["approach_azimuth_deg"] = approach
    doc.setdefault("options", {})["turn_model"] = turn_model
    return parse_request(doc)


def _best(result: PlanResult) -> str:
    r = result.routes[0]
    track = r.track
    track_m = track.track_length_m if track is not None else r.length_m
    depth = max((e.depth_m for e in r.margin_entries), default=0.0)
    clearance = "-" if r.min_clearance_m is None else f"{r.min_clearance_m:9.1f}"
    return (
        f"cost {r.cost:9.4f} legs {r.length_m / 1000:8.3f} km track {track_m / 1000:8.3f} km "
        f"time {r.flight_time_s:7.0f} s clearance {clearance} m arc entry {depth:6.1f} m"
    )


def _row(label: str, name: str, weights: Any, approach: float | None, repeats: int) -> None:
    modes = {m: mission(name, weights, approach, m) for m in ("point", "fillet")}
    results = {m: plan(x) for m, x in modes.items()}  # warm-up
    times: dict[str, list[float]] = {m: [] for m in modes}
    for _ in range(repeats):
        for m, x in modes.items():
            t0 = time.perf_counter()
            plan(x)
            times[m].append((time.perf_counter() - t0) * 1000.0)
    med = {m: statistics.median(t) for m, t in times.items()}
    g = results["fillet"].graph
    print(
        f"{label:<24} nodes {g.n_nodes:>5} edges {g.n_edges:>8} | point {med['point']:8.1f} ms "
        f"| fillet {med['fillet']:8.1f} ms (min {min(times['fillet']):8.1f}) | ratio "
        f"{med['fillet'] / med['point']:5.2f} | fillet exhaustive "
        f"{results['fillet'].exhaustive!s:<5}",
        flush=True,
    )
    for m, result in results.items():
        print(f"{'':<24} {m:<6} best route: {_best(result)}", flush=True)


def main() -> None:
    """Print the figures (a minute or two)."""
    warm_up()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    for label, name, weights, approach in CASES:
        _row(label, name, weights, approach, repeats=3 if name.startswith("dense") else 7)


if __name__ == "__main__":
    main()
