"""The server limits a request must respect, checked on the raw document before pydantic."""

from __future__ import annotations

from dataclasses import dataclass

from planner_core.errors import FieldError

from .pointers import value_at

__all__ = ["DEFAULT_LIMITS", "RequestLimits", "check_size"]

_FEATURES = ("mission", "features")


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
    max_response_bytes : int
        Largest rendered answer (bytes), ``UAV_PLANNER_MAX_RESPONSE_BYTES``; checked by the
        planning/rendering step from the sizes known before rendering.
    """

    max_features: int = 2000
    max_vertices: int = 100_000
    max_routes: int = 20
    max_nodes: int = 5000
    max_response_bytes: int = 20_000_000


#: The default limits (what the CLI uses).
DEFAULT_LIMITS = RequestLimits()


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


def _airspace_positions(doc: object) -> int:
    """Positions in the raw ``airspace[].document`` trees: arrays of numbers (GeoJSON-like
    positions) and ``{"lat", "lng"}`` objects (F3548 vertices). O(size), no recursion."""
    sources = value_at(doc, ("airspace",))
    if not isinstance(sources, list):
        return 0
    stack: list[object] = [s.get("document") for s in sources if isinstance(s, dict)]
    count = 0
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            count += "lat" in node and "lng" in node
            stack.extend(node.values())
        elif isinstance(node, list):
            if node and all(isinstance(x, int | float) for x in node[:3]):
                count += 1
            else:
                stack.extend(node)
    return count


def check_size(doc: object, limits: RequestLimits) -> list[FieldError]:
    """The feature and vertex limits on the raw document (before the costly model checks);
    positions of imported airspace documents count towards the vertex limit."""
    features = value_at(doc, _FEATURES)
    if not isinstance(features, list):
        features = []
    if len(features) > limits.max_features:
        return [
            FieldError(
                _FEATURES,
                f"mission.features has {len(features)} features; the limit is "
                f"{limits.max_features}",
            )
        ]
    total = sum(_count_positions(f.get("geometry")) for f in features if isinstance(f, dict))
    imported = _airspace_positions(doc)
    if total + imported > limits.max_vertices:
        where = _FEATURES if total >= imported else ("airspace",)
        return [
            FieldError(
                where,
                f"mission.features and airspace have {total + imported} positions in total "
                f"({imported} in airspace documents); the limit is {limits.max_vertices} "
                "(simplify the no-go polygons)",
            )
        ]
    return []
