"""The supervised worker pool: errors cross the process boundary, runaway and dead workers
are replaced, the queue is bounded, cancelled requests free their slot, workers recycle."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time
from collections.abc import Awaitable, Callable
from typing import Any

import pytest
from _wait import until

from planner_core import ComputeBudgetExceededError, InfeasibleMissionError, MissionValidationError
from service.pool import (
    PoolClosedError,
    PoolFullError,
    TaskBugError,
    WorkerLostError,
    WorkerPool,
)

TASK = "test_pool_tasks:scenario_task"


def run_with_pool(body: Callable[[WorkerPool], Awaitable[Any]], **options: Any) -> Any:
    """Start a pool, run ``body(pool)``, always close the pool."""
    settings: dict[str, Any] = {
        "workers": 1,
        "queue_length": 0,
        "task": TASK,
        "time_budget_s": 2.0,
        "kill_grace_s": 0.3,
        **options,
    }

    async def main() -> Any:
        pool = WorkerPool(**settings)
        await pool.start()
        assert await pool.wait_ready(timeout_s=30)
        try:
            return await body(pool)
        finally:
            await pool.close(drain_timeout_s=1.0)

    return asyncio.run(asyncio.wait_for(main(), 60))


def doc_of(outcome: Any) -> dict[str, Any]:
    result: dict[str, Any] = json.loads(outcome.body)
    return result


def test_planner_errors_cross_the_process_boundary_with_their_fields() -> None:
    async def body(pool: WorkerPool) -> None:
        with pytest.raises(MissionValidationError) as invalid:
            await pool.submit({"action": "invalid"})
        assert [e.field for e in invalid.value.errors] == [
            ("vehicle", "turn_radius_m"),
            ("options", "routes"),
        ]
        with pytest.raises(InfeasibleMissionError) as infeasible:
            await pool.submit({"action": "infeasible"})
        assert infeasible.value.constraint == "range"
        assert infeasible.value.diagnostics["distance_m"] == 312000.0
        with pytest.raises(ComputeBudgetExceededError) as budget:
            await pool.submit({"action": "budget"})
        assert budget.value.limit == "max_nodes"
        with pytest.raises(ComputeBudgetExceededError) as memory:
            await pool.submit({"action": "memory"})
        assert memory.value.limit == "memory"
        with pytest.raises(TaskBugError, match="ZeroDivisionError"):
            await pool.submit({"action": "bug"})
        # none of these cost a worker
        assert sum(pool.restarts.values()) == 0
        ok = await pool.submit({"echo": "after errors"})
        assert doc_of(ok)["plan"]["echo"] == "after errors"
        assert ok.media_type == "application/geo+json"
        assert ok.timings_ms == {"search": 1.5, "total": 2.0}

    run_with_pool(body)


def test_limits_are_built_in_the_worker() -> None:
    async def body(pool: WorkerPool) -> Any:
        return doc_of(await pool.submit({}))["plan"]["limits"]

    limits = {"max_features": 7, "max_vertices": 70, "max_routes": 3, "max_nodes": 123}
    seen = run_with_pool(body, limits=limits)
    # the worker builds service.request.RequestLimits from them
    assert {k: seen[k] for k in limits} == limits


@pytest.mark.slow  # fault injection: a plan that ignores its deadline
def test_runaway_plan_is_killed_after_budget_plus_grace_and_worker_replaced() -> None:
    async def body(pool: WorkerPool) -> tuple[float, int, int]:
        (pid_before,) = pool.worker_pids()
        t0 = time.monotonic()
        with pytest.raises(ComputeBudgetExceededError) as exc:
            await pool.submit({"action": "spin", "seconds": 30})
        elapsed = time.monotonic() - t0
        assert exc.value.limit == "time_budget_s"
        after = doc_of(await pool.submit({}))["plan"]["worker_pid"]
        return elapsed, pid_before, after

    elapsed, before, after = run_with_pool(body, time_budget_s=0.4, kill_grace_s=0.3)
    assert 0.6 <= elapsed < 5.0
    assert after != before


def test_cooperative_deadline_stops_plan_without_killing_worker() -> None:
    async def body(pool: WorkerPool) -> tuple[int, int]:
        (pid,) = pool.worker_pids()
        with pytest.raises(ComputeBudgetExceededError) as exc:
            await pool.submit({"action": "cooperative", "seconds": 30})
        assert exc.value.limit == "time_budget_s"
        assert pool.restarts["timeout"] == 0
        return pid, doc_of(await pool.submit({}))["plan"]["worker_pid"]

    before, after = run_with_pool(body, time_budget_s=0.3, kill_grace_s=5.0)
    assert before == after


@pytest.mark.slow  # fault injection: SIGKILL
def test_sigkilled_busy_worker_fails_its_request_and_is_replaced(tmp_path: Any) -> None:
    pid_file = tmp_path / "pid"

    async def body(pool: WorkerPool) -> None:
        task = asyncio.ensure_future(
            pool.submit({"action": "sleep", "seconds": 20, "pid_file": str(pid_file)})
        )
        assert await until(lambda: pid_file.exists() and pid_file.read_text(), 5)
        busy = int(pid_file.read_text())
        os.kill(busy, signal.SIGKILL)
        with pytest.raises(WorkerLostError):
            await asyncio.wait_for(task, 5)
        assert pool.restarts["died"] == 1
        assert await pool.wait_ready(timeout_s=20)
        pid = doc_of(await pool.submit({}))["plan"]["worker_pid"]
        assert pid != busy

    run_with_pool(body, time_budget_s=30.0)


@pytest.mark.slow  # fault injection: SIGKILL
def test_sigkilled_idle_worker_is_replaced_before_next_request() -> None:
    async def body(pool: WorkerPool) -> None:
        (idle,) = pool.worker_pids("idle")
        os.kill(idle, signal.SIGKILL)
        await until(lambda: pool.restarts["died"], 5)
        assert pool.restarts["died"] == 1
        pid = doc_of(await pool.submit({}))["plan"]["worker_pid"]
        assert pid != idle

    run_with_pool(body)


def test_queue_is_bounded_and_excess_is_refused_at_once() -> None:
    async def body(pool: WorkerPool) -> None:
        running = [
            asyncio.ensure_future(pool.submit({"action": "sleep", "seconds": 0.5}))
            for _ in range(2)
        ]
        await until(lambda: pool.queue_depth == 1, 5)
        assert pool.queue_depth == 1
        assert not pool.ready
        with pytest.raises(PoolFullError):
            await pool.submit({})
        assert not any(r.done() for r in running)  # refused while the plans still run
        results = await asyncio.gather(*running)
        assert len(results) == 2
        assert pool.ready

    run_with_pool(body, workers=1, queue_length=1)


def test_cancelled_running_request_frees_its_worker() -> None:
    async def body(pool: WorkerPool) -> float:
        task = asyncio.ensure_future(pool.submit({"action": "sleep", "seconds": 30}))
        await until(lambda: pool.busy == 1, 5)
        assert pool.busy == 1
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        assert pool.in_flight == 0
        assert pool.restarts["cancelled"] == 1
        t0 = time.monotonic()
        await pool.submit({})
        return time.monotonic() - t0

    assert run_with_pool(body, time_budget_s=60.0) < 20.0


def test_cancelled_queued_request_leaves_the_queue() -> None:
    async def body(pool: WorkerPool) -> None:
        first = asyncio.ensure_future(pool.submit({"action": "sleep", "seconds": 0.3}))
        assert await until(lambda: pool.busy == 1, 5)
        queued = asyncio.ensure_future(pool.submit({}))
        await until(lambda: pool.queue_depth == 1, 5)
        assert pool.queue_depth == 1
        queued.cancel()
        with pytest.raises(asyncio.CancelledError):
            await queued
        assert pool.queue_depth == 0
        await first
        assert sum(pool.restarts.values()) == 0  # the running plan was not disturbed

    run_with_pool(body, workers=1, queue_length=1)


def test_workers_are_recycled_after_max_tasks() -> None:
    async def body(pool: WorkerPool) -> list[int]:
        return [doc_of(await pool.submit({}))["plan"]["worker_pid"] for _ in range(3)]

    pids = run_with_pool(body, max_tasks=2)
    assert pids[0] == pids[1] != pids[2]


def test_close_drains_in_flight_plans_and_refuses_new_ones() -> None:
    async def main() -> None:
        pool = WorkerPool(workers=1, queue_length=1, task=TASK, time_budget_s=5.0)
        await pool.start()
        assert await pool.wait_ready(timeout_s=30)
        plan = asyncio.ensure_future(pool.submit({"action": "sleep", "seconds": 0.3}))
        assert await until(lambda: pool.busy == 1, 5)
        closing = asyncio.ensure_future(pool.close(drain_timeout_s=5.0))
        assert await until(lambda: not pool.ready, 5)  # closing: no longer accepting
        with pytest.raises(PoolClosedError):
            await pool.submit({})
        outcome = await plan
        assert doc_of(outcome)["type"] == "FeatureCollection"
        await closing
        assert pool.live_workers == 0

    asyncio.run(asyncio.wait_for(main(), 60))
