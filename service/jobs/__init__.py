"""Plan jobs: the durable store (:mod:`.store`) and the job workers (:mod:`.runner`)."""

from .runner import JobRunner, ProblemOf, maintain, probe, serve_workers
from .store import IdempotencyConflictError, JobStore, JobView, open_store

__all__ = [
    "IdempotencyConflictError",
    "JobRunner",
    "JobStore",
    "JobView",
    "ProblemOf",
    "maintain",
    "open_store",
    "probe",
    "serve_workers",
]
