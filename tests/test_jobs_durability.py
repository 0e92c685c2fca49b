"""Nothing accepted is lost: a real server is SIGKILLed (with its whole process group) while a
job item runs and others are queued; a new server on the same data directory finishes every
job, runs the interrupted item again, completes each item exactly once (counted in the store,
read here with sqlite3) and its results are the plans of their requests (planned here)."""

from __future__ import annotations

import os
import pathlib
import signal
import sqlite3
from typing import Any

import httpx
import pytest
from _server import Server
from _wait import wait_until
from test_jobs import routes, scenario, sweep

from service.planning import plan_rendered

pytestmark = pytest.mark.slow


def _server(tmp: pathlib.Path, data: pathlib.Path, name: str) -> Server:
    return Server(
        tmp / f"{name}.log",
        task="service.planning:plan_rendered",
        data_dir=data,
        job_workers=1,
        job_lease_s=2,
        job_poll_interval_s=0.1,
        workers=1,
    )


def _job(url: str, job_id: str) -> dict[str, Any]:
    doc: dict[str, Any] = httpx.get(f"{url}/v1/plan-jobs/{job_id}", timeout=10).json()
    return doc


def test_sigkill_with_jobs_queued_and_running(tmp_path: pathlib.Path) -> None:
    data = tmp_path / "data"
    drones = sweep(scenario("drone"), 7)
    first = [drones[0], scenario("dense"), *drones[1:4]]
    second = drones[4:]
    srv = _server(tmp_path, data, "first")
    try:
        a = httpx.post(f"{srv.url}/v1/plan-jobs", json={"requests": first}, timeout=30).json()
        b = httpx.post(f"{srv.url}/v1/plan-jobs", json={"requests": second}, timeout=30).json()
        assert wait_until(
            lambda: _job(srv.url, a["id"])["items"][1]["status"] == "running", 120, interval_s=0.02
        ), srv.log_text()[-2000:]
        os.killpg(srv.proc.pid, signal.SIGKILL)
        srv.proc.wait(10)
    finally:
        srv.stop()
    assert _job_rows(data, a["id"])[1][0] == "running", "the dense item was running at the kill"

    srv = _server(tmp_path, data, "second")
    try:
        for job in (a, b):
            assert wait_until(
                lambda job=job: _job(srv.url, job["id"])["status"] == "succeeded",
                180,
                interval_s=0.1,
            ), (_job(srv.url, job["id"]), srv.log_text()[-2000:])
        for job, requests in ((a, first), (b, second)):
            for i, doc in enumerate(requests):
                got = httpx.get(f"{srv.url}/v1/plan-jobs/{job['id']}/results/{i}", timeout=30)
                assert got.status_code == 200
                assert routes(got.content) == routes(plan_rendered(doc).rendered.body)
    finally:
        srv.stop()
    rows_a, rows_b = _job_rows(data, a["id"]), _job_rows(data, b["id"])
    assert all(r == ("succeeded", 1, 1) for r in rows_b), rows_b
    assert rows_a[1] == ("succeeded", 2, 1), "the interrupted item ran again, completed once"
    assert all(r == ("succeeded", 1, 1) for i, r in enumerate(rows_a) if i != 1), rows_a


def _job_rows(data: pathlib.Path, job_id: str) -> list[tuple[str, int, int]]:
    """(status, attempts, completions) of each item, read from the SQLite file."""
    with sqlite3.connect(data / "jobs.sqlite3") as db:
        rows = db.execute(
            "SELECT status, attempts, completions FROM plan_job_items WHERE job_id = ? "
            "ORDER BY idx",
            (job_id,),
        ).fetchall()
    return [tuple(r) for r in rows]
