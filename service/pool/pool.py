"""Supervised planner worker processes, driven from the asyncio event loop.

Planning never runs on the event loop: :class:`WorkerPool` keeps ``workers`` processes
(multiprocessing *forkserver* context, the planner imported once in the fork server and in
each worker), each with its own pipe. A request takes an idle worker or waits in a bounded
queue; beyond ``workers + queue_length`` in-flight requests :meth:`WorkerPool.submit`
raises :class:`PoolFullError` at once.

Supervision:

- a worker that dies (SIGKILL, out of memory) is noticed on its pipe (EOF), replaced, and
  the request it held gets :class:`WorkerLostError`;
- a plan running past ``time_budget_s + kill_grace_s`` (the planner's cooperative deadline
  should have stopped it at ``time_budget_s``) is SIGKILLed, its worker replaced, and the
  request gets :class:`~planner_core.ComputeBudgetExceededError` (``limit="time_budget_s"``);
- a cancelled request (client disconnected) kills its worker if it was running, or leaves
  the queue if it was waiting, so the slot is freed at once;
- a worker is recycled (replaced by a fresh process) after ``max_tasks`` plans.

Errors raised by the task cross the process boundary as tagged results
(:mod:`service.pool.worker`) and are re-raised here with their fields.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import enum
import itertools
import logging
import multiprocessing
import multiprocessing.connection
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from typing import Any

from planner_core import ComputeBudgetExceededError

from .worker import PRELOAD_MODULES, rebuild_error, worker_main

__all__ = [
    "PlanOutcome",
    "PoolClosedError",
    "PoolFullError",
    "RenderedFailureError",
    "TaskBugError",
    "WorkerLostError",
    "WorkerPool",
]

log = logging.getLogger("service.pool")

# One BLAS/OpenMP/planner thread per worker: the pool is the parallelism (set before the fork
# server).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "PLANNER_CORE_THREADS"):
    os.environ.setdefault(_var, "1")


class PoolFullError(Exception):
    """All workers are busy and the queue is full (HTTP 503 with ``Retry-After``)."""


class PoolClosedError(Exception):
    """The pool is shutting down or not started (HTTP 503)."""


class WorkerLostError(Exception):
    """The worker running this request died (killed, out of memory). HTTP 503, retryable."""

    def __init__(self, detail: str, *, exitcode: int | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.exitcode = exitcode


class RenderedFailureError(Exception):
    """No route exists, and the format drew the mission with the reason (``svg``).

    ``error`` is the planner's :class:`~planner_core.InfeasibleMissionError`; ``body`` and
    ``media_type`` are the picture, sent with the problem's status (422).
    """

    def __init__(self, error: Exception, body: bytes, media_type: str) -> None:
        super().__init__(str(error))
        self.error = error
        self.body = body
        self.media_type = media_type


class TaskBugError(Exception):
    """The task raised something that is not a planner error: a bug (HTTP 500)."""

    def __init__(self, traceback_text: str) -> None:
        super().__init__(traceback_text.strip().splitlines()[-1] if traceback_text else "bug")
        self.traceback_text = traceback_text


@dataclass(frozen=True, slots=True)
class PlanOutcome:
    """A successful plan as bytes ready to send.

    ``queue_wait_s`` is the time spent waiting for a worker, ``run_s`` the time in the worker
    (including pipe transfer), both in seconds.
    """

    body: bytes
    media_type: str
    timings_ms: Mapping[str, float]
    worker_pid: int
    queue_wait_s: float
    run_s: float
    filename: str = "plan.geojson"


class _State(enum.Enum):
    STARTING = "starting"
    IDLE = "idle"
    BUSY = "busy"
    GONE = "gone"


@dataclass(eq=False)
class _Worker:
    proc: BaseProcess
    conn: multiprocessing.connection.Connection
    fd: int
    state: _State = _State.STARTING
    tasks_done: int = 0
    pid: int = 0
    job: asyncio.Future[Any] | None = None
    start_timer: asyncio.TimerHandle | None = None
    started_at: float = field(default_factory=time.monotonic)


class WorkerPool:
    """A fixed-size pool of planner processes with a bounded queue.

    Parameters
    ----------
    workers : int
        Number of worker processes.
    queue_length : int
        Requests allowed to wait when every worker is busy.
    task : str
        Dotted path ``module:function`` called as ``fn(doc, limits=..., time_budget_s=...)``
        in the worker; it returns the response document (a mapping).
    limits : mapping
        Keyword arguments of ``service.request.RequestLimits`` (built in the worker).
    time_budget_s : float or None
        Cooperative budget passed to the task (s).
    kill_grace_s : float
        The worker is killed ``time_budget_s + kill_grace_s`` seconds after the job started.
    max_tasks : int or None
        Recycle a worker after this many plans (``None``: never).
    memory_mb : int or None
        RLIMIT_AS of each worker in MiB (``None``: no cap).
    start_timeout_s : float
        A worker not ready after this long is killed and replaced.
    """

    def __init__(
        self,
        *,
        workers: int,
        queue_length: int,
        task: str,
        limits: Mapping[str, int] | None = None,
        time_budget_s: float | None = 30.0,
        kill_grace_s: float = 2.0,
        max_tasks: int | None = None,
        memory_mb: int | None = None,
        start_timeout_s: float = 60.0,
    ) -> None:
        if workers < 1:
            raise ValueError("workers must be >= 1")
        if queue_length < 0:
            raise ValueError("queue_length must be >= 0")
        self.size = workers
        self.queue_length = queue_length
        self.task = task
        self.limits = dict(limits or {})
        self.time_budget_s = time_budget_s
        self.kill_grace_s = kill_grace_s
        self.max_tasks = max_tasks
        self.memory_mb = memory_mb
        self.start_timeout_s = start_timeout_s
        self.restarts: collections.Counter[str] = collections.Counter()
        self.in_flight = 0
        self._workers: set[_Worker] = set()
        self._idle: collections.deque[_Worker] = collections.deque()
        self._waiters: collections.deque[asyncio.Future[_Worker]] = collections.deque()
        self._jobs = itertools.count(1)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closing = False
        self._started = False
        self._ctx = multiprocessing.get_context("forkserver")
        self._start_failures = 0
        self._any_ready = asyncio.Event()

    # ------------------------------------------------------------------ state
    @property
    def capacity(self) -> int:
        """Most requests in flight (running + queued) before :class:`PoolFullError`."""
        return self.size + self.queue_length

    @property
    def queue_depth(self) -> int:
        """Requests waiting for a worker."""
        return sum(1 for w in self._waiters if not w.done())

    @property
    def busy(self) -> int:
        """Workers running a plan."""
        return sum(1 for w in self._workers if w.state is _State.BUSY)

    @property
    def live_workers(self) -> int:
        """Workers that have started (idle or busy)."""
        return sum(1 for w in self._workers if w.state in (_State.IDLE, _State.BUSY))

    @property
    def ready(self) -> bool:
        """At least one live worker, not shutting down, and room for another request."""
        return (
            self._started
            and not self._closing
            and self.live_workers > 0
            and self.in_flight < self.capacity
        )

    def worker_pids(self, state: str | None = None) -> list[int]:
        """PIDs of the live workers, optionally only ``"idle"`` or ``"busy"`` ones (tests)."""
        return [
            w.pid
            for w in self._workers
            if w.pid and w.state in (_State.IDLE, _State.BUSY) and (state in (None, w.state.value))
        ]

    # -------------------------------------------------------------- lifecycle
    async def start(self, *, wait_ready_s: float | None = None) -> None:
        """Start the workers; with ``wait_ready_s``, wait up to that long for the first one."""
        if self._started:
            return
        self._loop = asyncio.get_running_loop()
        preload = [*PRELOAD_MODULES, "service.pool.worker"]
        task_module = self.task.partition(":")[0] if ":" in self.task else ""
        if task_module:
            preload.append(task_module)
        with contextlib.suppress(ValueError):
            self._ctx.set_forkserver_preload(preload)
        self._started = True
        # The very first start launches the fork server (imports numpy & co.): off the loop.
        first = await self._loop.run_in_executor(None, self._make_process)
        self._adopt(*first)
        for _ in range(self.size - 1):
            self._spawn()
        if wait_ready_s:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._any_ready.wait(), wait_ready_s)

    async def wait_ready(self, *, count: int | None = None, timeout_s: float = 30.0) -> bool:
        """Wait until ``count`` (default: all) workers are live; returns whether they are."""
        want = self.size if count is None else count
        deadline = time.monotonic() + timeout_s
        while self.live_workers < want:
            if time.monotonic() > deadline:
                return False
            await asyncio.sleep(0.02)
        return True

    async def close(self, *, drain_timeout_s: float = 30.0) -> None:
        """Stop accepting, let in-flight plans finish (up to ``drain_timeout_s``), stop workers."""
        self._closing = True
        deadline = time.monotonic() + drain_timeout_s
        while self.in_flight and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        for fut in list(self._waiters):
            if not fut.done():
                fut.set_exception(PoolClosedError("the service is shutting down"))
        self._waiters.clear()
        workers = list(self._workers)
        for w in workers:
            if w.state is _State.IDLE:
                with contextlib.suppress(OSError, ValueError):
                    w.conn.send(None)
            else:
                self._kill_process(w)
            self._forget(w)
        loop = asyncio.get_running_loop()
        for w in workers:
            await loop.run_in_executor(None, w.proc.join, 2.0)
            if w.proc.is_alive():
                w.proc.kill()
                await loop.run_in_executor(None, w.proc.join, 2.0)
        self._idle.clear()

    # ------------------------------------------------------------- processes
    def _make_process(self) -> tuple[BaseProcess, multiprocessing.connection.Connection]:
        parent_conn, child_conn = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=worker_main,
            args=(child_conn, self.task, self.limits, self.memory_mb),
            name="uav-planner-worker",
            daemon=True,
        )
        proc.start()
        child_conn.close()
        return proc, parent_conn

    def _spawn(self) -> None:
        if self._closing:
            return
        try:
            proc, conn = self._make_process()
        except OSError:
            log.exception("could not start a planner worker; retrying")
            self._schedule_spawn(1.0)
            return
        self._adopt(proc, conn)

    def _adopt(self, proc: BaseProcess, conn: multiprocessing.connection.Connection) -> None:
        assert self._loop is not None
        w = _Worker(proc=proc, conn=conn, fd=conn.fileno(), pid=proc.pid or 0)
        self._workers.add(w)
        self._loop.add_reader(w.fd, self._on_readable, w)
        w.start_timer = self._loop.call_later(self.start_timeout_s, self._start_timed_out, w)

    def _schedule_spawn(self, delay_s: float) -> None:
        if self._loop is not None and not self._closing:
            self._loop.call_later(delay_s, self._spawn)

    def _start_timed_out(self, w: _Worker) -> None:
        if w.state is _State.STARTING:
            log.error("planner worker %s not ready after %.0f s", w.pid, self.start_timeout_s)
            self._replace(w, "start-failed")

    def _forget(self, w: _Worker) -> None:
        """Detach ``w`` from the loop and the pool (does not kill it)."""
        if w.state is _State.GONE:
            return
        w.state = _State.GONE
        if w.start_timer is not None:
            w.start_timer.cancel()
        if self._loop is not None:
            with contextlib.suppress(ValueError, OSError):
                self._loop.remove_reader(w.fd)
        self._workers.discard(w)
        with contextlib.suppress(ValueError):
            self._idle.remove(w)
        with contextlib.suppress(OSError):
            w.conn.close()

    def _kill_process(self, w: _Worker) -> None:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            w.proc.kill()

    def _reap_later(self, proc: BaseProcess) -> None:
        if self._loop is not None:
            self._loop.run_in_executor(None, proc.join, 5.0)

    def _replace(self, w: _Worker, reason: str, *, kill: bool = True) -> None:
        """Kill (optionally) and forget ``w``, count the restart, start a successor."""
        if w.state is _State.GONE:
            return
        was_starting = w.state is _State.STARTING
        if kill:
            self._kill_process(w)
        self._forget(w)
        self._reap_later(w.proc)
        self.restarts[reason] += 1
        if self._closing:
            return
        if was_starting:
            # A worker that cannot even start (bad task path, broken import): back off.
            self._start_failures += 1
            self._schedule_spawn(min(10.0, 0.25 * 2 ** min(self._start_failures, 6)))
        else:
            self._spawn()

    def _retire(self, w: _Worker) -> None:
        """Recycle ``w``: ask it to exit, start a fresh worker."""
        with contextlib.suppress(OSError, ValueError):
            w.conn.send(None)
        self._forget(w)
        self._reap_later(w.proc)
        self.restarts["recycled"] += 1
        self._spawn()

    def _on_readable(self, w: _Worker) -> None:
        try:
            msg = w.conn.recv()
        except (EOFError, OSError, ValueError):
            msg = None
        except Exception:  # unpicklable garbage: treat as a lost worker
            log.exception("unreadable message from planner worker %s", w.pid)
            msg = None
        if msg is None:
            self._on_died(w)
            return
        if w.state is _State.STARTING and msg[0] == "ready":
            w.pid = int(msg[1])
            w.state = _State.IDLE
            self._start_failures = 0
            if w.start_timer is not None:
                w.start_timer.cancel()
            self._any_ready.set()
            self._release(w)
            return
        if w.state is _State.BUSY and w.job is not None and not w.job.done():
            w.job.set_result(msg)
            return
        log.warning("unexpected message from planner worker %s in state %s", w.pid, w.state)

    def _on_died(self, w: _Worker) -> None:
        exitcode = None
        with contextlib.suppress(Exception):
            w.proc.join(0.2)
            exitcode = w.proc.exitcode
        job = w.job
        if w.state is _State.BUSY and job is not None and not job.done():
            job.set_exception(
                WorkerLostError(
                    f"the planner worker died while planning (exit code {exitcode})",
                    exitcode=exitcode,
                )
            )
        if w.state is not _State.GONE:
            log.warning(
                "planner worker %s died in state %s (exit code %s); replacing it",
                w.pid,
                w.state.value,
                exitcode,
            )
            self._replace(w, "died", kill=False)

    # -------------------------------------------------------------- dispatch
    def _release(self, w: _Worker) -> None:
        """Give an idle worker to the first live waiter, else park it."""
        w.state = _State.IDLE
        w.job = None
        while self._waiters:
            fut = self._waiters.popleft()
            if not fut.done():
                w.state = _State.BUSY
                fut.set_result(w)
                return
        self._idle.append(w)

    async def _acquire(self) -> _Worker:
        if self._idle:
            w = self._idle.popleft()
            w.state = _State.BUSY
            return w
        assert self._loop is not None
        fut: asyncio.Future[_Worker] = self._loop.create_future()
        self._waiters.append(fut)
        try:
            return await fut
        except asyncio.CancelledError:
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                self._release(fut.result())  # we were handed a worker but are gone
            else:
                with contextlib.suppress(ValueError):
                    self._waiters.remove(fut)
            raise

    async def submit(self, doc: Any, *, fmt: str = "geojson") -> PlanOutcome:
        """Plan ``doc`` in a worker and return the rendered response.

        Raises
        ------
        PoolFullError
            ``workers + queue_length`` requests are already in flight (answered at once).
        PoolClosedError
            The pool is not started or is shutting down.
        WorkerLostError
            The worker died while planning.
        planner_core.PlannerError
            What the task raised (validation, infeasible, compute budget), with its fields;
            also ComputeBudgetExceededError when the hard kill backstop fired.
        TaskBugError
            The task raised anything else.
        """
        if not self._started or self._closing:
            raise PoolClosedError("the planner pool is not running")
        if self.in_flight >= self.capacity:
            raise PoolFullError(
                f"all {self.size} planner workers are busy and {self.queue_length} "
                "requests are already queued"
            )
        self.in_flight += 1
        t0 = time.monotonic()
        try:
            w = await self._acquire()
            t1 = time.monotonic()
            msg = await self._run_on(w, doc, fmt)
            run_s = time.monotonic() - t1
        finally:
            self.in_flight -= 1
        tag = msg[0]
        if tag == "ok":
            _, _, body, media_type, timings, filename = msg
            return PlanOutcome(body, media_type, timings, w.pid, t1 - t0, run_s, filename)
        if tag == "error":
            raise rebuild_error(msg[2])
        if tag == "failed":
            _, _, body, media_type, record = msg
            raise RenderedFailureError(rebuild_error(record), body, media_type)
        raise TaskBugError(str(msg[2]) if len(msg) > 2 else "unknown worker result")

    async def _run_on(self, w: _Worker, doc: Any, fmt: str) -> tuple[Any, ...]:
        assert self._loop is not None
        job_id = next(self._jobs)
        w.job = self._loop.create_future()
        try:
            w.conn.send((job_id, doc, self.time_budget_s, fmt))
        except (OSError, ValueError) as exc:
            self._replace(w, "died")
            raise WorkerLostError("the planner worker was gone before the plan started") from exc
        hard_s = None if self.time_budget_s is None else self.time_budget_s + self.kill_grace_s
        try:
            msg: tuple[Any, ...] = await asyncio.wait_for(asyncio.shield(w.job), hard_s)
        except TimeoutError:
            self._replace(w, "timeout")
            raise ComputeBudgetExceededError(
                "time_budget_s",
                f"plan exceeded its time budget of {self.time_budget_s:g} s and was stopped; "
                "reduce options.points_per_ring, raise options.ring_spacing_m, lower "
                "options.routes or simplify the no-go zones",
            ) from None
        except asyncio.CancelledError:
            if w.job.done() and not w.job.cancelled() and w.job.exception() is None:
                self._after_job(w)  # finished just as we were cancelled
            else:
                self._replace(w, "cancelled")
            raise
        except WorkerLostError:
            raise  # _on_died already replaced it
        self._after_job(w)
        return msg

    def _after_job(self, w: _Worker) -> None:
        w.tasks_done += 1
        if self._closing or (self.max_tasks is not None and w.tasks_done >= self.max_tasks):
            if self._closing:
                w.state = _State.IDLE
                w.job = None
                self._idle.append(w)
            else:
                self._retire(w)
        else:
            self._release(w)
