"""HTTP routers: plans (``/v1/plans``), plan jobs (``/v1/plan-jobs``), airspace
(``/v1/airspace:convert``), health (``/healthz``, ``/readyz``), ``/metrics``, and the offline
viewers ``/docs`` and ``/redoc`` (:mod:`.docs`)."""

from . import airspace, docs, health, jobs, metrics, plans

__all__ = ["airspace", "docs", "health", "jobs", "metrics", "plans"]
