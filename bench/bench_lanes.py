"""Light-plan latency with heavy plans in flight: one lane vs. the job lane
(``python -m bench lanes``).

A light plan is the drone scenario (examples/drone_scenario.json, ~0.25 s), a heavy one the
dense scenario (examples/dense_scenario.json, ~6 s). Three cells, each with 2 synchronous
workers, ``BENCH_LANES_N`` light plans (default 40) posted one after another:

- ``idle``: nothing else runs;
- ``one lane``: no synchronous size limit, two heavy plans kept in flight on POST /v1/plans
  (the light plans wait for a worker);
- ``job lane``: the default ``sync_max_nodes`` (the heavy plan is refused synchronously) and
  two heavy plans kept in flight as plan jobs (2 job workers).

Prints median and p99 latency (s) of the light plans. Nothing is asserted.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable

import httpx

from ._service import ROOT, percentile, service_process

LIGHT = json.loads((ROOT / "examples" / "drone_scenario.json").read_text())
HEAVY = json.loads((ROOT / "examples" / "dense_scenario.json").read_text())


def _light_latencies(url: str, n: int) -> list[float]:
    out = []
    with httpx.Client(timeout=300) as client:
        for _ in range(n):
            t0 = time.perf_counter()
            r = client.post(url + "/v1/plans", json=LIGHT)
            out.append(time.perf_counter() - t0)
            if r.status_code != 200:
                raise RuntimeError(f"light plan answered {r.status_code}: {r.text[:200]}")
    return out


def _heavy_sync(url: str, stop: threading.Event) -> None:
    with httpx.Client(timeout=300) as client:
        while not stop.is_set():
            client.post(url + "/v1/plans", json=HEAVY)


def _with_heavy(
    load: Callable[[threading.Event], None], run: Callable[[], list[float]]
) -> list[float]:
    stop = threading.Event()
    threads = [threading.Thread(target=load, args=(stop,)) for _ in range(2)]
    for t in threads:
        t.start()
    time.sleep(1.0)  # the heavy plans are running
    try:
        return run()
    finally:
        stop.set()
        for t in threads:
            t.join(300)


def _print(label: str, lat: list[float]) -> None:
    print(
        f"{label:10s}  {len(lat):5d}  {percentile(lat, 0.5):8.3f}  {percentile(lat, 0.99):8.3f}"
        f"  {max(lat):8.3f}",
        flush=True,
    )


def main() -> None:
    """Run the three cells (about 2-3 minutes on two cores)."""
    n = int(os.environ.get("BENCH_LANES_N", "40"))
    print(
        f"light = drone scenario, heavy = dense scenario; {n} light plans per cell, 2 sync workers"
    )
    print("cell        plans  median_s     p99_s     max_s")
    with service_process(workers=2, job_workers=0) as url:
        _light_latencies(url, 2)  # warm
        _print("idle", _light_latencies(url, n))
    with service_process(workers=2, job_workers=0, sync_max_nodes=10**9) as url:
        _light_latencies(url, 2)
        lat = _with_heavy(lambda stop: _heavy_sync(url, stop), lambda: _light_latencies(url, n))
        _print("one lane", lat)
    with service_process(workers=2, job_workers=2) as url:
        _light_latencies(url, 2)
        job = httpx.post(url + "/v1/plan-jobs", json={"requests": [HEAVY] * 50}, timeout=60).json()
        time.sleep(1.0)
        lat = _light_latencies(url, n)
        running = httpx.get(f"{url}/v1/plan-jobs/{job['id']}", timeout=10).json()["progress"]
        httpx.delete(f"{url}/v1/plan-jobs/{job['id']}", timeout=30)
        _print("job lane", lat)
        print(f"  heavy job items meanwhile: {running['done']} done, {running['running']} running")
