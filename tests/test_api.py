"""The HTTP contract in-process (TestClient): every status code, problem+json, request ids,
health, readiness and metrics. Planning is an injected test task (tests/test_pool_tasks.py)."""

from __future__ import annotations

import json
import logging
import uuid
import warnings
from collections.abc import Iterator
from typing import Any

import pytest

from service.http.app import create_app
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

JSON = {"content-type": "application/json"}
PREFIX = "urn:uav-mission-planner:problem:"
MAX_BODY = 4096


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    settings = Settings(
        workers=2,
        queue_length=2,
        task="test_pool_tasks:scenario_task",
        plan_time_budget_s=1.0,
        kill_grace_s=0.3,
        max_body_bytes=MAX_BODY,
        max_nodes=321,
    )
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        yield c


def assert_problem(response: Any, status: int, slug: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    doc: dict[str, Any] = response.json()
    assert doc["type"] == PREFIX + slug
    assert doc["status"] == status
    assert doc["title"] and doc["detail"]
    assert doc["errors"], "errors must name at least one place"
    for entry in doc["errors"]:
        assert set(entry) >= {"pointer", "detail"}
    rid = response.headers["x-request-id"]
    assert doc["instance"] == f"urn:uuid:{rid}"
    return doc


def test_plan_returns_geojson_document(client: TestClient) -> None:
    r = client.post("/v1/plans", content=b'{"echo": "hi"}', headers=JSON)
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/geo+json"
    doc = r.json()
    assert doc["type"] == "FeatureCollection"
    assert doc["plan"]["echo"] == "hi"
    # the settings' limits reach the planner as RequestLimits
    assert doc["plan"]["limits"]["max_nodes"] == 321


@pytest.mark.parametrize(
    "content_type",
    ["application/json; charset=utf-8", "application/geo+json", "Application/JSON;charset=UTF-8"],
)
def test_accepted_media_types(client: TestClient, content_type: str) -> None:
    r = client.post("/v1/plans", content=b"{}", headers={"content-type": content_type})
    assert r.status_code == 200, r.text


def test_valid_request_id_is_echoed_and_invalid_one_replaced(client: TestClient) -> None:
    rid = str(uuid.uuid4())
    r = client.get("/healthz", headers={"x-request-id": rid})
    assert r.headers["x-request-id"] == rid
    r = client.get("/healthz", headers={"x-request-id": "not-a-uuid; drop table"})
    generated = r.headers["x-request-id"]
    assert generated != "not-a-uuid; drop table"
    assert str(uuid.UUID(generated)) == generated


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (b'{"mission": ', "not valid JSON"),
        (b'{"a": "\xff\xfe"}', "UTF-8"),
        (b'{"a": 1, "a": 2}', "duplicate key"),
        (b'{"a": NaN}', "NaN"),
        (b'{"a": -Infinity}', "Infinity"),
        (b'{"a": 1e999}', "infinity"),
        (b"[1, 2]", "object"),
        (b'"text"', "object"),
        (b"", "empty"),
    ],
)
def test_unparseable_json_is_400(client: TestClient, body: bytes, needle: str) -> None:
    doc = assert_problem(
        client.post("/v1/plans", content=body, headers=JSON), 400, "malformed-json"
    )
    assert needle in doc["detail"]


def test_deeply_nested_json_is_400_not_500() -> None:
    settings = Settings(workers=1, queue_length=0, task="test_pool_tasks:scenario_task")
    with TestClient(create_app(settings, start_pool=False)) as c:
        r = c.post("/v1/plans", content=b"[" * 200_000 + b"]" * 200_000, headers=JSON)
    assert_problem(r, 400, "malformed-json")


def test_declared_body_over_limit_is_413(client: TestClient) -> None:
    body = b'{"pad": "' + b"x" * MAX_BODY + b'"}'
    doc = assert_problem(
        client.post("/v1/plans", content=body, headers=JSON), 413, "body-too-large"
    )
    assert doc["max_body_bytes"] == MAX_BODY


def test_chunked_body_over_limit_is_413_while_reading(client: TestClient) -> None:
    sent = []

    def chunks() -> Iterator[bytes]:
        yield b'{"pad": "'
        for _ in range(100):
            sent.append(1)
            yield b"x" * 1024
        yield b'"}'

    r = client.post("/v1/plans", content=chunks(), headers=JSON)
    assert "content-length" not in r.request.headers
    assert_problem(r, 413, "body-too-large")


def test_chunked_body_within_limit_is_planned(client: TestClient) -> None:
    def chunks() -> Iterator[bytes]:
        yield b'{"echo": '
        yield b'"chunked"}'

    r = client.post("/v1/plans", content=chunks(), headers=JSON)
    assert r.status_code == 200
    assert r.json()["plan"]["echo"] == "chunked"


@pytest.mark.parametrize(
    "headers",
    [
        {"content-type": "text/plain"},
        {"content-type": "application/x-www-form-urlencoded"},
        {"content-type": "application/json; charset=latin-1"},
        {},
    ],
)
def test_wrong_content_type_is_415(client: TestClient, headers: dict[str, str]) -> None:
    r = client.post("/v1/plans", content=b"{}", headers=headers)
    doc = assert_problem(r, 415, "unsupported-media-type")
    assert doc["errors"][0]["parameter"] == "Content-Type"


