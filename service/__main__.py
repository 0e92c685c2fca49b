"""``python -m service --host H --port P``: run the HTTP service with uvicorn (``make run``).

``python -m service worker``: run job workers only (no HTTP; what a worker Deployment runs):
``UAV_PLANNER_JOB_WORKERS`` processes (at least 1) claiming items from
``UAV_PLANNER_JOB_STORE_URL``, until SIGTERM/SIGINT (running items go back to the queue).

Pool, limits, connection limits and logging come from the ``UAV_PLANNER_*`` environment
(docs/service.md).
SIGTERM/SIGINT stop accepting connections, let in-flight plans finish (up to the plan time
budget plus the kill grace plus 5 s), then stop the workers.
"""

from __future__ import annotations

import argparse
import sys

import uvicorn

from .http.middleware.logs import configure_logging
from .http.server import edge_protocol
from .settings import Settings


def _serve_job_workers() -> None:
    """``python -m service worker``: at least one job worker, no HTTP."""
    import asyncio

    from .http.problems import job_problem_of
    from .jobs import serve_workers

    settings = Settings()
    if settings.job_workers < 1:
        settings = settings.model_copy(update={"job_workers": 1})
    configure_logging(settings.log_level)
    asyncio.run(serve_workers(settings, problem_of=job_problem_of(settings.retry_after_s)))


def main(argv: list[str] | None = None) -> None:
    """Parse ``--host``/``--port`` and serve ``service.http.app:app`` (or ``worker``)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["worker"]:
        worker = argparse.ArgumentParser(
            prog="python -m service worker",
            description="Run plan-job workers (no HTTP); settings from UAV_PLANNER_*.",
        )
        worker.add_argument(
            "--probe",
            choices=["live", "ready"],
            help="check a running worker instead (exit 0 when its probe file is fresh: the "
            "worker Deployment's liveness and readiness probes)",
        )
        args = worker.parse_args(argv[1:])
        if args.probe is not None:
            from .jobs import probe

            sys.exit(0 if probe(Settings(), args.probe) else 1)
        _serve_job_workers()
        return
    parser = argparse.ArgumentParser(prog="python -m service", description=__doc__)
    parser.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    args = parser.parse_args(argv)
    settings = Settings()
    configure_logging(settings.log_level)
    uvicorn.run(
        "service.http.app:app",
        host=args.host,
        port=args.port,
        log_config=None,
        access_log=False,
        log_level=settings.log_level,
        # header-read timeout, connection limit, problem+json 400s (service/http/server.py)
        http=edge_protocol(
            header_timeout_s=settings.header_timeout_s,
            max_connections=settings.max_connections,
            retry_after_s=settings.retry_after_s,
        ),
        timeout_keep_alive=settings.keep_alive_timeout_s,
        timeout_graceful_shutdown=settings.shutdown_timeout_s,
        server_header=False,
    )


if __name__ == "__main__":
    main()
