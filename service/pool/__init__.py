"""The supervised planner worker pool (:mod:`.pool`) and what its processes run (:mod:`.worker`)."""

from .pool import (
    RESTART_REASONS,
    PlanOutcome,
    PoolClosedError,
    PoolFullError,
    QueueTimeoutError,
    RenderedFailureError,
    RequestNotSerializableError,
    TaskBugError,
    WorkerLostError,
    WorkerPool,
    default_worker_memory_mb,
)

__all__ = [
    "RESTART_REASONS",
    "PlanOutcome",
    "PoolClosedError",
    "PoolFullError",
    "QueueTimeoutError",
    "RenderedFailureError",
    "RequestNotSerializableError",
    "TaskBugError",
    "WorkerLostError",
    "WorkerPool",
    "default_worker_memory_mb",
]
