"""The OpenAPI document: FastAPI's, completed with what FastAPI cannot see.

The plan body is read by hand (size and strict-JSON guards), so its schema is injected from
:class:`service.schemas.request.PlanRequest`; every error answer is declared as
``application/problem+json``; the API-key schemes are added to every operation but the probes.
Each rendering has its media type: GeoJSON and .plan with their schemas, GPX, KML and SVG as
binary strings; ``POST /v1/plans`` lists them all, each ``POST /v1/plans/{format}`` its own.
"""

from __future__ import annotations

import copy
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from ..formats import FORMATS, MEDIA_TYPES
from ..schemas.jobs import PlanJobBatch
from ..schemas.request import AirspaceConvertRequest, PlanRequest, paper_example
from .dependencies import ACCEPTED_MEDIA_TYPES
from .middleware.security import OPEN_PATHS, SECURITY_REQUIREMENT, SECURITY_SCHEMES
from .problems import PROBLEM_MEDIA_TYPE, PROBLEM_TYPES
from .routers.airspace import CONVERT_PATH
from .routers.jobs import JOBS_PATH
from .routers.plans import FORMAT_PATHS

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
    doc.setdefault("components", {}).setdefault("schemas", {})["QgcPlan"] = copy.deepcopy(
        QGC_PLAN_SCHEMA
    )
    plan_op = doc["paths"]["/v1/plans"]["post"]
    fixed_ops = {fmt: doc["paths"][path]["post"] for fmt, path in FORMAT_PATHS.items()}
    _add_plan_body(doc, plan_op, ACCEPTED_MEDIA_TYPES)
    for op in fixed_ops.values():
        # one request media type too: generators build one body argument per media type
        # (openapi-python-client emits broken code for two of the same schema); the server
        # accepts application/geo+json on these paths as well
        _add_plan_body(doc, op, ACCEPTED_MEDIA_TYPES[:1])
    for path_item in doc["paths"].values():
        for op in path_item.values():
            for code, response in op.get("responses", {}).items():
                if code.isdigit() and int(code) >= 400:
                    response["content"] = {PROBLEM_MEDIA_TYPE: {"schema": _schema_ref("Problem")}}
    _add_convert_body(doc, doc["paths"][CONVERT_PATH]["post"])
    _add_plan_answers(plan_op)
    for fmt, op in fixed_ops.items():
        _add_fixed_format_answer(op, fmt)
    _add_job_body(doc, doc["paths"][JOBS_PATH]["post"])
    _add_job_result_answers(doc["paths"][JOBS_PATH + "/{job_id}/results/{index}"]["get"])
    _add_security(doc)
    return doc


#: The ``.plan`` document (QGroundControl's file format, docs/formats.md): the members the
#: renderer always writes; QGroundControl's own sub-objects are left open.
QGC_PLAN_SCHEMA: dict[str, Any] = {
    "title": "QgcPlan",
    "type": "object",
    "description": "QGroundControl .plan file of one route (docs/formats.md): the route as a "
    "mission of MAVLink items, the no-go zones as an exclusion geofence.",
    "required": ["fileType", "version", "groundStation", "mission", "geoFence", "rallyPoints"],
    "properties": {
        "fileType": {"type": "string", "enum": ["Plan"]},
        "version": {"type": "integer"},
        "groundStation": {"type": "string"},
        "mission": {"type": "object", "additionalProperties": True},
        "geoFence": {"type": "object", "additionalProperties": True},
        "rallyPoints": {"type": "object", "additionalProperties": True},
    },
    "additionalProperties": True,
}

#: The 200 media of each format: JSON with a schema, XML and SVG as (binary) strings -- their
#: encoding is the one their XML declaration names, so clients take them as bytes.
_BYTES = {"schema": {"type": "string", "format": "binary"}}


def _format_media(fmt: str) -> dict[str, Any]:
    if fmt == "geojson":
        return {"schema": _schema_ref("PlanResponse")}
    if fmt == "qgc-plan":
        return {"schema": _schema_ref("QgcPlan")}
    return copy.deepcopy(_BYTES)


_DISPOSITION = {
    "Content-Disposition": {
        "description": "attachment with a file name (formats other than geojson)",
        "schema": {"type": "string"},
    }
}


