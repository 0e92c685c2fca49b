"""``geojson``: the response document, routes densified and cut at the antimeridian.

The document is :meth:`PlanResult.to_document` with each route geometry replaced:

- with ``options.densify_m`` set, vertices are added along every geodesic leg so that the
  LineString drawn straight in lon/lat (as RFC 7946 defines it) stays within ``densify_m``
  of the geodesic the vehicle flies;
- a route crossing the antimeridian becomes a MultiLineString cut at lon +-180 (RFC 7946
  section 3.1.9), the crossing latitude interpolated on the geodesic;
- ``properties.waypoint_indices`` gives the index of each waypoint (start first, end last)
  in the coordinate list (for a MultiLineString, in its parts' coordinates concatenated).
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._geo import cut_antimeridian, densify_route

if TYPE_CHECKING:
    from planner_core.planner import PlanResult

__all__ = ["document", "render_geojson", "route_geometry"]


def route_geometry(
    lonlat: NDArray[np.float64], *, densify_m: float | None
) -> tuple[dict[str, Any], list[int]]:
    """GeoJSON geometry of a route through ``lonlat`` and the waypoint indices.

    Parameters
    ----------
    lonlat : ndarray, shape (n, 2)
        Waypoints ``(lon, lat)`` degrees, start first.
    densify_m : float or None
        See the module docstring.

    Returns
    -------
    geometry : dict
        ``LineString``, or ``MultiLineString`` when the route crosses the antimeridian.
    waypoint_indices : list of int

    Notes
    -----
    Complexity O(m) in the number m of output vertices (plus O(log) per added vertex).
    """
    line = densify_route(lonlat, densify_m=densify_m)
    parts, indices = cut_antimeridian(line, lonlat)
    if len(parts) == 1:
        return {"type": "LineString", "coordinates": parts[0]}, indices
    return {"type": "MultiLineString", "coordinates": parts}, indices


def document(result: PlanResult) -> dict[str, Any]:
    """The response document with rendered route geometries. O(output size)."""
    doc = result.to_document()
    densify_m = result.mission.options.densify_m
    by_id = {f"route-{r.rank}": r for r in result.routes}
    for feature in doc["features"]:
        route = by_id.get(str(feature.get("id")))
        if route is None:
            continue
        geometry, indices = route_geometry(
            np.asarray(route.lonlat, dtype=np.float64), densify_m=densify_m
        )
        feature["geometry"] = geometry
        feature["properties"]["waypoint_indices"] = indices
    return doc


def render_geojson(result: PlanResult) -> bytes:
    """UTF-8 JSON of :func:`document` (NaN is a bug and raises). O(output size)."""
    return json.dumps(
        document(result), allow_nan=False, ensure_ascii=False, separators=(",", ":")
    ).encode()
