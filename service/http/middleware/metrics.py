"""Prometheus metrics (prometheus-client), one registry per app.

- ``uav_planner_http_requests_total{route,method,status}`` (labels from closed sets: route
  templates or ``unmatched``, the known HTTP methods or ``other``)
- ``uav_planner_http_request_duration_seconds{route,method}`` (histogram)
- ``uav_planner_plan_phase_seconds{phase}`` (histogram of the response's plan.timings_ms)
- ``uav_planner_queue_wait_seconds`` (histogram: time waiting for a worker)
- ``uav_planner_queue_depth``, ``uav_planner_workers_busy``, ``uav_planner_workers_live``,
  ``uav_planner_capacity`` (gauges read from the pool at scrape time)
- ``uav_planner_worker_restarts_total{reason}`` (``service.pool.RESTART_REASONS``: died,
  unresponsive, pipe, timeout, cancelled, recycled, start-failed)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING

from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Histogram
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.exposition import generate_latest
from prometheus_client.registry import Collector

from ...pool import RESTART_REASONS

#: The ``phase`` labels of ``uav_planner_plan_phase_seconds`` (the plan's ``timings_ms``).
PLAN_PHASES = frozenset({"zones", "nodes", "edges", "cost", "search", "routes", "total"})

if TYPE_CHECKING:
    from ...pool import WorkerPool

__all__ = ["CONTENT_TYPE_LATEST", "KNOWN_METHODS", "Metrics", "method_label"]

#: The HTTP methods counted by name (RFC 9110 section 9 and PATCH); any other is "other".
KNOWN_METHODS = frozenset(
    {"GET", "HEAD", "POST", "PUT", "DELETE", "CONNECT", "OPTIONS", "TRACE", "PATCH"}
)


def method_label(method: str) -> str:
    """``method`` when it is a known HTTP method, else ``"other"`` (a closed label set)."""
    return method if method in KNOWN_METHODS else "other"


_LATENCY_BUCKETS_S = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60)


class _PoolCollector(Collector):
    def __init__(self) -> None:
        self.pool: WorkerPool | None = None

    def collect(self) -> Iterator[Metric]:
        pool = self.pool
        depth = GaugeMetricFamily("uav_planner_queue_depth", "Requests waiting for a worker.")
        busy = GaugeMetricFamily("uav_planner_workers_busy", "Workers running a plan.")
        live = GaugeMetricFamily("uav_planner_workers_live", "Workers started (idle or busy).")
        cap = GaugeMetricFamily(
            "uav_planner_capacity", "Most requests in flight (workers + queue_length)."
        )
        restarts = CounterMetricFamily(
            "uav_planner_worker_restarts", "Workers replaced, by reason.", labels=["reason"]
        )
        if pool is not None:
            depth.add_metric([], pool.queue_depth)
            busy.add_metric([], pool.busy)
            live.add_metric([], pool.live_workers)
            cap.add_metric([], pool.capacity)
            for reason in RESTART_REASONS:
                restarts.add_metric([reason], pool.restarts.get(reason, 0))
        yield from (depth, busy, live, cap, restarts)


class Metrics:
    """The service's metrics on a private registry (several apps may live in one process)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "uav_planner_http_requests",
            "HTTP requests by route template, method and status.",
            ["route", "method", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "uav_planner_http_request_duration_seconds",
            "HTTP request latency (s) by route template and method.",
            ["route", "method"],
            buckets=_LATENCY_BUCKETS_S,
            registry=self.registry,
        )
        self.phases = Histogram(
            "uav_planner_plan_phase_seconds",
            "Planner phase durations (s), from plan.timings_ms of successful plans.",
            ["phase"],
            buckets=_LATENCY_BUCKETS_S,
            registry=self.registry,
        )
        self.queue_wait = Histogram(
            "uav_planner_queue_wait_seconds",
            "Time (s) a plan request waited for a free worker.",
            buckets=_LATENCY_BUCKETS_S,
            registry=self.registry,
        )
        self._pool = _PoolCollector()
        self.registry.register(self._pool)

    def attach_pool(self, pool: WorkerPool | None) -> None:
        """Report the gauges of ``pool`` (``None``: report nothing)."""
        self._pool.pool = pool

    def observe_request(self, route: str, method: str, status: int, duration_s: float) -> None:
        """Count one finished HTTP request.

        Labels come from closed sets only: ``route`` is a route template of the app or
        ``unmatched`` (the caller's job), ``method`` is mapped by :func:`method_label`, and a
        status outside 100-599 is counted as ``other``.
        """
        method = method_label(method)
        code = str(status) if 100 <= status <= 599 else "other"
        self.requests.labels(route, method, code).inc()
        self.latency.labels(route, method).observe(duration_s)

    def observe_plan(self, timings_ms: Mapping[str, float], queue_wait_s: float) -> None:
        """Record the phase timings (ms) of one plan and its queue wait (s)."""
        for phase, ms in timings_ms.items():
            if phase in PLAN_PHASES:  # a closed label set, whatever a task reports
                self.phases.labels(phase).observe(ms / 1000.0)
        self.queue_wait.observe(queue_wait_s)

    def render(self) -> bytes:
        """The Prometheus text exposition."""
        return generate_latest(self.registry)
