"""The supervised planner worker pool (:mod:`.pool`) and what its processes run (:mod:`.worker`)."""

from .pool import (
    PlanOutcome,
    PoolClosedError,
    PoolFullError,
    RenderedFailureError,
    TaskBugError,
    WorkerLostError,
    WorkerPool,
)

__all__ = [
    "PlanOutcome",
    "PoolClosedError",
    "PoolFullError",
    "RenderedFailureError",
    "TaskBugError",
    "WorkerLostError",
    "WorkerPool",
]
