"""The OpenAPI document: FastAPI's, completed with what FastAPI cannot see.

The plan body is read by hand (size and strict-JSON guards), so its schema is injected from
:class:`service.schemas.request.PlanRequest`; every error answer is declared as
``application/problem+json``; the API-key schemes are added to every operation but the probes.
"""

from __future__ import annotations

import copy
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from ..formats import MEDIA_TYPES
from ..schemas.request import PlanRequest, paper_example
from .dependencies import ACCEPTED_MEDIA_TYPES
from .middleware.security import OPEN_PATHS, SECURITY_REQUIREMENT, SECURITY_SCHEMES
from .problems import PROBLEM_MEDIA_TYPE, PROBLEM_TYPES

__all__ = ["build_openapi"]


def _schema_ref(name: str) -> dict[str, str]:
    return {"$ref": f"#/components/schemas/{name}"}


def build_openapi(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document: FastAPI's, plus the hand-read request body and problem types.

    The plan body is read by hand (for the 413/400 guards), so its schema is injected from
    ``service.schemas.request.PlanRequest`` with its ``$defs`` moved into components; error
    responses are declared as ``application/problem+json``.
    """
    doc = get_openapi(
        title=app.title,
        version=app.version,
        description=app.description,
        routes=app.routes,
    )
    doc.setdefault("components", {}).setdefault("schemas", {})
    plan_op = doc["paths"]["/v1/plans"]["post"]
    _add_plan_body(doc, plan_op)
    for path_item in doc["paths"].values():
        for op in path_item.values():
            for code, response in op.get("responses", {}).items():
                if code.isdigit() and int(code) >= 400:
                    response["content"] = {PROBLEM_MEDIA_TYPE: {"schema": _schema_ref("Problem")}}
    _add_plan_answers(plan_op)
    _add_security(doc)
    return doc


def _add_plan_body(doc: dict[str, Any], plan_op: dict[str, Any]) -> None:
    """The request body of ``POST /v1/plans``: the PlanRequest schema and the paper example."""
    schemas = doc["components"]["schemas"]
    body_schema = PlanRequest.model_json_schema(ref_template="#/components/schemas/{model}")
    for name, sub in body_schema.pop("$defs", {}).items():
        schemas[name] = sub
    body_schema.pop("examples", None)
    schemas["PlanRequest"] = body_schema
    try:
        example: Any = paper_example()
    except (OSError, ValueError):
        example = None
    media: dict[str, Any] = {"schema": _schema_ref("PlanRequest")}
    if example is not None:
        doc["components"]["examples"] = {
            "paper_scenario": {
                "summary": "Paper-scale scenario (examples/paper_scenario.json)",
                "value": example,
            }
        }
        media["examples"] = {"paper_scenario": {"$ref": "#/components/examples/paper_scenario"}}
    plan_op["requestBody"] = {
        "required": True,
        "description": "The mission request document (UTF-8 JSON object).",
        "content": {mt: copy.deepcopy(media) for mt in ACCEPTED_MEDIA_TYPES},
    }


def _add_plan_answers(plan_op: dict[str, Any]) -> None:
    """The rendered formats of a 200, and the svg failure picture of a 422."""
    text = {"schema": {"type": "string"}}
    plan_op["responses"]["200"]["content"] = {
        MEDIA_TYPES["geojson"]: {"schema": _schema_ref("PlanResponse")},
        MEDIA_TYPES["qgc-plan"]: {
            "schema": {"type": "object", "description": "QGroundControl .plan document"}
        },
        **{MEDIA_TYPES[f]: copy.deepcopy(text) for f in ("gpx", "kml", "svg")},
    }
    plan_op["responses"]["200"]["headers"] = {
        "Content-Disposition": {
            "description": "attachment with a file name (formats other than geojson)",
            "schema": {"type": "string"},
        }
    }
    failed = plan_op["responses"]["422"]
    failed["content"][MEDIA_TYPES["svg"]] = copy.deepcopy(text)
    failed["description"] += (
        "\n\nWith `format=svg`, a mission without a route is answered 422 with the picture "
        "(image/svg+xml) and the problem type in X-Problem-Type."
    )
    failed["headers"] = {
        "X-Problem-Type": {
            "description": "the problem type URN of an svg failure picture",
            "schema": {"type": "string"},
        }
    }


def _add_security(doc: dict[str, Any]) -> None:
    """API-key schemes, required on every operation but the probes, with 401/403 answers."""
    doc["components"]["securitySchemes"] = copy.deepcopy(SECURITY_SCHEMES)
    for path, path_item in doc["paths"].items():
        for op in path_item.values():
            if path in OPEN_PATHS:
                op["security"] = []
                continue
            op["security"] = copy.deepcopy(SECURITY_REQUIREMENT)
            responses = op.setdefault("responses", {})
            for code, slug in (("401", "unauthorized"), ("403", "forbidden")):
                kind = PROBLEM_TYPES[slug]
                response: dict[str, Any] = {
                    "description": f"- `{kind.uri}`: {kind.meaning} (only when the server "
                    "has API keys configured)",
                    "content": {PROBLEM_MEDIA_TYPE: {"schema": _schema_ref("Problem")}},
                }
                if code == "401":
                    response["headers"] = {
                        "WWW-Authenticate": {
                            "description": "Bearer challenge",
                            "schema": {"type": "string"},
                        }
                    }
                responses[code] = response
            op["responses"] = dict(sorted(responses.items()))
