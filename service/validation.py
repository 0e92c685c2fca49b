"""Request document -> :class:`planner_core.Mission`: the one validation path (CLI and HTTP).

:func:`parse_request` runs the pydantic models of :mod:`service.schemas.request`, converts
their errors into RFC 6901 JSON pointers into the *original* document with messages that
name the field the way a user reads it (``mission.features[3].properties.radius_m must be
> 0, got -5``), then checks what a schema cannot: exactly one start and one end, distinct
start and end, unique ids, polygon validity (with shapely's reason), the antimeridian and
the poles, and the server's limits. Every problem found is reported at once as a
:class:`planner_core.MissionValidationError`.

:func:`load_json_strict` is the shared strict JSON reader: duplicate object keys and the
non-standard ``NaN``/``Infinity`` literals are errors, not silently resolved.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from pydantic import BaseModel, ValidationError
from pyproj import Geod

from planner_core.errors import FieldError, MissionValidationError, PlanWarning
from planner_core.mission import (
    AreaOfInterest,
    ManualWaypoint,
    Mission,
    NoGoZone,
    Options,
    Vehicle,
    Weights,
)

from .pointers import dotted, from_pointer
from .schemas import request as rq


def pointer_to_path(pointer: str) -> str:
    """A JSON pointer as a dotted path (``/a/3/b`` -> ``a[3].b``)."""
    return dotted(from_pointer(pointer))


def _field_error(pointer: str, detail: str) -> FieldError:
    return FieldError(from_pointer(pointer), detail)


__all__ = [
    "DEFAULT_LIMITS",
    "RequestBodyError",
    "RequestLimits",
    "load_json_strict",
    "parse_request",
]

_GEOD = Geod(ellps="WGS84")
#: Start and end closer than this (m) are the same point.
_SAME_POINT_M = 0.01
_FEATURE_TAGS = frozenset({"start", "end", "nogo-polygon", "nogo-circle", "aoi", "waypoint"})
_GEOMETRY_TAGS = frozenset({"Polygon", "MultiPolygon"})
_ALLOWED_GEOMETRY = {
    "start": "Point",
    "end": "Point",
    "nogo": "Polygon, MultiPolygon or Point (a circle with properties.radius_m)",
    "aoi": "Point (with properties.radius_m)",
    "waypoint": "Point",
}


class RequestBodyError(ValueError):
    """The request body is not acceptable JSON (encoding, syntax, duplicate keys, NaN)."""


@dataclass(frozen=True, slots=True)
class RequestLimits:
    """Server limits a request must respect (the HTTP layer fills them from its settings).

    Parameters
    ----------
    max_features : int
        Most features in ``mission.features``.
    max_vertices : int
        Most positions over all geometries.
    max_routes : int
        Largest ``options.routes``.
    max_nodes : int
        Cap of ``options.max_nodes`` (also its default when lower than 5000).
    """

    max_features: int = 2000
    max_vertices: int = 100_000
    max_routes: int = 20
    max_nodes: int = 5000


#: The default limits (what the CLI uses).
DEFAULT_LIMITS = RequestLimits()


# --------------------------------------------------------------------------- strict JSON


def _reject_constant(name: str) -> float:
    raise RequestBodyError(f"{name} is not valid JSON: numbers must be finite")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise RequestBodyError(f"number {text} is out of range (it overflows to infinity)")
    return value


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise RequestBodyError(f"duplicate key {key!r} in a JSON object")
        out[key] = value
    return out


def load_json_strict(data: bytes | str) -> object:
    """Parse JSON, rejecting duplicate keys, ``NaN``/``Infinity`` and overflowing numbers.

    Raises
    ------
    RequestBodyError
        With a message naming the problem (and line/column for syntax errors).
    """
    if isinstance(data, bytes | bytearray):
        try:
            text = bytes(data).decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise RequestBodyError(f"request is not UTF-8 encoded: {exc.reason}") from None
    else:
        text = data
    try:
        return json.loads(
            text,
            object_pairs_hook=_no_duplicates,
            parse_constant=_reject_constant,
            parse_float=_finite_float,
        )
    except json.JSONDecodeError as exc:
        raise RequestBodyError(
            f"request is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise RequestBodyError("request is not acceptable JSON: nested too deeply") from None


# --------------------------------------------------------------------------- pointers


def _escape(part: str | int) -> str:
    return str(part).replace("~", "~0").replace("/", "~1")


def _pointer(parts: Iterable[str | int]) -> str:
    return "".join("/" + _escape(p) for p in parts)


def _child(node: object, part: str | int) -> tuple[bool, object]:
    """``(True, node[part])`` when ``part`` names a member or element of ``node``."""
    if isinstance(node, dict) and isinstance(part, str) and part in node:
        return True, node[part]
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return True, node[part]
    return False, None


def _at(doc: object, parts: Sequence[str | int]) -> object:
    node = doc
    for part in parts:
        ok, node = _child(node, part)
        if not ok:
            return None
    return node


def _doc_parts(doc: object, loc: tuple[str | int, ...], missing: bool) -> list[str | int]:
    """Map a pydantic ``loc`` onto the original document, dropping union tags."""
    parts: list[str | int] = []
    node: object = doc
    for n, elem in enumerate(loc):
        last = n == len(loc) - 1
        in_feature = len(parts) == 3 and parts[:2] == ["mission", "features"]
        in_geometry = len(parts) == 4 and parts[:2] == ["mission", "features"]
        if in_feature and elem in _FEATURE_TAGS:
            continue
        if in_geometry and parts[3] == "geometry" and elem in _GEOMETRY_TAGS:
            continue
        ok, child = _child(node, elem)
        if ok:
            parts.append(elem)
            node = child
        elif last and missing:
            parts.append(elem)
        # else: a union member tag (e.g. "int", "constrained-str"): not part of the document
    return parts


# --------------------------------------------------------------------------- messages


def _num(value: object) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value) if isinstance(value, float) else str(value)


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
    role = _at(doc, ["mission", "features", index, "properties", "role"])
    return role if isinstance(role, str) else None


def _allowed_members(doc: object, parts: list[str | int]) -> list[str] | None:
    model: type[BaseModel] | None = None
    if parts == []:
        model = rq.PlanRequest
    elif parts == ["vehicle"]:
        model = rq.VehicleModel
    elif parts == ["weights"]:
        model = rq.WeightsModel
    elif parts == ["options"]:
        model = rq.OptionsModel
    elif parts == ["mission"]:
        model = rq.FeatureCollection
    elif len(parts) >= 3 and parts[:2] == ["mission", "features"]:
        feature = _at(doc, parts[:3])
        tag = rq.feature_tag(feature)
        if len(parts) == 3:
            model = rq.StartFeature
        elif parts[3:] == ["properties"] and tag is not None:
            models: dict[str, type[BaseModel]] = {
                "start": rq.StartProperties,
                "end": rq.EndProperties,
                "nogo-polygon": rq.NogoPolygonProperties,
                "nogo-circle": rq.NogoCircleProperties,
                "aoi": rq.AoiProperties,
                "waypoint": rq.WaypointProperties,
            }
            model = models[tag]
        elif parts[3:] == ["geometry"]:
            model = rq.PointGeometry
    return None if model is None else list(model.model_fields)


def _coordinate_kind(doc: object, parts: list[str | int]) -> str | None:
    """``position``, ``ring``, ``polygon`` or ``rings`` for a place inside coordinates."""
    if (
        len(parts) < 5
        or parts[:2] != ["mission", "features"]
        or parts[3:5]
        != [
            "geometry",
            "coordinates",
        ]
    ):
        return None
    depth = len(parts) - 5
    kind = _at(doc, [*parts[:4], "type"])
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


_KIND_TEXT = {
    "position": "a position must be [lon, lat] or [lon, lat, altitude]",
    "ring": "a linear ring needs at least 4 positions, the last equal to the first",
    "polygon": "a polygon needs a shell ring (then optional holes)",
    "multipolygon": "a MultiPolygon needs at least one polygon",
}


def _message(err: Any, doc: object, parts: list[str | int]) -> tuple[list[str | int], str]:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    got = err.get("input")
    path = pointer_to_path(_pointer(parts))
    tail = parts[-1] if parts else None
    if kind == "missing":
        return parts, f"{path} is required"
    if kind == "extra_forbidden":
        parent = parts[:-1]
        if tail == "crs" and parent == ["mission"]:
            return parts, (
                f"{path} is not allowed: RFC 7946 GeoJSON is always WGS84 [lon, lat]; "
                "remove the crs member"
            )
        if tail == "format" and parent == ["options"]:
            return parts, (
                f"{path} is not an option: choose the output format with the format query "
                "parameter (HTTP) or --format (CLI)"
            )
        allowed = _allowed_members(doc, parent)
        where = pointer_to_path(_pointer(parent)) if parent else "the request"
        what = "property" if parent and parent[-1] == "properties" else "member"
        msg = f"{path} is not a known {what} of {where}"
        if parent[-1:] == ["properties"] and isinstance(parent[2], int):
            role = _feature_role(doc, parent[2])
            msg = f"{path} is not a known property of a feature with role {role!r}"
            if role == "nogo" and tail == "radius_m":
                msg += " with a polygon geometry (radius_m is for a Point circle)"
        if allowed:
            msg += f"; allowed: {', '.join(allowed)}"
        return parts, msg
    if kind == "feature_role":
        feature = _at(doc, parts)
        if not isinstance(feature, dict):
            return parts, f"{path} must be a GeoJSON Feature object, got {_json_kind(feature)}"
        props = feature.get("properties")
        if not isinstance(props, dict):
            if "properties" not in feature:
                return [*parts, "properties"], f"{path}.properties is required (with a role)"
            return [*parts, "properties"], (
                f"{path}.properties must be an object with a role, got {_json_kind(props)}"
            )
        roles = ", ".join(rq.ROLES)
        if "role" not in props:
            return [*parts, "properties", "role"], (
                f"{path}.properties.role is required: one of {roles}"
            )
        return [*parts, "properties", "role"], (
            f"{path}.properties.role must be one of {roles}, got {_json_kind(props['role'])}"
        )
    if kind == "geometry_type" or (
        kind == "literal_error" and len(parts) == 5 and parts[3:] == ["geometry", "type"]
    ):
        if kind == "geometry_type":
            parts = [*parts, "type"]
            path = pointer_to_path(_pointer(parts))
        gtype = _at(doc, parts)
        role = _feature_role(doc, int(parts[2])) or "?"
        return parts, (
            f"{path} {gtype!r} is not allowed for a feature with role {role!r}; "
            f"use {_ALLOWED_GEOMETRY.get(role, 'Point')}"
        )
    if kind == "literal_error":
        return parts, f"{path} must be {ctx.get('expected')}, got {_json_kind(got)}"
    bounds = {
        "greater_than": (">", "gt"),
        "greater_than_equal": (">=", "ge"),
        "less_than": ("<", "lt"),
        "less_than_equal": ("<=", "le"),
    }
    if kind in bounds:
        op, key = bounds[kind]
        return parts, f"{path} must be {op} {_num(ctx.get(key))}, got {_num(got)}"
    if kind == "multiple_of":
        step = ctx.get("multiple_of")
        rule = "even" if step == 2 else f"a multiple of {_num(step)}"
        return parts, f"{path} must be {rule}, got {_num(got)}"
    if kind == "finite_number":
        return parts, f"{path} must be a finite number, got {_json_kind(got)}"
    if kind in ("float_type", "float_parsing"):
        return parts, f"{path} must be a number, got {_json_kind(got)}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return parts, f"{path} must be an integer, got {_json_kind(got)}"
    if kind == "string_type":
        return parts, f"{path} must be a string, got {_json_kind(got)}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return parts, f"{path} must be an object, got {_json_kind(got)}"
    if kind in ("list_type", "tuple_type"):
        coord = _coordinate_kind(doc, parts)
        hint = f" ({_KIND_TEXT[coord]})" if coord in _KIND_TEXT else ""
        return parts, f"{path} must be an array{hint}, got {_json_kind(got)}"
    if kind in ("too_short", "too_long"):
        coord = _coordinate_kind(doc, parts)
        size = ctx.get("actual_length")
        if coord in _KIND_TEXT:
            return parts, f"{path}: {_KIND_TEXT[coord]}, got {size} items"
        if kind == "too_short":
            return parts, f"{path} must have at least {ctx.get('min_length')} items, got {size}"
        return parts, f"{path} must have at most {ctx.get('max_length')} items, got {size}"
    if kind == "value_error":
        text = str(err.get("msg", "")).removeprefix("Value error, ")
        return parts, f"{path}: {text}"
    return parts, f"{path}: {err.get('msg', 'is invalid')}"


def _convert(exc: ValidationError, doc: object) -> list[FieldError]:
    """One :class:`FieldError` per place, in document order of first appearance."""
    found: dict[str, tuple[list[str | int], str, str]] = {}
    for err in exc.errors(include_url=False):
        parts = _doc_parts(doc, tuple(err["loc"]), err["type"] == "missing")
        parts, msg = _message(err, doc, parts)
        ptr = _pointer(parts)
        if ptr in found:
            if parts and parts[-1] == "id":
                path = pointer_to_path(ptr)
                got = _json_kind(_at(doc, parts))
                found[ptr] = (
                    parts,
                    f"{path} must be a non-empty string or an integer, got {got}",
                    err["type"],
                )
            continue
        found[ptr] = (parts, msg, err["type"])
    # A wrong geometry type makes every error below that geometry noise: keep only the type.
    bad_types = {_pointer(p[:-1]) for p, _, _ in found.values() if p[3:] == ["geometry", "type"]}
    out = []
    for ptr, (_, msg, _) in found.items():
        if any(ptr.startswith(g + "/") and not ptr.endswith("/type") for g in bad_types):
            continue
        out.append(_field_error(ptr, msg))
    return out


# --------------------------------------------------------------------------- limits


def _count_positions(geometry: object) -> int:
    """Positions in a raw geometry (leaf arrays of ``coordinates``), O(size), no recursion."""
    if not isinstance(geometry, dict):
        return 0
    stack: list[tuple[object, int]] = [(geometry.get("coordinates"), 0)]
    count = 0
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, list) or depth > 4:
            continue
        if node and isinstance(node[0], list):
            stack.extend((child, depth + 1) for child in node)
        else:
            count += 1
    return count


def _check_size(doc: object, limits: RequestLimits) -> list[FieldError]:
    features = _at(doc, ["mission", "features"])
    if not isinstance(features, list):
        return []
    if len(features) > limits.max_features:
        return [
            _field_error(
                "/mission/features",
                f"mission.features has {len(features)} features; the limit is "
                f"{limits.max_features}",
            )
        ]
    total = sum(_count_positions(f.get("geometry")) for f in features if isinstance(f, dict))
    if total > limits.max_vertices:
        return [
            _field_error(
                "/mission/features",
                f"mission.features have {total} positions in total; the limit is "
                f"{limits.max_vertices} (simplify the no-go polygons)",
            )
        ]
    return []


# --------------------------------------------------------------------------- geometry


def _wrap(lon: float) -> float:
    return (lon + 180.0) % 360.0 - 180.0


def _unwrap_ring(ring: NDArray[np.float64], ref_lon: float) -> NDArray[np.float64]:
    """Longitudes made continuous (steps in (-180, 180]) starting within 180 of ``ref_lon``."""
    lon = ring[:, 0]
    steps = (np.diff(lon) + 180.0) % 360.0 - 180.0
    first = ref_lon + _wrap(float(lon[0]) - ref_lon)
    continuous = first + np.concatenate(([0.0], np.cumsum(steps)))
    # Shift each original longitude by a whole number of turns, so values stay exact
    # (a closed ring stays exactly closed unless it really winds around a pole).
    out = ring.copy()
    out[:, 0] = lon + 360.0 * np.round((continuous - lon) / 360.0)
    return out


_REASON = re.compile(r"^(?P<what>.*?)\[(?P<x>\S+) (?P<y>\S+)\]$")


def _pretty_reason(reason: str) -> str:
    match = _REASON.match(reason)
    if not match:
        return reason
    try:
        x, y = _wrap(float(match["x"])), float(match["y"])
    except ValueError:
        return reason
    return f"{match['what'].strip().lower()} near [{x:.6g}, {y:.6g}]"


def _check_polygon(rings: list[NDArray[np.float64]], base: list[str | int]) -> list[FieldError]:
    """Validate one polygon (shell + holes) given as original ``(n, 2)`` lon/lat arrays."""
    errors: list[FieldError] = []
    where = pointer_to_path(_pointer(base))
    for r, ring in enumerate(rings):
        if np.all(ring == ring[0]):
            ptr = _pointer([*base, r])
            errors.append(_field_error(ptr, f"{pointer_to_path(ptr)}: all vertices are equal"))
    if errors:
        return errors
    ref = float(rings[0][0, 0])
    unwrapped = [_unwrap_ring(ring, ref) for ring in rings]
    for r, ring in enumerate(unwrapped):
        if ring[-1, 0] != ring[0, 0]:
            pole = "north" if float(np.mean(ring[:, 1])) > 0 else "south"
            ptr = _pointer([*base, r])
            errors.append(
                _field_error(
                    ptr,
                    f"{pointer_to_path(ptr)} encircles the {pole} pole; polygons containing a "
                    "pole are not supported",
                )
            )
    if errors:
        return errors
    span = float(unwrapped[0][:, 0].max() - unwrapped[0][:, 0].min())
    if span > 180.0:
        return [
            _field_error(
                _pointer(base),
                f"{where} spans {span:.6g} deg of longitude; a zone may span at most 180 deg "
                "(split it into several features)",
            )
        ]
    polygon = shapely.Polygon(unwrapped[0], unwrapped[1:])
    reason = shapely.is_valid_reason(polygon)
    if reason != "Valid Geometry":
        return [
            _field_error(
                _pointer(base), f"{where} is not a valid polygon: {_pretty_reason(reason)}"
            )
        ]
    if polygon.area <= 0.0:
        return [_field_error(_pointer(base), f"{where} is not a valid polygon: it has zero area")]
    return errors


def _ring_array(ring: list[list[float]]) -> NDArray[np.float64]:
    return np.array([p[:2] for p in ring], dtype=np.float64)


# --------------------------------------------------------------------------- parse


def _has_altitude(geometry: BaseModel) -> bool:
    coords: Any = getattr(geometry, "coordinates", None)
    stack = [coords]
    while stack:
        node = stack.pop()
        if node and isinstance(node[0], list):
            stack.extend(node)
        elif node is not None and len(node) > 2:
            return True
    return False


def _feature_id(feature: Any, base: list[str | int]) -> tuple[str | None, str, FieldError | None]:
    fid, pid = feature.id, feature.properties.id
    if fid is not None and pid is not None and str(fid) != str(pid):
        ptr = _pointer([*base, "properties", "id"])
        return (
            None,
            ptr,
            _field_error(
                ptr,
                f"{pointer_to_path(ptr)} {pid!r} contradicts the Feature id {fid!r}; "
                "give one id or the same in both",
            ),
        )
    if fid is not None:
        return str(fid), _pointer([*base, "id"]), None
    if pid is not None:
        return str(pid), _pointer([*base, "properties", "id"]), None
    return None, _pointer(base), None


def parse_request(doc: object, *, limits: RequestLimits = DEFAULT_LIMITS) -> Mission:
    """Validate a request document and build the :class:`~planner_core.Mission`.

    Parameters
    ----------
    doc : object
        The decoded JSON request (see :func:`load_json_strict`).
    limits : RequestLimits
        Server limits (features, vertices, routes, nodes).

    Raises
    ------
    MissionValidationError
        Listing every problem found, each with a JSON pointer into ``doc``.
    """
    size_errors = _check_size(doc, limits)
    if size_errors:
        raise MissionValidationError(size_errors)
    try:
        model = rq.PlanRequest.model_validate(doc)
    except ValidationError as exc:
        raise MissionValidationError(_convert(exc, doc)) from None
    return _build(model, limits)


def _build(model: rq.PlanRequest, limits: RequestLimits) -> Mission:
    errors: list[FieldError] = []
    warnings: list[tuple[str, str, str]] = []
    starts: list[tuple[int, rq.StartFeature]] = []
    ends: list[tuple[int, rq.EndFeature]] = []
    zones: list[NoGoZone] = []
    aois: list[AreaOfInterest] = []
    waypoints: list[ManualWaypoint] = []
    seen_ids: dict[str, str] = {}
    counters: dict[str, int] = {}
    with_altitude: list[int] = []

    for i, feature in enumerate(model.mission.features):
        base: list[str | int] = ["mission", "features", i]
        pointer = _pointer(base)
        role = feature.properties.role
        counters[role] = counters.get(role, 0) + 1
        if _has_altitude(feature.geometry):
            with_altitude.append(i)
        explicit, id_ptr, id_error = _feature_id(feature, base)
        if id_error is not None:
            errors.append(id_error)
        ident = explicit if explicit is not None else f"{role}-{counters[role]}"
        if ident in seen_ids:
            first = pointer_to_path(seen_ids[ident])
            how = "" if explicit is not None else " (the default id of this feature)"
            errors.append(
                _field_error(
                    id_ptr,
                    f"{pointer_to_path(id_ptr)}: id {ident!r}{how} is already used by {first}; "
                    "ids must be unique",
                )
            )
        else:
            seen_ids[ident] = pointer

        if isinstance(feature, rq.StartFeature):
            starts.append((i, feature))
        elif isinstance(feature, rq.EndFeature):
            ends.append((i, feature))
        elif isinstance(feature, rq.NogoCircleFeature):
            lon, lat = feature.geometry.coordinates[:2]
            zones.append(
                NoGoZone(
                    ident, from_pointer(pointer), circle=(lon, lat, feature.properties.radius_m)
                )
            )
        elif isinstance(feature, rq.NogoPolygonFeature):
            geometry = feature.geometry
            if isinstance(geometry, rq.PolygonGeometry):
                parts = [(geometry.coordinates, [*base, "geometry", "coordinates"])]
            else:
                parts = [
                    (poly, [*base, "geometry", "coordinates", p])
                    for p, poly in enumerate(geometry.coordinates)
                ]
            polygons = []
            for rings, ptr_parts in parts:
                arrays = [_ring_array(ring) for ring in rings]
                problems = _check_polygon(arrays, ptr_parts)
                errors.extend(problems)
                polygons.append(tuple(arrays))
            zones.append(NoGoZone(ident, from_pointer(pointer), polygons=tuple(polygons)))
        elif isinstance(feature, rq.AoiFeature):
            lon, lat = feature.geometry.coordinates[:2]
            props = feature.properties
            aois.append(
                AreaOfInterest(ident, from_pointer(pointer), lon, lat, props.radius_m, props.value)
            )
        elif isinstance(feature, rq.WaypointFeature):
            lon, lat = feature.geometry.coordinates[:2]
            waypoints.append(ManualWaypoint(ident, from_pointer(pointer), lon, lat))

    for role, found in (("start", starts), ("end", ends)):
        if len(found) != 1:
            where = ", ".join(f"mission.features[{i}]" for i, _ in found)
            got = f"found {len(found)} ({where})" if found else "found none"
            errors.append(
                _field_error(
                    "/mission/features",
                    f"mission.features must contain exactly one feature with role {role!r}; {got}",
                )
            )

    options, option_errors = _options(model, limits)
    errors.extend(option_errors)

    start = end = (0.0, 0.0)
    start_ptr = end_ptr = ""
    azimuth: float | None = None
    tolerance = 90.0
    if len(starts) == 1 and len(ends) == 1:
        (si, sf), (ei, ef) = starts[0], ends[0]
        start = (sf.geometry.coordinates[0], sf.geometry.coordinates[1])
        end = (ef.geometry.coordinates[0], ef.geometry.coordinates[1])
        start_ptr, end_ptr = f"/mission/features/{si}", f"/mission/features/{ei}"
        _, _, dist = _GEOD.inv(start[0], start[1], end[0], end[1])
        if dist < _SAME_POINT_M:
            errors.append(
                _field_error(
                    f"{end_ptr}/geometry/coordinates",
                    f"mission.features[{ei}].geometry.coordinates: the end is the same point "
                    f"as the start (mission.features[{si}]); they must differ",
                )
            )
        azimuth = ef.properties.approach_azimuth_deg
        tolerance = ef.properties.approach_tolerance_deg
        if azimuth is None and "approach_tolerance_deg" in ef.properties.model_fields_set:
            ptr = f"{end_ptr}/properties/approach_tolerance_deg"
            warnings.append(
                (
                    "approach-tolerance-ignored",
                    ptr,
                    f"{pointer_to_path(ptr)} has no effect without approach_azimuth_deg",
                )
            )

    if errors:
        raise MissionValidationError(errors)

    if with_altitude:
        names = ", ".join(f"mission.features[{i}]" for i in with_altitude[:10])
        if len(with_altitude) > 10:
            names += f" and {len(with_altitude) - 10} more"
        ptr = (
            f"/mission/features/{with_altitude[0]}"
            if len(with_altitude) == 1
            else ("/mission/features")
        )
        warnings.insert(
            0,
            (
                "altitude-ignored",
                ptr,
                f"the third coordinate (altitude) of {names} was ignored: planning is 2-D",
            ),
        )

    with_bbox = (["/mission/bbox"] if getattr(model.mission, "bbox", None) is not None else []) + [
        f"/mission/features/{i}" + sub
        for i, f in enumerate(model.mission.features)
        for sub, obj in (("/bbox", f), ("/geometry/bbox", f.geometry))
        if getattr(obj, "bbox", None) is not None
    ]
    if with_bbox:
        warnings.append(
            (
                "bbox-ignored",
                with_bbox[0],
                f"{len(with_bbox)} bbox member(s) ({pointer_to_path(with_bbox[0])}"
                + (", ..." if len(with_bbox) > 1 else "")
                + ") were not used: a bbox is informational (RFC 7946 section 5); the "
                "planner uses the geometries",
            )
        )

    v, w = model.vehicle, model.weights
    return Mission(
        start=start,
        end=end,
        vehicle=Vehicle(
            turn_radius_m=v.turn_radius_m,
            max_turn_deg=v.max_turn_deg,
            cruise_speed_mps=v.cruise_speed_mps,
            max_range_m=v.max_range_m,
            nav_drift_mps=v.nav_drift_mps,
            safety_factor=v.safety_factor,
            takeoff_clearance_m=v.takeoff_clearance_m,
        ),
        weights=Weights(length=w.length, aoi=w.aoi, waypoints=w.waypoints, heading=w.heading),
        options=options,
        approach_azimuth_deg=azimuth,
        approach_tolerance_deg=tolerance,
        nogo_zones=tuple(zones),
        aois=tuple(aois),
        waypoints=tuple(waypoints),
        start_field=from_pointer(start_ptr),
        end_field=from_pointer(end_ptr),
        warnings=tuple(PlanWarning(c, from_pointer(p), d) for c, p, d in warnings),
    )


def _options(model: rq.PlanRequest, limits: RequestLimits) -> tuple[Options, list[FieldError]]:
    o = model.options
    errors: list[FieldError] = []
    if o.routes > limits.max_routes:
        errors.append(
            _field_error(
                "/options/routes",
                f"options.routes must be <= {limits.max_routes} (the server limit), got {o.routes}",
            )
        )
    max_nodes = o.max_nodes
    if "max_nodes" in o.model_fields_set:
        if max_nodes > limits.max_nodes:
            errors.append(
                _field_error(
                    "/options/max_nodes",
                    f"options.max_nodes must be <= {limits.max_nodes} (the server limit), "
                    f"got {max_nodes}",
                )
            )
    else:
        max_nodes = min(max_nodes, limits.max_nodes)
    if o.route_rank > o.routes:
        errors.append(
            _field_error(
                "/options/route_rank",
                f"options.route_rank must be <= options.routes ({o.routes}), got {o.route_rank}",
            )
        )
    options = Options(
        routes=o.routes,
        ring_spacing_m=o.ring_spacing_m,
        points_per_ring=o.points_per_ring,
        include=frozenset(o.include),
        algorithm=o.algorithm,
        waypoint_constant=o.waypoint_constant,
        max_waypoints=o.max_waypoints,
        max_share=o.max_share,
        max_nodes=max_nodes,
        densify_m=o.densify_m,
        altitude_m=o.altitude_m,
        route_rank=o.route_rank,
    )
    return options, errors
