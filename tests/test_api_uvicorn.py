"""The service as clients meet it: a real ``python -m service`` (uvicorn) on loopback.

Covers what only a real server shows: concurrency beyond workers + queue is refused at once,
a worker SIGKILLed mid-plan (and an idle one), a runaway plan over its budget, a chunked
upload over the limit, a client that disconnects, and a graceful shutdown that drains.
"""

from __future__ import annotations

import asyncio
import os
import pathlib
import signal
import socket
import time
from collections.abc import Iterator

import httpx
import pytest
from _server import JSON, Server, problem_type
from _wait import until, wait_until

pytestmark = pytest.mark.slow  # real uvicorn processes


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(
        tmp_path_factory.mktemp("uvicorn") / "server.log",
        workers=2,
        queue_length=4,
        plan_time_budget_s=1.0,
        kill_grace_s=0.3,
        max_body_bytes=4096,
        retry_after_s=2,
        request_read_timeout_s=0.5,
    )
    try:
        yield srv
    finally:
        srv.stop()


def test_plan_over_real_http(server: Server) -> None:
    r = httpx.post(server.url + "/v1/plans", json={"echo": "real"}, timeout=10)
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/geo+json"
    assert r.json()["plan"]["echo"] == "real"
    assert r.headers["x-request-id"]


@pytest.mark.parametrize(
    ("body", "headers", "status", "slug"),
    [
        (b'{"a": 1, "a": 1}', JSON, 400, "malformed-json"),
        (b"\xc3\x28", JSON, 400, "malformed-json"),
        (b"{}", {"content-type": "text/csv"}, 415, "unsupported-media-type"),
        (b"x" * 5000, JSON, 413, "body-too-large"),
        (b'{"action": "invalid"}', JSON, 422, "invalid-request"),
        (b'{"action": "infeasible"}', JSON, 422, "no-feasible-route"),
        (b'{"action": "budget"}', JSON, 422, "compute-budget-exceeded"),
    ],
)
def test_status_codes_over_real_http(
    server: Server, body: bytes, headers: dict[str, str], status: int, slug: str
) -> None:
    r = httpx.post(server.url + "/v1/plans", content=body, headers=headers, timeout=10)
    assert r.status_code == status
    assert problem_type(r) == slug


def test_chunked_upload_over_limit_is_413(server: Server) -> None:
    def chunks() -> Iterator[bytes]:
        yield b'{"pad": "'
        for _ in range(8):
            yield b"x" * 1024
        yield b'"}'

    r = httpx.post(server.url + "/v1/plans", content=chunks(), headers=JSON, timeout=10)
    assert r.request.headers.get("transfer-encoding") == "chunked"
    assert r.status_code == 413
    assert problem_type(r) == "body-too-large"


def test_stalled_body_is_408(server: Server) -> None:
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as sock:
        sock.sendall(
            b"POST /v1/plans HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            b'Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{"echo": '
        )
        reply = b""
        while b"\r\n\r\n" not in reply:
            chunk = sock.recv(65536)
            if not chunk:
                break
            reply += chunk
    status_line = reply.split(b"\r\n", 1)[0]
    assert b" 408 " in status_line, reply[:500]
    assert b"application/problem+json" in reply


def test_runaway_plan_gets_422_compute_budget_and_next_plan_succeeds(server: Server) -> None:
    t0 = time.monotonic()
    r = httpx.post(server.url + "/v1/plans", json={"action": "spin", "seconds": 60}, timeout=20)
    elapsed = time.monotonic() - t0
    assert r.status_code == 422
    assert problem_type(r) == "compute-budget-exceeded"
    assert r.json()["limit"] == "time_budget_s"
    assert elapsed < 5.0  # budget 1 s + grace 0.3 s, not the 60 s the task wanted
    assert httpx.post(server.url + "/v1/plans", json={}, timeout=20).status_code == 200


def test_twenty_concurrent_requests_against_two_workers_and_queue_of_four(
    server: Server,
) -> None:
    async def one(client: httpx.AsyncClient) -> tuple[int, float, httpx.Response]:
        t0 = time.monotonic()
        r = await client.post("/v1/plans", json={"action": "sleep", "seconds": 0.6})
        return r.status_code, time.monotonic() - t0, r

    async def main() -> list[tuple[int, float, httpx.Response]]:
        limits = httpx.Limits(max_connections=20, max_keepalive_connections=0)
        async with httpx.AsyncClient(base_url=server.url, limits=limits, timeout=20) as c:
            return await asyncio.gather(*(one(c) for _ in range(20)))

    results = asyncio.run(main())
    ok = [t for s, t, _ in results if s == 200]
    busy = [(t, r) for s, t, r in results if s == 503]
    assert len(ok) == 6, [s for s, _, _ in results]
    assert len(busy) == 14
    for _, r in busy:
        assert problem_type(r) == "overloaded"
        assert r.headers["retry-after"] == "2"
    # refused at once: every refusal came back before the first 0.6 s plan was done (one
    # queued behind a plan would come back after it), whatever the machine's load
    assert max(t for t, _ in busy) < min(ok)
    assert max(ok) < 10.0


