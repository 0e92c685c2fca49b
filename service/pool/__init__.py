"""The supervised planner worker pool (:mod:`.pool`) and what its processes run (:mod:`.worker`)."""

from .pool import (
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
