"""ASGI application (stub until the REST service lands)."""

from __future__ import annotations

from fastapi import FastAPI

app = FastAPI(title="uav-mission-planner")


@app.get("/healthz")
def healthz() -> dict[str, str]:
    return {"status": "ok"}
