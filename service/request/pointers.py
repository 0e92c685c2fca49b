"""Field paths of the core (:data:`planner_core.errors.FieldPath`) as RFC 6901 JSON pointers.

The core names the mission field a message is about, e.g. ``("options", "ring_spacing_m")``
or a feature's path ``("mission", "features", 3)``; the few fields of
:class:`~planner_core.mission.Mission` that live elsewhere in the request document (the
approach limits are properties of the end feature, the zones are features) are mapped here.
A path is also what :func:`value_at` follows into a decoded request document.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from planner_core.errors import FieldPath

__all__ = ["child", "dotted", "from_pointer", "to_pointer", "value_at"]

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
    return tuple(int(p) if p.isdecimal() and p.isascii() else p for p in parts)


def dotted(field: Iterable[str | int]) -> str:
    """A field path as people read it: ``("a", 3, "b")`` -> ``a[3].b``; ``()`` -> request.

    A member whose name is all digits reads as an index too (``("a", "3")`` -> ``a[3]``).
    """
    out = ""
    for part in field:
        name = str(part)
        out += (
            f"[{name}]"
            if isinstance(part, int) or name.isdigit()
            else (f".{name}" if out else name)
        )
    return out or "request"


def child(node: object, part: str | int) -> tuple[bool, object]:
    """``(True, node[part])`` when ``part`` names a member or element of ``node``."""
    if isinstance(node, dict) and isinstance(part, str) and part in node:
        return True, node[part]
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return True, node[part]
    return False, None


def value_at(doc: object, field: Sequence[str | int]) -> object:
    """The value at ``field`` in a decoded document, ``None`` where there is none. O(len)."""
    node = doc
    for part in field:
        ok, node = child(node, part)
        if not ok:
            return None
    return node
