"""Geometry checks a schema cannot make: polygon validity, the antimeridian and the poles.

Rings arrive as the original ``(n, 2)`` lon/lat arrays. Longitudes are unwrapped (made
continuous) before shapely looks at a polygon, so a zone crossing the antimeridian is checked
as the shape it is; a ring that does not close after unwrapping winds around a pole.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from pydantic import BaseModel

from planner_core.errors import FieldError, FieldPath
from planner_core.geodesy import wrap_longitude_deg

from .pointers import dotted

__all__ = ["check_polygon", "has_altitude", "ring_array", "unwrap_ring"]

_REASON = re.compile(r"^(?P<what>.*?)\[(?P<x>\S+) (?P<y>\S+)\]$")


def ring_array(ring: list[list[float]]) -> NDArray[np.float64]:
    """A GeoJSON ring as an ``(n, 2)`` lon/lat array (altitudes dropped)."""
    return np.array([p[:2] for p in ring], dtype=np.float64)


def has_altitude(geometry: BaseModel) -> bool:
    """Whether any position of ``geometry`` has a third coordinate."""
    coords: Any = getattr(geometry, "coordinates", None)
    stack = [coords]
    while stack:
        node = stack.pop()
        if node and isinstance(node[0], list):
            stack.extend(node)
        elif node is not None and len(node) > 2:
            return True
    return False


def unwrap_ring(ring: NDArray[np.float64], ref_lon: float) -> NDArray[np.float64]:
    """Longitudes made continuous (steps in [-180, 180)) starting within 180 of ``ref_lon``."""
    lon = ring[:, 0]
    steps = wrap_longitude_deg(np.diff(lon))
    first = ref_lon + wrap_longitude_deg(float(lon[0]) - ref_lon)
    continuous = first + np.concatenate(([0.0], np.cumsum(steps)))
    # Shift each original longitude by a whole number of turns, so values stay exact
    # (a closed ring stays exactly closed unless it really winds around a pole).
    out = ring.copy()
    out[:, 0] = lon + 360.0 * np.round((continuous - lon) / 360.0)
    return out


def _pretty_reason(reason: str) -> str:
    """Shapely's reason with the place as ``[lon, lat]`` (longitude wrapped back)."""
    match = _REASON.match(reason)
    if not match:
        return reason
    try:
        x, y = wrap_longitude_deg(float(match["x"])), float(match["y"])
    except ValueError:
        return reason
    return f"{match['what'].strip().lower()} near [{x:.6g}, {y:.6g}]"


def _degenerate_rings(rings: list[NDArray[np.float64]], base: FieldPath) -> list[FieldError]:
    return [
        FieldError((*base, r), f"{dotted((*base, r))}: all vertices are equal")
        for r, ring in enumerate(rings)
        if np.all(ring == ring[0])
    ]


def _polar_rings(unwrapped: list[NDArray[np.float64]], base: FieldPath) -> list[FieldError]:
    errors = []
    for r, ring in enumerate(unwrapped):
        if ring[-1, 0] != ring[0, 0]:
            pole = "north" if float(np.mean(ring[:, 1])) > 0 else "south"
            errors.append(
                FieldError(
                    (*base, r),
                    f"{dotted((*base, r))} encircles the {pole} pole; polygons containing a "
                    "pole are not supported",
                )
            )
    return errors


def check_polygon(rings: list[NDArray[np.float64]], base: FieldPath) -> list[FieldError]:
    """Validate one polygon (shell + holes) given as original ``(n, 2)`` lon/lat arrays.

    ``base`` is the polygon's path (its ``coordinates``, or one polygon of a MultiPolygon).
    """
    errors = _degenerate_rings(rings, base)
    if errors:
        return errors
    ref = float(rings[0][0, 0])
    unwrapped = [unwrap_ring(ring, ref) for ring in rings]
    errors = _polar_rings(unwrapped, base)
    if errors:
        return errors
    where = dotted(base)
    span = float(unwrapped[0][:, 0].max() - unwrapped[0][:, 0].min())
    if span > 180.0:
        return [
            FieldError(
                base,
                f"{where} spans {span:.6g} deg of longitude; a zone may span at most 180 deg "
                "(split it into several features)",
            )
        ]
    polygon = shapely.Polygon(unwrapped[0], unwrapped[1:])
    reason = shapely.is_valid_reason(polygon)
    if reason != "Valid Geometry":
        return [FieldError(base, f"{where} is not a valid polygon: {_pretty_reason(reason)}")]
    if polygon.area <= 0.0:
        return [FieldError(base, f"{where} is not a valid polygon: it has zero area")]
    return []