def test_invalid_request_is_422_with_every_field(client: TestClient) -> None:
    r = client.post("/v1/plans", json={"action": "invalid"})
    doc = assert_problem(r, 422, "invalid-request")
    assert [e["pointer"] for e in doc["errors"]] == ["/vehicle/turn_radius_m", "/options/routes"]
    assert "turn_radius_m" in doc["errors"][0]["detail"]


def test_infeasible_mission_is_422_naming_the_constraint(client: TestClient) -> None:
    doc = assert_problem(
        client.post("/v1/plans", json={"action": "infeasible"}), 422, "no-feasible-route"
    )
    assert doc["constraint"] == "range"
    assert doc["diagnostics"] == {"distance_m": 312000.0, "max_range_m": 300000.0}


def test_compute_budget_is_422_saying_which_limit(client: TestClient) -> None:
    doc = assert_problem(
        client.post("/v1/plans", json={"action": "budget"}), 422, "compute-budget-exceeded"
    )
    assert doc["limit"] == "max_nodes"
    doc = assert_problem(
        client.post("/v1/plans", json={"action": "spin", "seconds": 30}),
        422,
        "compute-budget-exceeded",
    )
    assert doc["limit"] == "time_budget_s"
    assert "reduce" in doc["detail"]
    assert client.post("/v1/plans", json={}).status_code == 200


def test_unknown_format_is_422_naming_the_parameter(client: TestClient) -> None:
    r = client.post("/v1/plans?format=shapefile", content=b"{}", headers=JSON)
    doc = assert_problem(r, 422, "invalid-request")
    assert doc["errors"][0]["parameter"] == "format"
    assert client.post("/v1/plans?format=geojson", content=b"{}", headers=JSON).status_code == 200


def test_worker_lost_is_503_with_retry_after_and_next_request_succeeds(
    client: TestClient,
) -> None:
    r = client.post("/v1/plans", json={"action": "crash"})
    assert_problem(r, 503, "worker-lost")
    assert int(r.headers["retry-after"]) >= 0
    assert client.post("/v1/plans", json={"echo": 2}).status_code == 200


def test_bug_in_planner_is_problem_json_500_logged(
    client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, logger="service"):
        r = client.post("/v1/plans", json={"action": "bug"})
    assert_problem(r, 500, "internal-error")
    assert "ZeroDivisionError" not in r.text  # no internals to the client
    assert any("ZeroDivisionError" in rec.getMessage() for rec in caplog.records)


def test_unknown_path_and_method_are_problems(client: TestClient) -> None:
    assert_problem(client.get("/v2/nothing"), 404, "not-found")
    assert_problem(client.get("/v1/plans"), 405, "method-not-allowed")


def test_health_and_readiness(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    r = client.get("/readyz")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ready"
    assert body["capacity"] == 4
    assert body["workers_live"] >= 1


def test_readiness_is_503_without_a_pool_but_liveness_is_200() -> None:
    settings = Settings(workers=1, queue_length=0, retry_after_s=7)
    with TestClient(create_app(settings, start_pool=False)) as c:
        assert c.get("/healthz").status_code == 200
        r = c.get("/readyz")
        assert_problem(r, 503, "unavailable")
        assert r.headers["retry-after"] == "7"
        r = c.post("/v1/plans", content=b"{}", headers=JSON)
        assert_problem(r, 503, "unavailable")


def _metric(text: str, name: str, **labels: str) -> float:
    total = 0.0
    for line in text.splitlines():
        if not line.startswith(name + "{") and not line.startswith(name + " "):
            continue
        if all(f'{k}="{v}"' in line for k, v in labels.items()):
            total += float(line.rsplit(" ", 1)[1])
    return total


def test_metrics_count_requests_phases_and_restarts(client: TestClient) -> None:
    before = client.get("/metrics").text
    client.post("/v1/plans", json={})
    client.post("/v1/plans", content=b"[", headers=JSON)
    r = client.get("/metrics")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/plain")
    text = r.text
    name = "uav_planner_http_requests_total"
    for status in ("200", "400"):
        labels = {"route": "/v1/plans", "method": "POST", "status": status}
        assert _metric(text, name, **labels) == _metric(before, name, **labels) + 1
    phase = "uav_planner_plan_phase_seconds_count"
    assert _metric(text, phase, phase="search") == _metric(before, phase, phase="search") + 1
    assert "uav_planner_http_request_duration_seconds_bucket" in text
    assert "uav_planner_queue_depth" in text
    assert "uav_planner_worker_restarts_total" in text


def test_access_log_has_request_id_and_no_geometry(
    client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    rid = str(uuid.uuid4())
    secret = [12.3456789, 45.6789012]
    body = json.dumps({"echo": None, "mission": {"coordinates": secret}}).encode()
    with caplog.at_level(logging.INFO, logger="service.access"):
        r = client.post("/v1/plans", content=body, headers={**JSON, "x-request-id": rid})
    assert r.status_code == 200
    access = [rec for rec in caplog.records if rec.name == "service.access"]
    assert access
    fields = access[-1].fields  # type: ignore[attr-defined]
    assert fields["request_id"] == rid
    assert fields["status"] == 200
    assert fields["route"] == "/v1/plans"
    from service.http.middleware.logs import JsonFormatter

    line = JsonFormatter().format(access[-1])
    assert json.loads(line)["request_id"] == rid
    assert "12.3456789" not in line
