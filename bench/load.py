"""``python -m bench.load`` (``make load``): the service at 10x its capacity, about 60 s.

Starts ``python -m service`` on loopback (real planner, 2 workers, queue 2: capacity 4) and
drives it with ``bench/loadgen.py`` in a separate process: first unloaded (1 client, ~12 s),
then 40 closed-loop clients (10x capacity, ~45 s) that, like polite clients, wait the
Retry-After (1 s) after a 503. The request is the small example mission (about 0.1 s of
planning), so the windows hold hundreds of plans. Meanwhile the resident memory of the
server, the forkserver and the workers is sampled every 0.5 s.

Pass criteria (exit status 1 otherwise): every answer is a 200 or a 503 with Retry-After,
all well formed, none a transport error; the p99 latency of the 200s under load is within 3x
the unloaded p99; and the peak RSS under load stays within 1.5x (+64 MiB) of the RSS after
the unloaded phase. Prints the figures as JSON (docs/load.md records a run).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import httpx

ROOT = pathlib.Path(__file__).resolve().parents[1]
WORKERS, QUEUE = 2, 2
CAPACITY = WORKERS + QUEUE
UNLOADED_S, LOADED_S = 12.0, 45.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _tree_rss_mb(root: int) -> float:
    children: dict[int, list[int]] = {}
    for entry in pathlib.Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    total_kb, todo = 0, [root]
    while todo:
        pid = todo.pop()
        todo.extend(children.get(pid, []))
        try:
            for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total_kb += int(line.split()[1])
        except OSError:
            continue
    return total_kb / 1024


class _Sampler(threading.Thread):
    def __init__(self, pid: int) -> None:
        super().__init__(daemon=True)
        self.pid = pid
        self.samples: list[float] = []
        self.stop_event = threading.Event()

    def run(self) -> None:
        while not self.stop_event.wait(0.5):
            self.samples.append(_tree_rss_mb(self.pid))

    def take(self) -> list[float]:
        out, self.samples = self.samples, []
        return out


def _loadgen(url: str, body: pathlib.Path, concurrency: int, duration_s: float) -> dict[str, Any]:
    cmd = [
        sys.executable,
        "-m",
        "bench.loadgen",
        "--url",
        url,
        "--body",
        str(body),
        "--concurrency",
        str(concurrency),
        "--duration-s",
        str(duration_s),
        "--max-requests",
        "100000",
        "--backoff-s",
        "1.0",
    ]
    out = subprocess.run(
        cmd, cwd=ROOT, capture_output=True, text=True, timeout=duration_s + 60, check=True
    )
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def _wait_ready(base: str, timeout_s: float = 60.0) -> None:
    """Poll ``/readyz`` until the service answers 200 (or raise after ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if httpx.get(base + "/readyz", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise RuntimeError("service did not become ready")


def run() -> dict[str, Any]:
    """Run both phases and return the figures (``ok`` says whether the criteria hold)."""
    from service.schemas.request import MINIMAL_EXAMPLE

    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "UAV_PLANNER_WORKERS": str(WORKERS),
        "UAV_PLANNER_QUEUE_LENGTH": str(QUEUE),
        "UAV_PLANNER_RETRY_AFTER_S": "1",
        "UAV_PLANNER_LOG_LEVEL": "warning",
    }
    with tempfile.TemporaryDirectory() as tmp:
        body = pathlib.Path(tmp) / "body.json"
        body.write_text(json.dumps(MINIMAL_EXAMPLE))
        log = (pathlib.Path(tmp) / "server.log").open("wb")
        proc = subprocess.Popen(
            [sys.executable, "-m", "service", "--host", "127.0.0.1", "--port", str(port)],
            cwd=ROOT,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        sampler = _Sampler(proc.pid)
        try:
            _wait_ready(base)
            for _ in range(3):  # warm both workers
                httpx.post(base + "/v1/plans", json=MINIMAL_EXAMPLE, timeout=30)
            sampler.start()
            unloaded = _loadgen(base + "/v1/plans", body, 1, UNLOADED_S)
            rss_unloaded = sampler.take()
            loaded = _loadgen(base + "/v1/plans", body, 10 * CAPACITY, LOADED_S)
            rss_loaded = sampler.take()
            after = httpx.get(base + "/readyz", timeout=5).status_code
        finally:
            sampler.stop_event.set()
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
            log.close()
    base_rss = rss_unloaded[-1] if rss_unloaded else _tree_rss_mb(os.getpid())
    peak = max(rss_loaded) if rss_loaded else 0.0
    p99_unloaded = unloaded["latency_p99_s"] or 0.0
    p99_loaded = loaded["latency_p99_s"] or float("inf")
    statuses = loaded["statuses"]
    checks = {
        "only_200_and_503": set(statuses) <= {"200", "503"},
        "all_well_formed": loaded["malformed"] == 0 and unloaded["malformed"] == 0,
        "p99_within_3x": p99_loaded <= 3 * p99_unloaded,
        "rss_bounded": peak <= 1.5 * base_rss + 64,
        "ready_after": after == 200,
    }
    return {
        "workers": WORKERS,
        "queue_length": QUEUE,
        "capacity": CAPACITY,
        "clients_loaded": 10 * CAPACITY,
        "unloaded": unloaded,
        "loaded": loaded,
        "p99_unloaded_s": p99_unloaded,
        "p99_loaded_s": p99_loaded,
        "p99_ratio": p99_loaded / p99_unloaded if p99_unloaded else None,
        "rss_mb_after_unloaded": round(base_rss, 1),
        "rss_mb_peak_loaded": round(peak, 1),
        "rss_mb_end_loaded": round(rss_loaded[-1], 1) if rss_loaded else None,
        "checks": checks,
        "ok": all(checks.values()),
    }


def main() -> int:
    """Run the load test, print the figures, exit 1 if a criterion fails."""
    result = run()
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")
    loaded = result["loaded"]
    print(
        f"\nunloaded p99 {result['p99_unloaded_s']:.3f} s; loaded ({result['clients_loaded']} "
        f"clients, capacity {result['capacity']}): {loaded['statuses']}, p99 of 200s "
        f"{result['p99_loaded_s']:.3f} s ({result['p99_ratio']:.2f}x), "
        f"{loaded['throughput_rps']:.1f} plans/s; RSS {result['rss_mb_after_unloaded']} MiB "
        f"-> peak {result['rss_mb_peak_loaded']} MiB; ok={result['ok']}",
        file=sys.stderr,
    )
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
