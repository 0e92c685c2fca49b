"""End to end with the real planner: the paper-scale scenario through the HTTP API."""

from __future__ import annotations

import json
import pathlib
import warnings
from collections.abc import Iterator

import pytest

from service.main import create_app
from service.schemas.response import PlanResponse
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_scenario.json"


def _planner_available() -> bool:
    try:
        from planner_core.planner import plan  # noqa: F401
    except ImportError:
        return False
    return EXAMPLE.exists()


pytestmark = pytest.mark.skipif(not _planner_available(), reason="planner_core.plan not built")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    settings = Settings(workers=1, queue_length=2, plan_time_budget_s=60.0)
    with TestClient(create_app(settings)) as c:
        yield c


def test_paper_scenario_end_to_end(client: TestClient) -> None:
    request = json.loads(EXAMPLE.read_text())
    r = client.post(
        "/v1/plans", content=EXAMPLE.read_bytes(), headers={"content-type": "application/json"}
    )
    assert r.status_code == 200, r.text[:2000]
    assert r.headers["content-type"] == "application/geo+json"
    doc = r.json()
    PlanResponse.model_validate(doc)  # matches the documented 200 schema
    routes = doc["features"]
    assert 1 <= len(routes) <= request.get("options", {}).get("routes", 3)
    assert [f["properties"]["rank"] for f in routes] == list(range(1, len(routes) + 1))
    costs = [f["properties"]["cost"] for f in routes]
    assert costs == sorted(costs)
    vehicle = request["vehicle"]
    for f in routes:
        props = f["properties"]
        assert props["length_m"] <= vehicle["max_range_m"] + 1e-6
        assert all(a <= vehicle["max_turn_deg"] + 1e-6 for a in props["turn_angles_deg"])
    # the phase timings reached the metrics
    metrics = client.get("/metrics").text
    assert 'uav_planner_plan_phase_seconds_count{phase="search"} 1.0' in metrics


def test_real_validation_errors_are_422_with_pointers(client: TestClient) -> None:
    request = json.loads(EXAMPLE.read_text())
    request["vehicle"]["turn_radius_m"] = -5
    r = client.post("/v1/plans", json=request)
    assert r.status_code == 422
    assert r.headers["content-type"].startswith("application/problem+json")
    doc = r.json()
    assert doc["type"] == "urn:uav-mission-planner:problem:invalid-request"
    assert "/vehicle/turn_radius_m" in [e["pointer"] for e in doc["errors"]]