def _metric(url: str, line_prefix: str) -> float:
    text = httpx.get(url + "/metrics", timeout=5).text
    return sum(float(x.rsplit(" ", 1)[1]) for x in text.splitlines() if x.startswith(line_prefix))


def test_sigkill_busy_and_idle_worker(server: Server, tmp_path: pathlib.Path) -> None:
    pid_file = tmp_path / "busy.pid"
    died = 'uav_planner_worker_restarts_total{reason="died"}'
    died_before = _metric(server.url, died)

    async def main() -> None:
        async with httpx.AsyncClient(base_url=server.url, timeout=30) as c:
            busy_req = asyncio.ensure_future(
                c.post(
                    "/v1/plans",
                    json={"action": "sleep", "seconds": 0.9, "pid_file": str(pid_file)},
                )
            )
            assert await until(lambda: pid_file.exists() and pid_file.read_text(), 5)
            busy = int(pid_file.read_text())
            idle_doc = (await c.post("/v1/plans", json={})).json()
            idle = idle_doc["plan"]["worker_pid"]
            assert idle != busy
            os.kill(idle, signal.SIGKILL)
            os.kill(busy, signal.SIGKILL)
            r = await busy_req
            assert r.status_code == 503
            assert problem_type(r) == "worker-lost"
            assert "retry-after" in r.headers
            server.wait_ready()
            await until(  # both replacements up
                lambda: httpx.get(server.url + "/readyz").json().get("workers_live") == 2,
                10,
                interval_s=0.05,
            )
            after = {
                (await c.post("/v1/plans", json={})).json()["plan"]["worker_pid"] for _ in range(4)
            }
            assert not after & {busy, idle}

    asyncio.run(main())
    assert _metric(server.url, died) == died_before + 2


def test_client_disconnect_frees_its_worker(server: Server) -> None:
    cancelled = 'uav_planner_worker_restarts_total{reason="cancelled"}'
    before = _metric(server.url, cancelled)
    with pytest.raises(httpx.ReadTimeout):
        httpx.post(server.url + "/v1/plans", json={"action": "sleep", "seconds": 0.9}, timeout=0.2)
    wait_until(lambda: _metric(server.url, cancelled) >= before + 1, 5, interval_s=0.05)
    assert _metric(server.url, cancelled) == before + 1
    assert httpx.post(server.url + "/v1/plans", json={}, timeout=10).status_code == 200


def test_graceful_shutdown_drains_in_flight_plan_even_when_group_is_signalled(
    tmp_path: pathlib.Path,
) -> None:
    srv = Server(tmp_path / "drain.log", workers=1, queue_length=1, plan_time_budget_s=5)
    try:

        async def main() -> httpx.Response:
            async with httpx.AsyncClient(base_url=srv.url, timeout=20) as c:
                req = asyncio.ensure_future(
                    c.post("/v1/plans", json={"action": "sleep", "seconds": 0.8, "echo": "d"})
                )

                async def planning() -> bool:  # the plan is running in the worker
                    return bool((await c.get("/readyz")).json().get("workers_busy") == 1)

                assert await until(planning, 5)
                # the whole group, as Ctrl-C, `timeout` or systemd do: workers must survive
                os.killpg(srv.proc.pid, signal.SIGTERM)
                return await req

        r = asyncio.run(main())
        assert r.status_code == 200
        assert r.json()["plan"]["echo"] == "d"
        # uvicorn re-raises the signal it handled once it has shut down cleanly
        assert srv.proc.wait(15) in (0, -signal.SIGTERM)
        assert "Traceback" not in srv.log_path.read_text()
    finally:
        srv.stop()


def test_paper_scenario_over_real_http(tmp_path: pathlib.Path) -> None:
    """The real planner behind a real server: the paper-scale example, and a picture of it."""
    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "paper_scenario.json"
    srv = Server(tmp_path / "server.log", workers=1, task="service.planning:plan_rendered")
    try:
        r = httpx.post(
            srv.url + "/v1/plans", content=example.read_bytes(), headers=JSON, timeout=60
        )
        assert r.status_code == 200, r.text[:500]
        assert r.headers["content-type"] == "application/geo+json"
        doc = r.json()
        assert [f["properties"]["rank"] for f in doc["features"]] == [1, 2, 3]
        assert doc["plan"]["node_count"] > 0 and doc["plan"]["timings_ms"]["total"] > 0
        svg = httpx.post(
            srv.url + "/v1/plans?format=svg",
            content=example.read_bytes(),
            headers=JSON,
            timeout=60,
        )
        assert svg.status_code == 200 and svg.content.startswith(b"<?xml")
    finally:
        srv.stop()
