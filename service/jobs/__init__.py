"""Plan jobs: the durable store (:mod:`.store`) and the job workers (:mod:`.runner`)."""

from .runner import JobRunner, ProblemOf, maintain, serve_workers
from .store import IdempotencyConflictError, JobStore, JobView, open_store

__all__ = [
    "IdempotencyConflictError",
    "JobRunner",
    "JobStore",
    "JobView",
    "ProblemOf",
    "maintain",
    "open_store",
    "serve_workers",
]
