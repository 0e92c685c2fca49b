# uav-mission-planner HTTP service. Same entry point as `make run`, on 0.0.0.0 in the container.
#   docker build -t uav-mission-planner .
#   docker run --rm -p 8000:8000 -e UAV_PLANNER_WORKERS=2 uav-mission-planner
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    NUMBA_CACHE_DIR=/tmp/numba-cache \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app

# Dependencies first (better layer caching), then the code.
COPY pyproject.toml README.md ./
COPY planner_core ./planner_core
COPY service ./service
RUN pip install . \
    && useradd --system --create-home --uid 10001 --shell /usr/sbin/nologin planner

USER planner

EXPOSE 8000

# Liveness only (cheap); readiness is GET /readyz. No curl in slim: use the stdlib.
HEALTHCHECK --interval=30s --timeout=3s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status == 200 else 1)"]

CMD ["python", "-m", "service", "--host", "0.0.0.0", "--port", "8000"]
