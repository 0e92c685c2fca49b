"""Pydantic validation errors as :class:`~planner_core.FieldError` s about the original document.

A pydantic ``loc`` is already a path, but through the models: it carries union tags (the
feature's role tag, the geometry type, ``int``/``constrained-str`` members) that are not in
the document. :func:`field_errors` maps each ``loc`` onto the document, then formats a
message the way a user reads it (``mission.features[3].properties.radius_m must be > 0, got
-5``) with the formatter that :data:`FORMATTERS` names for the pydantic error type.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from planner_core.errors import FieldError, FieldPath

from ..schemas import request as rq
from .pointers import child, dotted, value_at
from .structure import clip

__all__ = ["FORMATTERS", "field_errors"]

_FEATURES = ("mission", "features")
_ALLOWED = "; allowed: "
_FEATURE_TAGS = frozenset({"start", "end", "nogo-polygon", "nogo-circle", "aoi", "waypoint"})
_GEOMETRY_TAGS = frozenset({"Polygon", "MultiPolygon"})
_ALLOWED_GEOMETRY = {
    "start": "Point",
    "end": "Point",
    "nogo": "Polygon, MultiPolygon or Point (a circle with properties.radius_m)",
    "aoi": "Point (with properties.radius_m)",
    "waypoint": "Point",
}
_KIND_TEXT = {
    "position": "a position must be [lon, lat] or [lon, lat, altitude]",
    "ring": "a linear ring needs at least 4 positions, the last equal to the first",
    "polygon": "a polygon needs a shell ring (then optional holes)",
    "multipolygon": "a MultiPolygon needs at least one polygon",
}
_PROPERTIES_MODELS: dict[str, type[BaseModel]] = {
    "start": rq.StartProperties,
    "end": rq.EndProperties,
    "nogo-polygon": rq.NogoPolygonProperties,
    "nogo-circle": rq.NogoCircleProperties,
    "aoi": rq.AoiProperties,
    "waypoint": rq.WaypointProperties,
}
_MEMBER_MODELS: dict[FieldPath, type[BaseModel]] = {
    (): rq.PlanRequest,
    ("vehicle",): rq.VehicleModel,
    ("weights",): rq.WeightsModel,
    ("options",): rq.OptionsModel,
    ("mission",): rq.FeatureCollection,
}


# --------------------------------------------------------------------------- loc -> document


def _in_feature(parts: list[str | int]) -> bool:
    return len(parts) == 3 and tuple(parts[:2]) == _FEATURES


def _in_geometry(parts: list[str | int]) -> bool:
    return len(parts) == 4 and tuple(parts[:2]) == _FEATURES and parts[3] == "geometry"


def document_path(doc: object, loc: tuple[str | int, ...], missing: bool) -> FieldPath:
    """Map a pydantic ``loc`` onto the original document, dropping union tags."""
    parts: list[str | int] = []
    node: object = doc
    for n, elem in enumerate(loc):
        if _in_feature(parts) and elem in _FEATURE_TAGS:
            continue
        if _in_geometry(parts) and elem in _GEOMETRY_TAGS:
            continue
        ok, member = child(node, elem)
        if ok:
            parts.append(elem)
            node = member
        elif missing and n == len(loc) - 1:
            parts.append(elem)
        # else: a union member tag (e.g. "int", "constrained-str"): not part of the document
    return tuple(parts)


# --------------------------------------------------------------------------- wording


def _num(value: object) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**40:
        return f"an integer of {len(str(abs(value)))} digits"
    return clip(repr(value) if isinstance(value, float) else str(value), 40)


def _json_kind(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return f"the number {_num(value)}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {shown!r}"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _feature_role(doc: object, index: int) -> str | None:
    role = value_at(doc, (*_FEATURES, index, "properties", "role"))
    return role if isinstance(role, str) else None


def _allowed_members(doc: object, parts: FieldPath) -> list[str] | None:
    """The member names the model at ``parts`` allows (for "not a known member")."""
    model = _MEMBER_MODELS.get(parts)
    if model is None and len(parts) >= 3 and parts[:2] == _FEATURES:
        tag = rq.feature_tag(value_at(doc, parts[:3]))
        if len(parts) == 3:
            model = rq.StartFeature
        elif parts[3:] == ("properties",) and tag is not None:
            model = _PROPERTIES_MODELS[tag]
        elif parts[3:] == ("geometry",):
            model = rq.PointGeometry
    return None if model is None else list(model.model_fields)


def _coordinate_kind(doc: object, parts: FieldPath) -> str | None:
    """``position``, ``ring``, ``polygon`` or ``rings`` for a place inside coordinates."""
    if len(parts) < 5 or parts[:2] != _FEATURES or parts[3:5] != ("geometry", "coordinates"):
        return None
    depth = len(parts) - 5
    kind = value_at(doc, (*parts[:4], "type"))
    levels = {
        "Point": ["position"],
        "Polygon": ["polygon", "ring", "position"],
        "MultiPolygon": ["multipolygon", "polygon", "ring", "position"],
    }.get(kind if isinstance(kind, str) else "", [])
    if depth < len(levels):
        return levels[depth]
    if depth == len(levels):
        return "coordinate"
    return None


# --------------------------------------------------------------------------- formatters


@dataclass(frozen=True, slots=True)
class PydanticError:
    """One pydantic error placed in the document: what a formatter reads."""

    kind: str
    ctx: Mapping[str, Any]
    got: object
    msg: str | None  # pydantic's own message (None: it gave none)
    doc: object
    field: FieldPath

    @property
    def path(self) -> str:
        """The field as people read it (``mission.features[3].id``), long names clipped."""
        return clip(dotted(self.field), 200)


#: A formatter returns the field the message is about (usually ``err.field``) and the message.
Formatter = Callable[[PydanticError], tuple[FieldPath, str]]


def _missing(err: PydanticError) -> tuple[FieldPath, str]:
    return err.field, f"{err.path} is required"


def _extra_forbidden(err: PydanticError) -> tuple[FieldPath, str]:
    parent, tail = err.field[:-1], (err.field[-1] if err.field else None)
    if tail == "crs" and parent == ("mission",):
        return err.field, (
            f"{err.path} is not allowed: RFC 7946 GeoJSON is always WGS84 [lon, lat]; "
            "remove the crs member"
        )
    if tail == "format" and parent == ("options",):
        return err.field, (
            f"{err.path} is not an option: choose the output format with the format query "
            "parameter (HTTP) or --format (CLI)"
        )
    allowed = _allowed_members(err.doc, parent)
    where = clip(dotted(parent), 200) if parent else "the request"
    what = "property" if parent and parent[-1] == "properties" else "member"
    msg = f"{err.path} is not a known {what} of {where}"
    if parent[-1:] == ("properties",) and isinstance(parent[2], int):
        role = _feature_role(err.doc, parent[2])
        msg = f"{err.path} is not a known property of a feature with role {role!r}"
        if role == "nogo" and tail == "radius_m":
            msg += " with a polygon geometry (radius_m is for a Point circle)"
    if allowed:
        msg += f"{_ALLOWED}{', '.join(allowed)}"
    return err.field, msg


def _feature_role_error(err: PydanticError) -> tuple[FieldPath, str]:
    path, feature = err.path, value_at(err.doc, err.field)
    if not isinstance(feature, dict):
        return err.field, f"{path} must be a GeoJSON Feature object, got {_json_kind(feature)}"
    props = feature.get("properties")
    if not isinstance(props, dict):
        if "properties" not in feature:
            return (*err.field, "properties"), f"{path}.properties is required (with a role)"
        return (*err.field, "properties"), (
            f"{path}.properties must be an object with a role, got {_json_kind(props)}"
        )
    roles = ", ".join(rq.ROLES)
    if "role" not in props:
        return (*err.field, "properties", "role"), (
            f"{path}.properties.role is required: one of {roles}"
        )
    return (*err.field, "properties", "role"), (
        f"{path}.properties.role must be one of {roles}, got {_json_kind(props['role'])}"
    )


def _disallowed_geometry(doc: object, field: FieldPath) -> tuple[FieldPath, str]:
    """``field`` is a feature's ``geometry.type`` whose value the feature's role forbids."""
    role = _feature_role(doc, int(field[2])) or "?"
    return field, (
        f"{dotted(field)} {value_at(doc, field)!r} is not allowed for a feature with role "
        f"{role!r}; use {_ALLOWED_GEOMETRY.get(role, 'Point')}"
    )


def _geometry_type(err: PydanticError) -> tuple[FieldPath, str]:
    return _disallowed_geometry(err.doc, (*err.field, "type"))


def _literal_error(err: PydanticError) -> tuple[FieldPath, str]:
    if len(err.field) == 5 and err.field[3:] == ("geometry", "type"):
        return _disallowed_geometry(err.doc, err.field)
    return err.field, f"{err.path} must be {err.ctx.get('expected')}, got {_json_kind(err.got)}"


def _bound(op: str, key: str) -> Formatter:
    def fmt(err: PydanticError) -> tuple[FieldPath, str]:
        return err.field, f"{err.path} must be {op} {_num(err.ctx.get(key))}, got {_num(err.got)}"

    return fmt


def _multiple_of(err: PydanticError) -> tuple[FieldPath, str]:
    step = err.ctx.get("multiple_of")
    rule = "even" if step == 2 else f"a multiple of {_num(step)}"
    return err.field, f"{err.path} must be {rule}, got {_num(err.got)}"


def _must_be(what: str) -> Formatter:
    def fmt(err: PydanticError) -> tuple[FieldPath, str]:
        return err.field, f"{err.path} must be {what}, got {_json_kind(err.got)}"

    return fmt


def _not_an_array(err: PydanticError) -> tuple[FieldPath, str]:
    coord = _coordinate_kind(err.doc, err.field)
    hint = f" ({_KIND_TEXT[coord]})" if coord in _KIND_TEXT else ""
    return err.field, f"{err.path} must be an array{hint}, got {_json_kind(err.got)}"


def _length(err: PydanticError) -> tuple[FieldPath, str]:
    coord = _coordinate_kind(err.doc, err.field)
    size = err.ctx.get("actual_length")
    if coord in _KIND_TEXT:
        return err.field, f"{err.path}: {_KIND_TEXT[coord]}, got {size} items"
    if err.kind == "too_short":
        least = err.ctx.get("min_length")
        return err.field, f"{err.path} must have at least {least} items, got {size}"
    most = err.ctx.get("max_length")
    return err.field, f"{err.path} must have at most {most} items, got {size}"


def _value_error(err: PydanticError) -> tuple[FieldPath, str]:
    text = (err.msg or "").removeprefix("Value error, ")
    return err.field, f"{err.path}: {text}"


def _fallback(err: PydanticError) -> tuple[FieldPath, str]:
    return err.field, f"{err.path}: {'is invalid' if err.msg is None else err.msg}"


#: Pydantic error type -> formatter; any other type gets pydantic's own message.
FORMATTERS: dict[str, Formatter] = {
    "missing": _missing,
    "extra_forbidden": _extra_forbidden,
    "feature_role": _feature_role_error,
    "geometry_type": _geometry_type,
    "literal_error": _literal_error,
    "greater_than": _bound(">", "gt"),
    "greater_than_equal": _bound(">=", "ge"),
    "less_than": _bound("<", "lt"),
    "less_than_equal": _bound("<=", "le"),
    "multiple_of": _multiple_of,
    "finite_number": _must_be("a finite number"),
    "float_type": _must_be("a number"),
    "float_parsing": _must_be("a number"),
    "int_type": _must_be("an integer"),
    "int_parsing": _must_be("an integer"),
    "int_from_float": _must_be("an integer"),
    "string_type": _must_be("a string"),
    "model_type": _must_be("an object"),
    "model_attributes_type": _must_be("an object"),
    "dict_type": _must_be("an object"),
    "list_type": _not_an_array,
    "tuple_type": _not_an_array,
    "too_short": _length,
    "too_long": _length,
    "value_error": _value_error,
}


# --------------------------------------------------------------------------- conversion


def _placed(raw: Any, doc: object, prefix: FieldPath = ()) -> PydanticError:
    kind = str(raw["type"])
    return PydanticError(
        kind=kind,
        ctx=raw.get("ctx") or {},
        got=raw.get("input"),
        msg=None if raw.get("msg") is None else str(raw["msg"]),
        doc=doc,
        field=document_path(doc, (*prefix, *raw["loc"]), kind == "missing"),
    )


def _below_bad_geometry(field: FieldPath, bad_geometries: set[FieldPath]) -> bool:
    """Whether ``field`` lies inside a geometry whose type is wrong (and is not the type)."""
    return field[-1:] != ("type",) and any(
        len(field) > len(g) and field[: len(g)] == g for g in bad_geometries
    )


def field_errors(exc: ValidationError, doc: object, *, prefix: FieldPath = ()) -> list[FieldError]:
    """One :class:`FieldError` per place, in document order of first appearance.

    ``prefix``: where in ``doc`` the validated value sits (a model run on a part of it).
    """
    found: dict[FieldPath, str] = {}
    listed_allowed: set[FieldPath] = set()  # objects whose allowed members were listed once
    for raw in exc.errors(include_url=False):
        err = _placed(raw, doc, prefix)
        field, msg = FORMATTERS.get(err.kind, _fallback)(err)
        if err.kind == "extra_forbidden" and _ALLOWED in msg:
            if field[:-1] in listed_allowed:
                msg = msg.split(_ALLOWED, 1)[0] + " (allowed members: see the first entry)"
            listed_allowed.add(field[:-1])
        if field not in found:
            found[field] = msg
        elif field[-1:] == ("id",):  # every member of the id union failed: one message
            got = _json_kind(value_at(doc, field))
            found[field] = f"{dotted(field)} must be a non-empty string or an integer, got {got}"
    # A wrong geometry type makes every error below that geometry noise: keep only the type.
    bad_geometries = {f[:-1] for f in found if f[3:] == ("geometry", "type")}
    return [
        FieldError(field, msg)
        for field, msg in found.items()
        if not _below_bad_geometry(field, bad_geometries)
    ]
