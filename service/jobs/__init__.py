"""Plan jobs: the durable store (:mod:`.store`) and the job workers (:mod:`.runner`)."""

from .runner import JobRunner, maintain, run_worker_process
from .store import IdempotencyConflictError, JobStore, JobView, open_store

__all__ = [
    "IdempotencyConflictError",
    "JobRunner",
    "JobStore",
    "JobView",
    "maintain",
    "open_store",
    "run_worker_process",
]
