"""Issue 15 at the HTTP edge, in process: closed metric labels, probes out of the info log,
bounded problem documents, the structural checks, the bounded error log, the schema bounds."""

from __future__ import annotations

import asyncio
import json
import logging
import warnings
from collections.abc import Iterator
from typing import Any

import pytest

from service.http.app import create_app
from service.http.problems import MAX_ERRORS, Problem
from service.http.server import RateLimitedLog
from service.request import StructureError, StructureLimits, check_structure, clip
from service.schemas.request import MINIMAL_EXAMPLE, PlanRequest
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

PREFIX = "urn:uav-mission-planner:problem:"


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    settings = Settings(workers=1, queue_length=2, task="test_pool_tasks:scenario_task")
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        yield c


def test_made_up_methods_do_not_grow_metrics(client: TestClient) -> None:
    before = len(client.get("/metrics").content)
    for i in range(200):  # bounded: 200 requests
        r = client.request(f"XMETHOD{i}", "/healthz")
        assert r.status_code == 405
    text = client.get("/metrics").text
    assert "XMETHOD" not in text
    assert 'method="other"' in text
    assert len(text) < before + 6000, len(text) - before  # one "other" series, not 200
    line = next(
        ln
        for ln in text.splitlines()
        if ln.startswith("uav_planner_http_requests_total")
        and 'method="other"' in ln
        and 'route="/healthz"' in ln
    )
    assert float(line.rsplit(" ", 1)[1]) >= 200


def test_unknown_paths_are_one_route_label(client: TestClient) -> None:
    for i in range(50):
        assert client.get(f"/nowhere/{i}").status_code == 404
    text = client.get("/metrics").text
    assert "/nowhere" not in text and 'route="unmatched"' in text


def test_probes_are_logged_at_debug_other_requests_once_at_info(
    client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.DEBUG, logger="service.access"):
        for path in ("/healthz", "/readyz", "/metrics"):
            assert client.get(path).status_code == 200
        client.post("/v1/plans", json={"action": "sleep", "seconds": 0, "echo": "x"})
        client.get("/nowhere")
    access = [r for r in caplog.records if r.name == "service.access"]
    probes = [r for r in access if r.fields["route"] in ("/healthz", "/readyz", "/metrics")]
    others = [r for r in access if r not in probes]
    assert len(probes) == 3 and {r.levelno for r in probes} == {logging.DEBUG}
    assert len(others) == 2 and {r.levelno for r in others} == {logging.INFO}
    assert sorted(r.fields["route"] for r in others) == ["/v1/plans", "unmatched"]


def test_problem_documents_are_bounded() -> None:
    errors = [{"pointer": "/k" * 1000, "detail": "d" * 10_000} for _ in range(10_000)]
    doc = Problem("invalid-request", "x" * 100_000, errors).document()
    assert len(doc["errors"]) == MAX_ERRORS and doc["errors_omitted"] == 10_000 - MAX_ERRORS
    assert len(json.dumps(doc)) < 60_000
    assert doc["detail"].endswith("(100000 characters)")
    assert "(10000 characters)" in doc["errors"][0]["detail"]
    assert "(2000 characters)" in doc["errors"][0]["pointer"]
    small = Problem("invalid-request", "short", [{"pointer": "/a", "detail": "b"}]).document()
    assert "errors_omitted" not in small and small["errors"] == [{"pointer": "/a", "detail": "b"}]


def test_clip_keeps_short_text_and_names_the_length() -> None:
    assert clip("abc") == "abc"
    assert clip("a" * 150) == "a" * 100 + "… (150 characters)"


@pytest.mark.parametrize(
    ("doc", "kind", "pointer", "limit"),
    [
        ({"a": [[[[1]]]]}, "structure", "/a/0/0/0", "max_json_depth"),
        ({"a": {str(i): 0 for i in range(20)}}, "structure", "/a", "max_object_keys"),
        (
            {"a": [{str(i): 0 for i in range(10)} for _ in range(11)]},
            "structure",
            "",
            "max_json_keys",
        ),
        ({"a": {"k" * 40: 1}}, "structure", "/a", "max_key_chars"),
        ({"a": ["s" * 70]}, "value", "/a/0", "max_string_chars"),
        ({"a": {"b": 2**53 + 1}}, "value", "/a/b", "max_safe_integer"),
        ({"a": [-(2**53) - 1]}, "value", "/a/0", "max_safe_integer"),
    ],
)
def test_structure_limits(doc: Any, kind: str, pointer: str, limit: str) -> None:
    limits = StructureLimits(
        max_depth=4, max_keys=100, max_object_keys=16, max_key_chars=32, max_string_chars=64
    )
    with pytest.raises(StructureError) as info:
        check_structure(doc, limits)
    assert (info.value.kind, info.value.pointer, info.value.limit) == (kind, pointer, limit)


