"""Re-plan latency in flight (issue 12: under 0.1 s on the paper-scale mission).

On ``examples/paper_scenario.json`` (3 x 3 deg, 8 zones, 20 AOIs, fillets of 5 km): plans it
from take-off, then flies its best route's track (:mod:`planner_core.track`) to 25, 50 and
75 % of its length and re-plans from there as an airborne start
(``start.properties.airborne``) with the course the track has there
(``start.properties.heading_deg``: the geodesic azimuth of the track segment at that point),
with the scenario's range and with the range left (``max_range_m`` less the track flown:
the range then binds and the range-constrained pass runs), asking for the scenario's 3
routes and for the best one only (``options.routes`` 1). Prints the median plan time of
each (validation excluded, after one warm-up plan), its ratio to the plan from take-off and
to the 0.1 s target, the routes found and the initial turn of the best one. Never asserts a
time (the machine is shared). Run with ``python -m bench replan`` (``BENCH_REPLAN_REPEATS``
sets the repeats, default 7).
"""

from __future__ import annotations

import copy
import functools
import itertools
import json
import os
import pathlib
import statistics
from typing import Any

import numpy as np
import pyproj

from planner_core import PlanResult, plan
from planner_core.planner import warm_up
from service.request import parse_request

from ._timing import times_ms

__all__ = ["main"]

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "paper_scenario.json"
FRACTIONS = (0.25, 0.5, 0.75)
#: routes asked: the scenario's 3 alternatives, and the best route only
KS = (3, 1)
TARGET_MS = 100.0
GEOD = pyproj.Geod(ellps="WGS84")


def along_track(lonlat: np.ndarray, distance_m: float) -> tuple[float, float, float]:
    """The point ``distance_m`` along a polyline of geodesics and the course there (deg)."""
    az, _, seg = GEOD.inv(lonlat[:-1, 0], lonlat[:-1, 1], lonlat[1:, 0], lonlat[1:, 1])
    seg = np.asarray(seg)
    before = np.concatenate(([0.0], np.cumsum(seg)))
    i = int(np.clip(np.searchsorted(before, distance_m, side="right") - 1, 0, seg.size - 1))
    lon, lat, _ = GEOD.fwd(lonlat[i, 0], lonlat[i, 1], az[i], distance_m - before[i])
    course, _, _ = GEOD.inv(lon, lat, lonlat[i + 1, 0], lonlat[i + 1, 1])
    return float(lon), float(lat), float(course) % 360.0


def replan_request(
    doc: dict[str, Any], result: PlanResult, fraction: float, *, range_left: bool
) -> dict[str, Any]:
    """The request of a re-plan from ``fraction`` of the best route's track (with
    ``range_left`` the range less the track flown, else the scenario's range)."""
    track = result.routes[0].track
    assert track is not None
    flown = fraction * track.track_length_m
    lon, lat, course = along_track(np.asarray(track.lonlat), flown)
    out = copy.deepcopy(doc)
    (start,) = [f for f in out["mission"]["features"] if f["properties"]["role"] == "start"]
    start["geometry"]["coordinates"] = [lon, lat]
    start["properties"].update(airborne=True, heading_deg=course)
    if range_left:
        out["vehicle"]["max_range_m"] = float(out["vehicle"]["max_range_m"]) - flown
    return out


def main() -> None:
    """Print the table (about a minute)."""
    repeats = int(os.environ.get("BENCH_REPLAN_REPEATS", "7"))
    warm_up()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    doc = json.loads(SCENARIO.read_text())
    base_mission = parse_request(doc)
    base_times, base = times_ms(lambda: plan(base_mission), repeats)
    base_ms = statistics.median(base_times)
    print(f"paper_scenario from take-off       | plan median {base_ms:7.1f} ms", flush=True)
    for k, fraction, range_left in itertools.product(KS, FRACTIONS, (False, True)):
        request = replan_request(doc, base, fraction, range_left=range_left)
        request["options"] = {**request.get("options", {}), "routes": k}
        props = request["mission"]["features"][0]["properties"]
        mission = parse_request(request)
        times, result = times_ms(functools.partial(plan, mission), repeats)
        ms = statistics.median(times)
        best = result.routes[0]
        rng = "range left" if range_left else "full range"
        print(
            f"k={k} re-plan at {fraction:4.0%} of the track, {rng} (course "
            f"{props['heading_deg']:5.1f} deg) | plan median {ms:7.1f} ms "
            f"(x{ms / base_ms:4.2f} of take-off, x{ms / TARGET_MS:4.2f} of the 0.1 s target) "
            f"| search {result.timings_ms.get('search', 0.0):6.1f} ms | routes "
            f"{len(result.routes)}, initial turn {best.start_turn_deg:5.1f} deg",
            flush=True,
        )


if __name__ == "__main__":
    main()