def _add_fixed_format_answer(op: dict[str, Any], fmt: str) -> None:
    """``POST /v1/plans/{fmt}``: one media type for the 200, problems for the errors."""
    op["responses"]["200"]["content"] = {MEDIA_TYPES[fmt]: _format_media(fmt)}
    if fmt != "geojson":
        op["responses"]["200"]["headers"] = copy.deepcopy(_DISPOSITION)


def _add_plan_body(
    doc: dict[str, Any], plan_op: dict[str, Any], media_types: tuple[str, ...]
) -> None:
    """The request body of a plan operation: the PlanRequest schema and the paper example,
    as each of ``media_types``."""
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
        "description": "The mission request document (UTF-8 JSON object)."
        + ("" if len(media_types) > 1 else " application/geo+json is accepted as well."),
        "content": {mt: copy.deepcopy(media) for mt in media_types},
    }


def _add_convert_body(doc: dict[str, Any], op: dict[str, Any]) -> None:
    """The hand-read body of ``POST /v1/airspace:convert`` (its ``$defs`` are the plan's)."""
    schemas = doc["components"]["schemas"]
    body = AirspaceConvertRequest.model_json_schema(ref_template="#/components/schemas/{model}")
    for name, sub in body.pop("$defs", {}).items():
        schemas.setdefault(name, sub)
    examples = body.pop("examples", [])
    schemas["AirspaceConvertRequest"] = body
    media: dict[str, Any] = {"schema": _schema_ref("AirspaceConvertRequest")}
    if examples:
        media["example"] = examples[0]
    op["requestBody"] = {
        "required": True,
        "description": "Airspace documents (and optionally the flight), UTF-8 JSON.",
        "content": {mt: copy.deepcopy(media) for mt in ACCEPTED_MEDIA_TYPES[:1]},
    }
    op["responses"]["200"]["content"] = {
        "application/geo+json": {"schema": {"type": "object", "additionalProperties": True}}
    }


def _add_plan_answers(plan_op: dict[str, Any]) -> None:
    """The rendered formats of a 200 (``application/json`` too: GeoJSON asked for as JSON),
    and the svg failure picture of a 422."""
    content = {MEDIA_TYPES["geojson"]: _format_media("geojson")}
    content["application/json"] = _format_media("geojson")
    content.update({MEDIA_TYPES[f]: _format_media(f) for f in FORMATS if f != "geojson"})
    plan_op["responses"]["200"]["content"] = content
    plan_op["responses"]["200"]["headers"] = copy.deepcopy(_DISPOSITION)
    failed = plan_op["responses"]["422"]
    failed["content"][MEDIA_TYPES["svg"]] = copy.deepcopy(_BYTES)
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


def _add_job_body(doc: dict[str, Any], op: dict[str, Any]) -> None:
    """``POST /v1/plan-jobs``: one plan request or a batch of them (``PlanJobBatch``)."""
    batch = PlanJobBatch.model_json_schema(ref_template="#/components/schemas/{model}")
    batch.pop("$defs", None)  # PlanRequest and its parts: already in components
    doc["components"]["schemas"]["PlanJobBatch"] = batch
    media: dict[str, Any] = {
        "schema": {"oneOf": [_schema_ref("PlanRequest"), _schema_ref("PlanJobBatch")]}
    }
    examples = doc["components"].get("examples", {})
    if "paper_scenario" in examples:
        sweep = [
            {**examples["paper_scenario"]["value"], "weights": {"length": 1 - w, "aoi": w}}
            for w in (0.0, 0.5, 1.0)
        ]
        media["examples"] = {
            "paper_scenario": {"$ref": "#/components/examples/paper_scenario"},
            "weight_sweep": {
                "summary": "A weight sweep: the paper scenario with three weightings",
                "value": {"requests": sweep},
            },
        }
    op["requestBody"] = {
        "required": True,
        "description": "One plan request (the body of POST /v1/plans) or a batch "
        '`{"requests": [...]}`; every request is validated before the job is stored.',
        "content": {"application/json": media},
    }


def _add_job_result_answers(op: dict[str, Any]) -> None:
    """A job item's result: the formats of ``POST /v1/plans``."""
    content = {MEDIA_TYPES[f]: _format_media(f) for f in FORMATS}
    op["responses"]["200"]["content"] = content
    op["responses"]["200"]["headers"] = copy.deepcopy(_DISPOSITION)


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