def test_structure_accepts_the_edges_and_real_requests() -> None:
    limits = StructureLimits(max_depth=4, max_object_keys=16, max_key_chars=32)
    check_structure({"a": [[[2**53, -(2**53), True, 1.5e308, None]]]}, limits)
    check_structure(MINIMAL_EXAMPLE)
    check_structure({"x": "[" * 1000})  # brackets in a string are no nesting


def test_structure_check_is_iterative() -> None:
    deep: Any = []
    for _ in range(50_000):
        deep = [deep]
    with pytest.raises(StructureError):
        check_structure({"x": deep})  # no RecursionError


def _numbers(schema: Any, defs: dict[str, Any], path: str, out: list[tuple[str, Any]]) -> None:
    if isinstance(schema, dict):
        if "$ref" in schema:
            name = schema["$ref"].rsplit("/", 1)[1]
            if name not in {p.split(":")[0] for p, _ in out}:
                _numbers(defs[name], defs, name, out)
            return
        if schema.get("type") in ("number", "integer"):
            out.append((path, schema))
        for key, value in schema.items():
            if key in ("not", "examples", "default"):
                continue
            _numbers(value, defs, f"{path}:{key}", out)
    elif isinstance(schema, list):
        for i, item in enumerate(schema):
            _numbers(item, defs, f"{path}:{i}", out)


def test_every_number_of_the_request_schema_has_an_upper_bound() -> None:
    schema = PlanRequest.model_json_schema()
    found: list[tuple[str, Any]] = []
    _numbers(schema, schema["$defs"], "PlanRequest", found)
    assert len(found) > 30
    unbounded = [p for p, s in found if "maximum" not in s and "exclusiveMaximum" not in s]
    assert unbounded == []


def test_rate_limited_log_bounds_a_flood(caplog: pytest.LogCaptureFixture) -> None:
    limiter = RateLimitedLog(interval_s=3600)
    loop = asyncio.new_event_loop()
    try:
        with caplog.at_level(logging.ERROR, logger="service.server"):
            for _ in range(10_000):  # what accept() out of descriptors does, sped up
                limiter.loop_handler(
                    loop,
                    {
                        "message": "socket.accept() out of system resource",
                        "exception": OSError(24, "Too many open files"),
                    },
                )
    finally:
        loop.close()
    records = [r for r in caplog.records if r.name == "service.server"]
    assert len(records) == 1 and records[0].exc_info is not None
    assert limiter._suppressed["loop:socket.accept() out of system resource"] == 9_999
    logger = logging.getLogger("uvicorn.error")
    record = logger.makeRecord("uvicorn.error", logging.WARNING, "x", 1, "Invalid", (), None)
    assert limiter.filter(record) and not limiter.filter(record)


def test_settings_document_the_edge_limits() -> None:
    s = Settings()
    assert (s.max_json_depth, s.max_object_keys, s.max_json_keys) == (64, 256, 100_000)
    assert (s.max_key_chars, s.max_string_chars) == (256, 4096)
    assert s.max_response_bytes == 20_000_000
    assert s.limits_kwargs()["max_response_bytes"] == 20_000_000
    from service.request import RequestLimits

    assert RequestLimits(**s.limits_kwargs()).max_response_bytes == 20_000_000
    assert (s.max_connections, s.header_timeout_s, s.keep_alive_timeout_s) == (512, 10.0, 5)


def test_unknown_members_list_the_allowed_ones_once() -> None:
    from planner_core import MissionValidationError
    from service.request import parse_request

    doc = json.loads(json.dumps(MINIMAL_EXAMPLE))
    doc["options"] = {f"bogus{i}": 1 for i in range(5)}
    doc["options"]["x" * 5000] = 1
    with pytest.raises(MissionValidationError) as info:
        parse_request(doc)
    details = [e.detail for e in info.value.errors]
    assert len(details) == 6
    assert sum("allowed: routes" in d for d in details) == 1
    assert all(len(d) < 500 for d in details), max(map(len, details))
    assert any("(5008 characters)" in d for d in details)  # options.<key>, cut


def test_the_cli_applies_the_structural_limits_too(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from service.cli import EXIT_INVALID, main

    path = tmp_path / "deep.json"
    path.write_text('{"x": ' + "[" * 70 + "]" * 70 + "}")
    assert main(["plan", str(path)]) == EXIT_INVALID
    assert "nested more than 64 levels" in capsys.readouterr().err
