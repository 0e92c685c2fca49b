"""HTTP routers: plans (``/v1/plans``), plan jobs (``/v1/plan-jobs``), health (``/healthz``,
``/readyz``), ``/metrics``, and the offline viewers ``/docs`` and ``/redoc`` (:mod:`.docs`)."""

from . import docs, health, jobs, metrics, plans

__all__ = ["docs", "health", "jobs", "metrics", "plans"]
