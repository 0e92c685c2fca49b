"""End-to-end HTTP latency and throughput of ``POST /v1/plans`` (``python -m bench http``).

Starts ``python -m service`` (uvicorn) on a free loopback port with 1 and then 2 planner
workers, and for each drives the paper scenario (examples/paper_scenario.json) with the load
generator :mod:`bench.loadgen` run as a SEPARATE process at concurrency 1, 4 and 16. Each
cell is bounded by ``BENCH_HTTP_DURATION_S`` seconds (default 10) and ``BENCH_HTTP_MAX``
requests (default 200); requests still in flight at the end of a window are cancelled.
Prints median and p99 latency (s) and throughput (plans/s), then the 2-worker/1-worker
throughput ratios (target >= 1.7 on two cores). Nothing is asserted: machines are shared.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time
from typing import Any

import httpx

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_scenario.json"
WORKER_COUNTS = (1, 2)
CONCURRENCY = (1, 4, 16)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _start_server(workers: int, queue_length: int) -> tuple[subprocess.Popen[bytes], str]:
    port = _free_port()
    env = {
        **os.environ,
        "UAV_PLANNER_WORKERS": str(workers),
        "UAV_PLANNER_QUEUE_LENGTH": str(queue_length),
        "UAV_PLANNER_PLAN_TIME_BUDGET_S": "120",
        "UAV_PLANNER_LOG_LEVEL": "warning",
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "service", "--host", "127.0.0.1", "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return proc, f"http://127.0.0.1:{port}"


def _wait_live(url: str, workers: int, proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError("the service exited during start-up")
        try:
            r = httpx.get(url + "/readyz", timeout=1.0)
            if r.status_code == 200 and r.json().get("workers_live") == workers:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.05)
    raise RuntimeError("the service did not become ready")


def _warm_up(url: str, workers: int) -> None:
    """One plan per worker, concurrently, so first-call costs are not measured."""
    cmd = _loadgen_cmd(url, concurrency=workers, duration_s=120.0, max_requests=workers)
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=180)


def _loadgen_cmd(url: str, *, concurrency: int, duration_s: float, max_requests: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "bench.loadgen",
        "--url",
        url + "/v1/plans",
        "--body",
        str(EXAMPLE),
        "--concurrency",
        str(concurrency),
        "--duration-s",
        str(duration_s),
        "--max-requests",
        str(max_requests),
    ]


def _run_cell(url: str, concurrency: int, duration_s: float, max_requests: int) -> dict[str, Any]:
    cmd = _loadgen_cmd(
        url, concurrency=concurrency, duration_s=duration_s, max_requests=max_requests
    )
    out = subprocess.run(
        cmd, cwd=ROOT, check=True, capture_output=True, timeout=duration_s + 120
    ).stdout
    result: dict[str, Any] = json.loads(out)
    return result


def _fmt(value: float | None) -> str:
    return "   -   " if value is None else f"{value:7.3f}"


def main() -> None:
    """Run the benchmark and print its table (bounded: about 2 minutes on two cores)."""
    if not EXAMPLE.exists():
        print(f"skipped: {EXAMPLE} does not exist")
        return
    duration_s = float(os.environ.get("BENCH_HTTP_DURATION_S", "10"))
    max_requests = int(os.environ.get("BENCH_HTTP_MAX", "200"))
    body = EXAMPLE.read_bytes()
    print(
        f"paper scenario ({len(body)} bytes), window {duration_s:g} s or {max_requests} "
        f"requests per cell, load generator in a separate process, {os.cpu_count()} CPUs; "
        "throughput = plans / time of the last completion"
    )
    print("workers  concurrency  plans  median_s   p99_s  throughput_plans_per_s  other")
    throughput: dict[tuple[int, int], float] = {}
    t_total = time.monotonic()
    for workers in WORKER_COUNTS:
        proc, url = _start_server(workers, queue_length=max(CONCURRENCY))
        try:
            _wait_live(url, workers, proc, 60.0)
            _warm_up(url, workers)
            for concurrency in CONCURRENCY:
                _wait_live(url, workers, proc, 60.0)
                cell = _run_cell(url, concurrency, duration_s, max_requests)
                ok = cell["statuses"].get("200", 0)
                other = {k: v for k, v in cell["statuses"].items() if k != "200"}
                throughput[(workers, concurrency)] = cell["throughput_rps"]
                print(
                    f"{workers:7d}  {concurrency:11d}  {ok:5d}  {_fmt(cell['latency_median_s'])}"
                    f" {_fmt(cell['latency_p99_s'])}  {cell['throughput_rps']:22.3f}  "
                    f"{other or ''}{' cancelled=' + str(cell['cancelled_in_flight'])}",
                    flush=True,
                )
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)
    for concurrency in CONCURRENCY:
        one = throughput.get((1, concurrency), 0.0)
        two = throughput.get((2, concurrency), 0.0)
        ratio = two / one if one else float("nan")
        print(f"throughput ratio 2 workers / 1 worker at concurrency {concurrency}: {ratio:.2f}")
    print("target: >= 1.7 at concurrency >= 2")
    print(f"bench wall time {time.monotonic() - t_total:.1f} s")


if __name__ == "__main__":
    main()
