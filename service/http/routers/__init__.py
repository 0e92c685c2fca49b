"""HTTP routers: plans (``/v1/plans``), health (``/healthz``, ``/readyz``), ``/metrics``, and
the offline viewers ``/docs`` and ``/redoc`` (:mod:`.docs`)."""

from . import docs, health, metrics, plans

__all__ = ["docs", "health", "metrics", "plans"]
