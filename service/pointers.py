"""Field paths of the core (:data:`planner_core.errors.FieldPath`) as RFC 6901 JSON pointers.

The core names the mission field a message is about, e.g. ``("options", "ring_spacing_m")``
or a feature's path ``("mission", "features", 3)``; the few fields of
:class:`~planner_core.mission.Mission` that live elsewhere in the request document (the
approach limits are properties of the end feature, the zones are features) are mapped here.
"""

from __future__ import annotations

from collections.abc import Iterable

from planner_core.errors import FieldPath

__all__ = ["dotted", "from_pointer", "to_pointer"]

#: Mission fields that are properties of the end feature in the request.
_END_PROPERTIES = ("approach_azimuth_deg", "approach_tolerance_deg")

#: Mission fields that are the request's features.
_FEATURE_FIELDS = ("nogo_zones", "aois", "waypoints")


def _escape(part: str | int) -> str:
    return str(part).replace("~", "~0").replace("/", "~1")


def _request_path(field: FieldPath, end_field: FieldPath) -> FieldPath:
    if len(field) == 1 and field[0] in _END_PROPERTIES:
        return (*end_field, "properties", field[0]) if end_field else ("mission", "features")
    if len(field) == 1 and field[0] in _FEATURE_FIELDS:
        return ("mission", "features")
    return field


def to_pointer(field: Iterable[str | int], *, end_field: FieldPath = ()) -> str:
    """The JSON pointer of ``field`` in the request document (``""`` for ``()``). O(len).

    ``end_field`` (the end feature's path, ``Mission.end_field``) places the approach limits.
    """
    path = _request_path(tuple(field), end_field)
    return "".join("/" + _escape(p) for p in path)


def from_pointer(pointer: str) -> FieldPath:
    """The field path of a JSON pointer (array indices as ints). O(len(pointer))."""
    if not pointer:
        return ()
    parts = [p.replace("~1", "/").replace("~0", "~") for p in pointer.lstrip("/").split("/")]
    return tuple(int(p) if p.isdigit() else p for p in parts)


def dotted(field: Iterable[str | int]) -> str:
    """A field path as people read it: ``("a", 3, "b")`` -> ``a[3].b``; ``()`` -> request."""
    out = ""
    for part in field:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "request"
