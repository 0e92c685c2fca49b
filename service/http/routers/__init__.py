"""HTTP routers: plans (``/v1/plans``), health (``/healthz``, ``/readyz``), ``/metrics``."""

from . import health, metrics, plans

__all__ = ["health", "metrics", "plans"]
