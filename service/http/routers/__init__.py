"""HTTP routers: plans (``/v1/plans``), plan jobs (``/v1/plan-jobs``), airspace
(``/v1/airspace:convert``), health (``/healthz``, ``/readyz``), ``/metrics``, and the offline
viewers ``/docs`` and ``/redoc`` (:mod:`.docs`), and the map page ``/ui`` (:mod:`.ui`)."""

from . import airspace, docs, health, jobs, metrics, plans, ui

__all__ = ["airspace", "docs", "health", "jobs", "metrics", "plans", "ui"]
