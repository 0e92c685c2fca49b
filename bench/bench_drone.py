"""Drone-scale plans with default options (issue target: R = 5 m, 3 km, 10 zones under 0.1 s).

``examples/drone_scenario.json``: a 3 km multirotor hop (turn radius 5 m, no drift) through 10
small zones. Prints the median (and min) time of the whole plan (validation excluded) with
default options, whose ring spacing is derived from the mission's size
(:func:`planner_core.nodes.ring_spacing`), beside k = 1, a given 200 m spacing, a 5 km hop
(refused by ``max_nodes`` when the spacing defaulted to R) and one plan at the old default
spacing R = 5 m, with the route lengths so that the routes can be compared. Medians after
one warm-up run; the machine is shared. Run with ``python -m bench drone``.
"""

from __future__ import annotations

import copy
import json
import os
import pathlib
import statistics
import time
from typing import Any

import pyproj

from planner_core import Mission, plan
from planner_core.planner import warm_up
from service.request import parse_request

__all__ = ["main"]

ROOT = pathlib.Path(__file__).resolve().parents[1]
GEOD = pyproj.Geod(ellps="WGS84")


def _doc() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((ROOT / "examples" / "drone_scenario.json").read_text())
    return doc


def _mission(*, hop_m: float | None = None, **options: Any) -> Mission:
    doc = copy.deepcopy(_doc())
    doc["options"] = {**doc["options"], **options}
    if hop_m is not None:  # move the end along the same line
        feats = doc["mission"]["features"]
        start, end = (f["geometry"]["coordinates"] for f in feats[:2])
        az, _, _ = GEOD.inv(*start, *end)
        lon, lat, _ = GEOD.fwd(*start, az, hop_m)
        feats[1]["geometry"]["coordinates"] = [lon, lat]
        doc["vehicle"]["max_range_m"] = 1.5 * hop_m
    return parse_request(doc)


def _row(label: str, mission: Mission, repeats: int) -> None:
    result = plan(mission)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan(mission)
        times.append((time.perf_counter() - t0) * 1000.0)
    g = result.graph
    rs = g.ring_spacing
    spacing = f"{rs.spacing_m:7.1f} m ({rs.source}, {rs.rings} rings)" if rs else "?"
    lengths = ", ".join(f"{r.length_m:.1f}" for r in result.routes)
    print(
        f"{label:<30} spacing {spacing} nodes {g.n_nodes:>5} edges {g.n_edges:>8} | "
        f"plan median {statistics.median(times):8.1f} ms (min {min(times):7.1f}) | "
        f"routes (m) {lengths}",
        flush=True,
    )
    phases = {k: round(v, 1) for k, v in result.timings_ms.items()}
    print(f"{'':<30} phases of one plan (ms): {phases}", flush=True)


def main() -> None:
    """Print the figures (about half a minute, most of it the one plan at spacing R)."""
    warm_up()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    _row("drone 3 km default (k=3)", _mission(), repeats=15)
    _row("drone 3 km default, k=1", _mission(routes=1), repeats=15)
    _row("drone 3 km at 200 m given", _mission(ring_spacing_m=200.0), repeats=15)
    _row("drone 5 km default (k=3)", _mission(hop_m=5000.0), repeats=7)
    _row("drone 3 km at spacing R=5 m", _mission(ring_spacing_m=5.0), repeats=1)


if __name__ == "__main__":
    main()
