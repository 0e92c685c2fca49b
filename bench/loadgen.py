"""``python -m bench.loadgen``: a bounded closed-loop HTTP load generator (run as its own process).

``--concurrency`` clients each POST the body, wait for the answer and repeat until
``--duration-s`` has passed or ``--max-requests`` have been sent; requests still in flight
at the deadline are cancelled (the server frees their workers) and not counted. Prints one
JSON object: counts by status, answers that are not well formed (a 200 without a body, an
error that is not problem+json, a 503 without Retry-After), latency median/p90/p99/max (s)
of the completed requests,
and throughput: completed 200s divided by the time of the last completion (``throughput_rps``)
and by the whole window (``window_rps``). Loopback only by design.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
from typing import Any
from urllib.parse import urlsplit

import httpx


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))
    return ordered[index]


def _well_formed(r: httpx.Response) -> bool:
    """200 with a body, or a problem+json 503 with Retry-After, or any other problem+json."""
    ctype = r.headers.get("content-type", "")
    if r.status_code == 200:
        return bool(r.content)
    if not ctype.startswith("application/problem+json"):
        return False
    if r.status_code == 503 and not r.headers.get("retry-after", "").isdigit():
        return False
    try:
        doc = r.json()
    except ValueError:
        return False
    return isinstance(doc, dict) and doc.get("status") == r.status_code and "type" in doc


async def run_load(
    url: str,
    body: bytes,
    *,
    concurrency: int,
    duration_s: float,
    max_requests: int,
    content_type: str = "application/json",
    backoff_s: float = 0.0,
) -> dict[str, Any]:
    """Drive ``url`` and return the figures (see the module docstring)."""
    host = urlsplit(url).hostname
    if host not in ("127.0.0.1", "localhost", "::1"):
        raise ValueError(f"loadgen only targets loopback, not {host!r}")
    latencies: list[float] = []
    finished: list[float] = []  # completion times of the 200s, s after the start
    statuses: dict[str, int] = {}
    malformed: list[str] = []
    sent = 0
    t_start = time.monotonic()
    deadline = t_start + duration_s
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(limits=limits, timeout=httpx.Timeout(600.0)) as client:

        async def one_client() -> None:
            nonlocal sent
            while time.monotonic() < deadline and sent < max_requests:
                sent += 1
                t0 = time.monotonic()
                retry_after = None
                try:
                    r = await client.post(url, content=body, headers={"content-type": content_type})
                    key = str(r.status_code)
                    if not _well_formed(r):
                        malformed.append(f"{r.status_code} {r.headers.get('content-type')}")
                    retry_after = r.headers.get("retry-after")
                except httpx.HTTPError as exc:
                    key = type(exc).__name__
                statuses[key] = statuses.get(key, 0) + 1
                if key == "200":
                    now = time.monotonic()
                    latencies.append(now - t0)
                    finished.append(now - t_start)
                elif key == "503" and backoff_s > 0:
                    # a polite client waits Retry-After (capped, so the pressure stays high)
                    try:
                        wait = min(float(retry_after or 0), backoff_s)
                    except ValueError:
                        wait = backoff_s
                    await asyncio.sleep(wait)

        tasks = [asyncio.ensure_future(one_client()) for _ in range(concurrency)]
        remaining = max(0.0, deadline - time.monotonic())
        _done, pending = await asyncio.wait(tasks, timeout=remaining)
        window_s = time.monotonic() - t_start
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)
    ok = statuses.get("200", 0)
    return {
        "concurrency": concurrency,
        "sent": sent,
        "completed": sum(statuses.values()),
        "cancelled_in_flight": sent - sum(statuses.values()),
        "statuses": statuses,
        "malformed": len(malformed),
        "malformed_examples": malformed[:5],
        "window_s": round(window_s, 3),
        # plans completed by the last completion, per second since the start: not quantised
        # by where the window happens to end when a plan takes seconds
        "throughput_rps": ok / finished[-1] if finished else 0.0,
        "window_rps": ok / window_s if window_s > 0 else 0.0,
        "latency_median_s": statistics.median(latencies) if latencies else None,
        "latency_p90_s": _percentile(latencies, 0.90),
        "latency_p99_s": _percentile(latencies, 0.99),
        "latency_max_s": max(latencies) if latencies else None,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; prints the JSON result on stdout."""
    parser = argparse.ArgumentParser(prog="python -m bench.loadgen", description=__doc__)
    parser.add_argument("--url", required=True, help="e.g. http://127.0.0.1:8000/v1/plans")
    parser.add_argument("--body", required=True, help="file with the request body")
    parser.add_argument("--concurrency", type=int, default=1)
    parser.add_argument("--duration-s", type=float, default=10.0)
    parser.add_argument("--max-requests", type=int, default=500)
    parser.add_argument(
        "--backoff-s", type=float, default=0.0, help="after a 503, wait Retry-After (capped)"
    )
    args = parser.parse_args(argv)
    with open(args.body, "rb") as fh:
        body = fh.read()
    result = asyncio.run(
        run_load(
            args.url,
            body,
            concurrency=max(1, args.concurrency),
            duration_s=min(max(0.1, args.duration_s), 300.0),
            max_requests=max(1, args.max_requests),
            backoff_s=max(0.0, args.backoff_s),
        )
    )
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
