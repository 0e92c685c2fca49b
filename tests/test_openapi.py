"""The committed OpenAPI document matches the app and documents the whole contract."""

from __future__ import annotations

import json
import pathlib
from typing import Any

import pytest

from service.devtools.openapi_export import render
from service.http.app import create_app
from service.settings import Settings

ROOT = pathlib.Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "openapi" / "openapi.json"


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return create_app(Settings(), start_pool=False).openapi()


def test_committed_document_has_not_drifted(doc: dict[str, Any]) -> None:
    committed = json.loads(COMMITTED.read_text())
    assert committed == doc, "openapi/openapi.json is stale: run `make openapi`"
    assert COMMITTED.read_text() == render(doc)


def test_stable_operation_ids(doc: dict[str, Any]) -> None:
    ids = {
        (path, method): op["operationId"]
        for path, item in doc["paths"].items()
        for method, op in item.items()
    }
    assert ids == {
        ("/v1/plans", "post"): "createPlan",
        ("/healthz", "get"): "getHealth",
        ("/readyz", "get"): "getReadiness",
        ("/metrics", "get"): "getMetrics",
    }


def test_every_plan_status_is_documented_with_the_problem_schema(doc: dict[str, Any]) -> None:
    responses = doc["paths"]["/v1/plans"]["post"]["responses"]
    assert set(responses) == {"200", "400", "401", "403", "408", "413", "415", "422", "500", "503"}
    problem_only = {
        "application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}
    }
    for code, response in responses.items():
        if code == "200":
            content = response["content"]
            assert content["application/geo+json"] == {
                "schema": {"$ref": "#/components/schemas/PlanResponse"}
            }
            # every rendering the server can send is documented (schemathesis found KML missing)
            assert set(content) == {
                "application/geo+json",
                "application/json",
                "application/gpx+xml",
                "application/vnd.google-earth.kml+xml",
                "image/svg+xml",
            }
        elif code == "422":  # problem+json, or the svg picture of a failed plan
            assert response["content"] == {
                **problem_only,
                "image/svg+xml": {"schema": {"type": "string"}},
            }
            assert "X-Problem-Type" in response["headers"]
        else:
            assert response["content"] == problem_only
    assert "Retry-After" in responses["503"]["headers"]
    for slug in ("invalid-request", "no-feasible-route", "compute-budget-exceeded"):
        assert f"urn:uav-mission-planner:problem:{slug}" in responses["422"]["description"]
    problem = doc["components"]["schemas"]["Problem"]
    assert {"type", "title", "status", "detail", "errors"} <= set(problem["required"]) | {"errors"}


def _refs(node: Any) -> list[str]:
    if isinstance(node, dict):
        found = [node["$ref"]] if isinstance(node.get("$ref"), str) else []
        return found + [r for v in node.values() for r in _refs(v)]
    if isinstance(node, list):
        return [r for v in node for r in _refs(v)]
    return []


def test_request_body_is_the_plan_request_schema_and_all_refs_resolve(
    doc: dict[str, Any],
) -> None:
    body = doc["paths"]["/v1/plans"]["post"]["requestBody"]
    assert body["required"] is True
    assert set(body["content"]) == {"application/json", "application/geo+json"}
    for media in body["content"].values():
        assert media["schema"] == {"$ref": "#/components/schemas/PlanRequest"}
    from service.schemas.request import PlanRequest

    assert doc["components"]["schemas"]["PlanRequest"]["properties"].keys() == (
        PlanRequest.model_json_schema()["properties"].keys()
    )
    for ref in _refs(doc):
        parts = ref.removeprefix("#/").split("/")
        node: Any = doc
        for part in parts:
            assert part in node, f"dangling $ref {ref}"
            node = node[part]
    assert "$defs" not in json.dumps(doc)


def test_paper_example_is_attached_and_valid(doc: dict[str, Any]) -> None:
    from service.schemas.request import PlanRequest

    media = doc["paths"]["/v1/plans"]["post"]["requestBody"]["content"]["application/json"]
    assert media["examples"]["paper_scenario"]["$ref"] == "#/components/examples/paper_scenario"
    example = doc["components"]["examples"]["paper_scenario"]["value"]
    example_file = ROOT / "examples" / "paper_scenario.json"
    assert example == json.loads(example_file.read_text())
    PlanRequest.model_validate_json(json.dumps(example))
