"""Issue 15 against a real uvicorn (tests/_server.py) over raw sockets, bounded in time:
Content-Length with Transfer-Encoding, the header-read timeout, the connection limit and
unparsable requests. After each, /readyz reports full capacity and a valid plan answers."""

from __future__ import annotations

import json
import pathlib
import select
import socket
import time
from collections.abc import Iterator

import httpx
import pytest
from _server import JSON, PREFIX, Server
from _wait import wait_until

from service.schemas.request import MINIMAL_EXAMPLE

pytestmark = pytest.mark.slow

HEADER_TIMEOUT_S = 1.0
MAX_CONNECTIONS = 6


@pytest.fixture(scope="module")
def srv(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    log = tmp_path_factory.mktemp("edge") / "server.log"
    server = Server(
        log,
        workers=1,
        task="service.planning:plan_rendered",
        header_timeout_s=HEADER_TIMEOUT_S,
        max_connections=MAX_CONNECTIONS,
        keep_alive_timeout_s=2,
    )
    try:
        yield server
    finally:
        server.stop()


def connect(srv: Server) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
    sock.settimeout(5)
    return sock


def read_until_closed(sock: socket.socket, limit_s: float = 5.0) -> tuple[bytes, float]:
    """Everything the server sends until it closes (bounded: ``limit_s``, 1 MB)."""
    t0 = time.monotonic()
    data = b""
    while time.monotonic() - t0 < limit_s and len(data) < 1_000_000:
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            break
        if not chunk:
            return data, time.monotonic() - t0
        data += chunk
    raise AssertionError(f"connection not closed within {limit_s} s; got {data[:300]!r}")


def problem_of(answer: bytes) -> tuple[int, dict[str, str], dict[str, object]]:
    head, _, body = answer.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers = {k.lower(): v.strip() for k, _, v in (ln.partition(":") for ln in lines[1:])}
    assert headers["content-type"].startswith("application/problem+json"), answer[:500]
    return status, headers, json.loads(body)


def assert_full_capacity_and_planning(srv: Server) -> None:
    def full() -> bool:
        try:
            r = httpx.get(srv.url + "/readyz", timeout=2)
        except httpx.HTTPError:
            return False
        doc = r.json()
        return r.status_code == 200 and doc["workers_busy"] == 0 and doc["queue_depth"] == 0

    assert wait_until(full, 10, interval_s=0.05)
    r = httpx.post(srv.url + "/v1/plans", json=MINIMAL_EXAMPLE, timeout=30)
    assert r.status_code == 200, r.text[:300]


def test_content_length_with_transfer_encoding_is_refused_and_closed(srv: Server) -> None:
    body = json.dumps(MINIMAL_EXAMPLE).encode()
    chunked = f"{len(body):x}\r\n".encode() + body + b"\r\n0\r\n\r\n"
    sock = connect(srv)
    try:
        sock.sendall(
            b"POST /v1/plans HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b"Content-Length: 4\r\nTransfer-Encoding: chunked\r\n\r\n"
            + chunked
            # a second, smuggled request must never be answered
            + b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"
        )
        answer, _ = read_until_closed(sock)
    finally:
        sock.close()
    status, headers, doc = problem_of(answer)
    assert status == 400 and doc["type"] == PREFIX + "malformed-request"
    assert headers["connection"] == "close"
    assert answer.count(b"HTTP/1.1 ") == 1  # the pipelined request was not served
    assert_full_capacity_and_planning(srv)


def test_a_trickling_request_head_is_cut_at_the_header_timeout(srv: Server) -> None:
    sock = connect(srv)
    t0 = time.monotonic()
    closed_after = None
    try:
        sock.sendall(b"GET /healthz HTTP/1.1\r\n")
        for _ in range(40):  # at most 40 bytes, one per 0.1 s: never a complete head
            try:
                sock.sendall(b"X")
            except OSError:  # the server closed the connection
                break
            time.sleep(0.1)
            sock.settimeout(0.01)
            try:
                if sock.recv(1, socket.MSG_PEEK):
                    break
            except (TimeoutError, BlockingIOError):
                pass
            finally:
                sock.settimeout(5)
        answer, _ = read_until_closed(sock)
        closed_after = time.monotonic() - t0
    finally:
        sock.close()
    status, _headers, doc = problem_of(answer)
    assert status == 408 and doc["type"] == PREFIX + "request-timeout"
    assert HEADER_TIMEOUT_S * 0.9 <= closed_after <= HEADER_TIMEOUT_S + 2.0, closed_after
    assert_full_capacity_and_planning(srv)


def test_an_idle_connection_and_a_slow_second_request_are_cut_too(srv: Server) -> None:
    idle = connect(srv)
    try:
        answer, after = read_until_closed(idle)
    finally:
        idle.close()
    assert problem_of(answer)[0] == 408 and after <= HEADER_TIMEOUT_S + 2.0
    # keep-alive: the first request is served, the head of the second never completes
    sock = connect(srv)
    try:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        first = b""
        while b'{"status":"ok"}' not in first and len(first) < 10_000:
            first += sock.recv(65536)
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost")
        t0 = time.monotonic()
        rest, _ = read_until_closed(sock)
        assert time.monotonic() - t0 <= HEADER_TIMEOUT_S + 2.0
    finally:
        sock.close()
    assert first.startswith(b"HTTP/1.1 200") and problem_of(rest)[0] == 408
    assert_full_capacity_and_planning(srv)


def test_connections_beyond_the_limit_are_refused_at_once(srv: Server) -> None:
    held = [connect(srv) for _ in range(MAX_CONNECTIONS + 1)]
    try:
        # one more than the limit is open: the server refuses (at least) one at once, long
        # before any header timeout; which one depends on connections still closing
        deadline = time.monotonic() + HEADER_TIMEOUT_S / 2
        readable: list[socket.socket] = []
        while not readable and time.monotonic() < deadline:
            readable, _, _ = select.select(held, [], [], 0.05)
        assert readable, "no connection refused"
        for sock in readable:
            answer, _ = read_until_closed(sock, limit_s=HEADER_TIMEOUT_S / 2)
            status, headers, doc = problem_of(answer)
            assert status == 503 and doc["type"] == PREFIX + "overloaded"
            assert headers["retry-after"] == "1"
    finally:
        for sock in held:
            sock.close()
    assert_full_capacity_and_planning(srv)


def test_an_unparsable_request_is_a_problem_not_text(srv: Server) -> None:
    sock = connect(srv)
    try:
        sock.sendall(b"GET /he\x00lthz HTTP/1.1\r\n\r\n")
        answer, _ = read_until_closed(sock)
    finally:
        sock.close()
    status, _headers, doc = problem_of(answer)
    assert status == 400 and doc["type"] == PREFIX + "malformed-request"
    assert_full_capacity_and_planning(srv)


def test_many_trickling_connections_leave_a_small_log(srv: Server) -> None:
    socks = []
    try:
        for _ in range(MAX_CONNECTIONS * 5):  # bounded: 30 connections, most refused
            try:
                s = connect(srv)
                s.sendall(b"GET / HTTP/1.1\r\n")
                socks.append(s)
            except OSError:
                pass
        assert wait_until(
            lambda: httpx.get(srv.url + "/healthz", timeout=2).status_code == 200,
            10,
            interval_s=0.2,
        )
    finally:
        for s in socks:
            s.close()
    assert_full_capacity_and_planning(srv)
    text = srv.log_path.read_text(errors="replace")
    assert "Traceback" not in text
    assert len(text) < 100_000


def test_gzip_body_is_415_over_real_http(srv: Server) -> None:
    r = httpx.post(
        srv.url + "/v1/plans",
        content=json.dumps(MINIMAL_EXAMPLE).encode(),
        headers={**JSON, "content-encoding": "gzip"},
        timeout=10,
    )
    assert r.status_code == 415 and r.json()["errors"][0]["parameter"] == "Content-Encoding"
    assert r.headers["x-content-type-options"] == "nosniff"
    assert_full_capacity_and_planning(srv)


def test_out_of_descriptors_the_log_stays_small_and_the_server_recovers(
    tmp_path: pathlib.Path,
) -> None:
    """The fd limit below max_connections: accept() fails; one line per interval, no flood."""
    server = Server(
        tmp_path / "server.log",
        nofile=96,
        workers=1,
        max_connections=1000,
        header_timeout_s=30,
        error_log_interval_s=60,
        log_level="info",
    )
    socks: list[socket.socket] = []
    try:
        for _ in range(200):  # bounded: more than the server's descriptors
            try:
                socks.append(socket.create_connection(("127.0.0.1", server.port), timeout=2))
            except OSError:
                break
        # the server keeps failing accept() while the backlog is full: give it a few retries
        assert wait_until(lambda: "accept" in server.log_text(), 10, interval_s=0.2)
        for sock in socks:
            sock.close()
        socks.clear()
        assert wait_until(lambda: _healthz_ok(server.url), 20, interval_s=0.2), server.log_text()[
            -2000:
        ]
        text = server.log_text()
        assert text.count("out of system resource") <= 2, text[-3000:]
        assert len(text) < 50_000, len(text)
    finally:
        for sock in socks:
            sock.close()
        server.stop()


def _healthz_ok(url: str) -> bool:
    try:
        return httpx.get(url + "/healthz", timeout=1).status_code == 200
    except httpx.HTTPError:
        return False
