"""Throughput of the job API: a batch of paper-scale missions (``python -m bench jobs``).

``BENCH_JOBS_N`` (default 100) copies of examples/paper_scenario.json with different
objective weights (a weight sweep) in one ``POST /v1/plan-jobs``, planned (and rendered in
every format) by 1 and then 2 job workers of a service with 1 synchronous worker and the
SQLite store. Prints the wall time from the POST to the job's completion, items per second
and the 2-worker/1-worker ratio. Nothing is asserted.
"""

from __future__ import annotations

import copy
import json
import os
import time
from typing import Any

import httpx

from ._service import ROOT, service_process

PAPER = json.loads((ROOT / "examples" / "paper_scenario.json").read_text())


def _sweep(n: int) -> list[dict[str, Any]]:
    out = []
    for i in range(n):
        doc = copy.deepcopy(PAPER)
        w = i / max(n - 1, 1)
        doc["weights"] = {"length": 1.0 - w, "aoi": w, "waypoints": 0.0, "heading": 0.0}
        out.append(doc)
    return out


def _run(url: str, requests: list[dict[str, Any]]) -> tuple[float, dict[str, Any]]:
    t0 = time.perf_counter()
    job = httpx.post(url + "/v1/plan-jobs", json={"requests": requests}, timeout=120).json()
    while True:
        doc: dict[str, Any] = httpx.get(f"{url}/v1/plan-jobs/{job['id']}", timeout=30).json()
        if doc["status"] not in ("queued", "running"):
            return time.perf_counter() - t0, doc
        time.sleep(0.1)


def main() -> None:
    """Run the batch at 1 and 2 job workers (about 2 minutes on two cores)."""
    n = int(os.environ.get("BENCH_JOBS_N", "100"))
    print(f"{n} paper-scale missions (weight sweep) in one job; every format rendered per item")
    print("job_workers  items  wall_s  items_per_s  status")
    rate = {}
    for workers in (1, 2):
        with service_process(workers=1, job_workers=workers) as url:
            _run(url, _sweep(workers))  # warm every job worker
            wall, doc = _run(url, _sweep(n))
            rate[workers] = n / wall
            print(f"{workers:11d}  {n:5d}  {wall:6.1f}  {rate[workers]:11.2f}  {doc['status']}")
    print(f"ratio 2/1 job workers: {rate[2] / rate[1]:.2f}")
