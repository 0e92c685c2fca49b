"""Faults and overload against a real ``python -m service`` (uvicorn) on loopback.

Already covered in tests/test_api_uvicorn.py and not repeated here: SIGKILL of a busy and of
an idle worker (503 worker-lost, replaced, next request succeeds), a client disconnecting
mid-plan (its worker is killed and replaced, the slot frees), a stalled body (408), a group
SIGTERM draining one plan. Here: a plan over its memory cap, a body trickled too slowly,
SIGTERM under load (every accepted request answered, none reset), a short overload run
at 10x capacity (every answer 200, or 503 with Retry-After; no resets), and the hostile cases
that reach the pool: a deeply nested body (a clean 4xx, full capacity after), a
large body for a SIGSTOPped worker (the loop keeps answering /healthz), a SIGSTOPped busy
worker (503 worker-lost with Retry-After within seconds, not 422), and no ``pymp-*``
directory left in TMPDIR after a start and stop.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import pathlib
import signal
import socket
import time
from collections import Counter
from collections.abc import Iterator

import httpx
import pytest
from _server import JSON, Server, problem_type
from _wait import until, wait_until

pytestmark = pytest.mark.slow  # fault injection against real uvicorn processes


@pytest.fixture(scope="module")
def capped(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    log = tmp_path_factory.mktemp("faults") / "capped.log"
    probe = Server(log.with_suffix(".probe"), workers=1)
    try:  # the address space a warm worker already has: the cap must sit above it
        vm = httpx.post(probe.url + "/v1/plans", json={"action": "vmsize"}, timeout=20).json()
        vmsize_mb = int(vm["plan"]["vmsize_mb"])
    finally:
        probe.stop()
    srv = Server(
        log,
        workers=2,
        queue_length=2,
        worker_memory_mb=vmsize_mb + 256,
        request_read_timeout_s=1.0,
    )
    srv.vmsize_mb = vmsize_mb  # type: ignore[attr-defined]
    try:
        yield srv
    finally:
        srv.stop()


def test_plan_over_memory_cap_is_422_memory_and_pool_survives(capped: Server) -> None:
    r = httpx.post(capped.url + "/v1/plans", json={"action": "allocate", "megabytes": 64})
    assert r.status_code == 200, r.text  # under the cap
    pid = r.json()["plan"]["worker_pid"]
    r = httpx.post(
        capped.url + "/v1/plans", json={"action": "allocate", "megabytes": 2048}, timeout=20
    )
    assert r.status_code == 422, r.text
    assert problem_type(r) == "compute-budget-exceeded"
    assert r.json()["limit"] == "memory"
    # the MemoryError was raised inside the worker: it freed the block and keeps serving
    # (polled: on a loaded machine its heartbeat may lag the answer; that it was not
    # replaced is the pid check below)
    assert wait_until(
        lambda: httpx.get(capped.url + "/readyz").json()["workers_live"] == 2, timeout_s=20
    )
    pids = set()
    for _ in range(4):
        ok = httpx.post(capped.url + "/v1/plans", json={"echo": "after"}, timeout=20)
        assert ok.status_code == 200
        pids.add(ok.json()["plan"]["worker_pid"])
    assert pid in pids  # not replaced: a capped allocation is an answer, not a crash


def test_trickled_body_is_cut_off_with_408(capped: Server) -> None:
    """Each byte arrives well within any per-read timeout, but the whole body never does."""
    t0 = time.monotonic()
    with socket.create_connection(("127.0.0.1", capped.port), timeout=10) as sock:
        sock.sendall(
            b"POST /v1/plans HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            b"Content-Type: application/json\r\nContent-Length: 200\r\n\r\n"
        )
        sock.settimeout(0.15)
        reply = b""
        for _ in range(100):  # at most 100 bytes, one per 0.1 s: bounded
            try:
                sock.sendall(b" ")
            except OSError:
                break
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                break
            reply += chunk
            if b"\r\n\r\n" in reply:
                break
        sock.settimeout(2.0)
        head, _, rest = reply.partition(b"\r\n\r\n")
        length = next(
            (
                int(h.split(b":")[1])
                for h in head.split(b"\r\n")
                if h.lower().startswith(b"content-length:")
            ),
            0,
        )
        while len(rest) < length:  # the problem body may come in a later segment
            chunk = sock.recv(65536)
            if not chunk:
                break
            rest += chunk
        reply = head + b"\r\n\r\n" + rest
    elapsed = time.monotonic() - t0
    assert b" 408 " in reply.split(b"\r\n", 1)[0], reply[:300]
    assert b"application/problem+json" in reply
    assert b"request-timeout" in reply
    assert elapsed < 5.0  # read timeout 1 s, not the 100 bytes' 10 s


async def _hammer(
    url: str, *, clients: int, duration_s: float, body: dict[str, object]
) -> tuple[Counter[str], list[httpx.Response]]:
    """``clients`` closed loops for ``duration_s``; count answers and transport errors."""
    counts: Counter[str] = Counter()
    busy: list[httpx.Response] = []
    deadline = time.monotonic() + duration_s
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=30) as c:

        async def loop() -> None:
            for _ in range(1000):  # bounded in count as well as in time
                if time.monotonic() >= deadline:
                    return
                try:
                    r = await c.post("/v1/plans", json=body)
                except httpx.HTTPError as exc:
                    counts[type(exc).__name__] += 1
                    continue
                counts[str(r.status_code)] += 1
                if r.status_code == 503:
                    busy.append(r)
                    await asyncio.sleep(0.05)

        await asyncio.gather(*(loop() for _ in range(clients)))
    return counts, busy


def test_short_overload_at_ten_times_capacity_is_well_formed(tmp_path: pathlib.Path) -> None:
    srv = Server(tmp_path / "overload.log", workers=2, queue_length=2, retry_after_s=1)
    try:
        capacity = 4
        counts, busy = asyncio.run(
            _hammer(
                srv.url,
                clients=10 * capacity,
                duration_s=3.0,
                body={"action": "sleep", "seconds": 0.15},
            )
        )
        assert set(counts) <= {"200", "503"}, counts  # no 500, no reset, no timeout
        assert counts["200"] >= 10 and counts["503"] >= 10, counts
        for r in busy:
            assert problem_type(r) == "overloaded"
            assert r.headers["retry-after"] == "1"
        assert httpx.get(srv.url + "/readyz").status_code == 200  # recovered at once
    finally:
        srv.stop()
    assert "Traceback" not in srv.log_path.read_text()


def test_sigterm_under_load_drains_and_resets_nothing(tmp_path: pathlib.Path) -> None:
    srv = Server(tmp_path / "drain.log", workers=2, queue_length=4, plan_time_budget_s=10)

    async def main() -> list[httpx.Response | BaseException]:
        limits = httpx.Limits(max_connections=6, max_keepalive_connections=0)
        async with httpx.AsyncClient(base_url=srv.url, limits=limits, timeout=30) as c:
            reqs = [
                asyncio.ensure_future(
                    c.post("/v1/plans", json={"action": "sleep", "seconds": 0.6, "echo": i})
                )
                for i in range(6)  # 2 running + 4 queued: the whole capacity
            ]

            async def capacity_taken() -> bool:
                ready = (await c.get("/readyz")).json() if not reqs[0].done() else {}
                in_flight = ready.get("queue_depth", 0) + ready.get("workers_busy", 0)
                return bool(in_flight >= 6 or ready.get("status") != "ready")

            await until(capacity_taken, 10, interval_s=0.02)
            os.killpg(srv.proc.pid, signal.SIGTERM)  # the whole group, as a service manager
            return await asyncio.gather(*reqs, return_exceptions=True)

    try:
        answers = asyncio.run(main())
        for i, r in enumerate(answers):
            assert isinstance(r, httpx.Response), f"request {i} got {r!r}"
            assert r.status_code == 200, r.text
            assert r.json()["plan"]["echo"] == i
        assert srv.proc.wait(20) in (0, -signal.SIGTERM)
        with pytest.raises(httpx.ConnectError):  # and new connections are no longer taken
            httpx.get(srv.url + "/healthz", timeout=2)
    finally:
        srv.stop()
    assert "Traceback" not in srv.log_path.read_text()


def _full_capacity(srv: Server, workers: int) -> bool:
    """/readyz reports every worker idle and nothing queued, and a valid plan answers."""

    def idle() -> bool:
        r = httpx.get(srv.url + "/readyz", timeout=5)
        body = r.json()
        return bool(
            r.status_code == 200
            and body["workers_live"] == workers
            and body["workers_busy"] == 0
            and body["queue_depth"] == 0
        )

    if not wait_until(idle, 30, interval_s=0.05):
        return False
    ok = httpx.post(srv.url + "/v1/plans", json={"echo": "after"}, timeout=30)
    return bool(ok.status_code == 200 and ok.json()["plan"]["echo"] == "after")


@pytest.fixture(scope="module")
def single(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """One worker, so a request lands on the worker a test stops; a private TMPDIR."""
    where = tmp_path_factory.mktemp("single")
    tmpdir = where / "tmp"
    tmpdir.mkdir()
    srv = Server(
        where / "single.log",
        env={"TMPDIR": str(tmpdir)},
        workers=1,
        queue_length=2,
        retry_after_s=3,
    )
    srv.tmpdir = tmpdir  # type: ignore[attr-defined]
    try:
        yield srv
    finally:
        srv.stop()


def test_deeply_nested_body_is_a_clean_4xx_and_costs_no_capacity(single: Server) -> None:
    for depth in (499, 700, 960):
        body = b'{"x": ' + b"[" * depth + b"]" * depth + b"}"
        for _ in range(2):  # two of these froze the pool before
            r = httpx.post(single.url + "/v1/plans", content=body, headers=JSON, timeout=10)
            assert r.status_code in (400, 422), (depth, r.status_code, r.text[:300])
            assert r.headers["content-type"].startswith("application/problem+json")
    assert _full_capacity(single, 1)


def test_large_body_for_a_stopped_worker_does_not_block_the_server(single: Server) -> None:
    assert _full_capacity(single, 1)
    pid = httpx.post(single.url + "/v1/plans", json={}, timeout=20).json()["plan"]["worker_pid"]
    pad = [f"{i * 1.000001:.6f}" for i in range(30_000)]  # ~330 kB, a valid body
    os.kill(pid, signal.SIGSTOP)
    try:

        async def main() -> tuple[httpx.Response, float, int]:
            async with httpx.AsyncClient(base_url=single.url, timeout=20) as c:
                t0 = time.monotonic()
                plan = asyncio.ensure_future(c.post("/v1/plans", json={"echo": 1, "pad": pad}))
                worst, answered = 0.0, 0
                for _ in range(400):  # bounded; ends when the plan is answered
                    if plan.done():
                        break
                    t = time.monotonic()
                    h = await c.get("/healthz", timeout=5)
                    assert h.status_code == 200
                    worst = max(worst, time.monotonic() - t)
                    answered += 1
                    await asyncio.sleep(0.05)
                r = await plan
                assert time.monotonic() - t0 < 15
                return r, worst, answered

        r, worst, answered = asyncio.run(main())
    finally:
        for sig in (signal.SIGCONT, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
    # a loop blocked by the write to the stopped worker would not answer at all until the
    # heartbeat (seconds) ends it; a bound well below that, and loose for a busy machine
    assert answered >= 5 and worst < 2.0, (answered, worst)
    assert r.status_code == 503, r.text
    assert problem_type(r) == "worker-lost"
    assert r.headers["retry-after"] == "3"
    assert _full_capacity(single, 1)


def test_sigstopped_busy_worker_is_503_worker_lost_within_seconds(
    single: Server, tmp_path: pathlib.Path
) -> None:
    pid_file = tmp_path / "pid"

    async def main() -> tuple[httpx.Response, float]:
        async with httpx.AsyncClient(base_url=single.url, timeout=30) as c:
            plan = asyncio.ensure_future(
                c.post(
                    "/v1/plans",
                    json={"action": "sleep", "seconds": 25, "pid_file": str(pid_file)},
                )
            )
            assert await until(lambda: pid_file.exists() and pid_file.read_text(), 10)
            os.kill(int(pid_file.read_text()), signal.SIGSTOP)
            t0 = time.monotonic()
            r = await asyncio.wait_for(plan, 20)
            return r, time.monotonic() - t0

    try:
        r, detected = asyncio.run(main())
    finally:
        if pid_file.exists():
            for sig in (signal.SIGCONT, signal.SIGKILL):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(int(pid_file.read_text()), sig)
    assert r.status_code == 503, r.text  # not 422 compute-budget-exceeded
    assert problem_type(r) == "worker-lost"
    assert "stopped responding" in r.json()["detail"]
    assert r.headers["retry-after"] == "3"
    assert detected < 10.0, detected
    assert _full_capacity(single, 1)


def test_start_and_stop_leave_no_pymp_directory(tmp_path: pathlib.Path) -> None:
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    srv = Server(tmp_path / "tmp.log", env={"TMPDIR": str(tmpdir)}, workers=2)
    try:
        assert list(tmpdir.glob("pymp-*"))  # multiprocessing made one (not vacuous)
        assert httpx.post(srv.url + "/v1/plans", json={}, timeout=20).status_code == 200
    finally:
        srv.stop()
    assert not list(tmpdir.glob("pymp-*"))


def test_sigterm_with_a_stopped_worker_and_a_large_body_pending_exits_promptly(
    tmp_path: pathlib.Path,
) -> None:
    """Before, the blocked loop ignored SIGTERM; now the drain ends when the heartbeat has
    answered the stuck request (503), and the server exits cleanly."""
    srv = Server(tmp_path / "term.log", workers=1, queue_length=1)
    try:
        pid = httpx.post(srv.url + "/v1/plans", json={}, timeout=20).json()["plan"]["worker_pid"]
        pad = [f"{i * 1.000001:.6f}" for i in range(30_000)]  # ~330 kB

        async def main() -> tuple[httpx.Response, float]:
            async with httpx.AsyncClient(base_url=srv.url, timeout=30) as c:
                plan = asyncio.ensure_future(c.post("/v1/plans", json={"pad": pad}))

                async def busy() -> bool:
                    return bool((await c.get("/readyz")).json().get("workers_busy") == 1)

                assert await until(busy, 10, interval_s=0.05)
                os.killpg(srv.proc.pid, signal.SIGTERM)
                t0 = time.monotonic()
                r = await asyncio.wait_for(plan, 20)
                return r, t0

        os.kill(pid, signal.SIGSTOP)
        try:
            r, t0 = asyncio.run(main())
            code = srv.proc.wait(20)
            took = time.monotonic() - t0
        finally:
            for sig in (signal.SIGCONT, signal.SIGKILL):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, sig)
        assert r.status_code == 503, r.text
        assert problem_type(r) == "worker-lost"
        assert code in (0, -signal.SIGTERM)
        assert took < 12.0, took
    finally:
        srv.stop()
    assert "Traceback" not in srv.log_path.read_text()
