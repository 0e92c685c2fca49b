"""``geojson``: the response document (docs/architecture.md), built from a ``PlanResult``.

One Feature a route with its cost terms and checks, the ``plan`` member (counts, timings,
warnings with JSON pointers) and, with ``options.include: ["graph"]``, the ``graph`` member;
with ``options.include: ["track"]`` one more Feature per route (``properties.role``
``"track"``, ``route_rank``) whose geometry is the flown path (:mod:`planner_core.track`:
fillets of the turn radius at the waypoints, arcs densified). Route geometries (and track
geometries alike):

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

from planner_core.nodes import NodeKind

from ..request.pointers import to_pointer
from ._common import densify_budget, route_track
from ._geo import cut_antimeridian, densify_route
from .landing import landing_warnings

if TYPE_CHECKING:
    from planner_core.errors import PlanWarning
    from planner_core.mission import Mission
    from planner_core.planner import PlanResult
    from planner_core.routes import Route
    from planner_core.track import Track

__all__ = [
    "document",
    "graph_member",
    "plan_member",
    "render_geojson",
    "route_feature",
    "route_geometry",
    "track_feature",
    "warning_entry",
]


def route_geometry(
    lonlat: NDArray[np.float64], *, densify_m: float | None, max_vertices: int = 2**62
) -> tuple[dict[str, Any], list[int]]:
    """GeoJSON geometry of a route through ``lonlat`` and the waypoint indices.

    Parameters
    ----------
    lonlat : ndarray, shape (n, 2)
        Waypoints ``(lon, lat)`` degrees, start first.
    densify_m : float or None
        See the module docstring.
    max_vertices : int, optional
        Budget of the densified line (``DensifyBudgetError`` beyond it).

    Returns
    -------
    geometry : dict
        ``LineString``, or ``MultiLineString`` when the route crosses the antimeridian.
    waypoint_indices : list of int

    Notes
    -----
    Complexity O(m) in the number m of output vertices (plus O(log) per added vertex).
    """
    line = densify_route(lonlat, densify_m=densify_m, max_vertices=max_vertices)
    parts, indices = cut_antimeridian(line, lonlat)
    if len(parts) == 1:
        return {"type": "LineString", "coordinates": parts[0]}, indices
    return {"type": "MultiLineString", "coordinates": parts}, indices


def route_feature(
    route: Route, *, densify_m: float | None, max_vertices: int = 2**62
) -> dict[str, Any]:
    """One route as a GeoJSON Feature with its cost terms and checks. O(output size)."""
    geometry, indices = route_geometry(
        np.asarray(route.lonlat, dtype=np.float64),
        densify_m=densify_m,
        max_vertices=max_vertices,
    )
    return {
        "type": "Feature",
        "id": f"route-{route.rank}",
        "geometry": geometry,
        "properties": {
            "role": "route",
            "rank": route.rank,
            "cost": route.cost,
            "cost_terms": dict(route.cost_terms),
            "length_m": route.length_m,
            "track_length_m": route.track_length_m,
            "flight_time_s": route.flight_time_s,
            "turn_radius_m": route.turn_radius_m,
            "tangent_lengths_m": [float(t) for t in route.tangent_lengths_m],
            "waypoint_count": route.waypoint_count,
            "turn_angles_deg": [float(a) for a in route.turn_angles_deg],
            "aois_visited": list(route.aois_visited),
            "approach_azimuth_deg": route.approach_azimuth_deg,
            "min_clearance_m": route.min_clearance_m,
            "waypoint_indices": indices,
        },
    }


def track_feature(
    route: Route, track: Track, *, densify_m: float | None, max_vertices: int = 2**62
) -> dict[str, Any]:
    """The flown path of a route as a GeoJSON Feature (``role`` ``"track"``).

    The track's vertices (arcs already densified) joined by geodesics, densified like a
    route with ``densify_m`` and cut at the antimeridian. O(output size).
    """
    geometry, _ = route_geometry(
        np.asarray(track.lonlat, dtype=np.float64), densify_m=densify_m, max_vertices=max_vertices
    )
    return {
        "type": "Feature",
        "id": f"track-{route.rank}",
        "geometry": geometry,
        "properties": {
            "role": "track",
            "route_rank": route.rank,
            "turn_radius_m": track.turn_radius_m,
            "track_length_m": track.track_length_m,
        },
    }


def warning_entry(warning: PlanWarning, mission: Mission) -> dict[str, str]:
    """A warning as the response gives it: ``{"code", "pointer", "detail"}``."""
    return {
        "code": warning.code,
        "pointer": to_pointer(warning.field, end_field=mission.end_field),
        "detail": warning.detail,
    }


def plan_member(result: PlanResult) -> dict[str, Any]:
    """The ``plan`` member: algorithm, counts, ring spacing, exhaustiveness, timings, warnings
    (the plan's, then the exports' :func:`~.landing.landing_warnings`)."""
    g, o = result.graph, result.mission.options
    return {
        "algorithm": o.algorithm,
        "order": getattr(g, "order", "forward"),
        "node_count": g.n_nodes,
        "edge_count": g.n_edges,
        "candidate_edge_count": g.candidate_edges,
        "ring_spacing": None  # graphs built by hand (or stand-ins) may not carry one
        if (rs := getattr(g, "ring_spacing", None)) is None
        else {"spacing_m": rs.spacing_m, "source": rs.source, "rings": rs.rings},
        "nodes_removed": dict(g.removed),
        "max_waypoints": o.max_waypoints,
        "routes_requested": o.routes,
        "routes_found": len(result.routes),
        "exhaustive": result.exhaustive,
        "timings_ms": {k: round(v, 3) for k, v in result.timings_ms.items()},
        "warnings": [
            warning_entry(w, result.mission) for w in (*result.warnings, *landing_warnings(result))
        ],
    }


def graph_member(result: PlanResult) -> dict[str, Any]:
    """The ``graph`` member: nodes ``[lon, lat]``, kinds and edges in sorted order."""
    g = result.graph
    return {
        "nodes": g.lonlat.tolist(),
        "kinds": [NodeKind(int(k)).label for k in g.kinds],
        "edges": np.column_stack([g.src, g.dst]).tolist(),
    }


def document(result: PlanResult) -> dict[str, Any]:
    """The response document: a FeatureCollection with ``plan`` (and ``graph``). O(output)."""
    densify_m = result.mission.options.densify_m
    with_track = "track" in result.mission.options.include
    budget = densify_budget(result) // (2 if with_track else 1)
    features = [route_feature(r, densify_m=densify_m, max_vertices=budget) for r in result.routes]
    if with_track:
        features += [
            track_feature(r, route_track(result, r), densify_m=densify_m, max_vertices=budget)
            for r in result.routes
        ]
    doc: dict[str, Any] = {
        "type": "FeatureCollection",
        "features": features,
        "plan": plan_member(result),
    }
    if "graph" in result.mission.options.include:
        doc["graph"] = graph_member(result)
    return doc


def render_geojson(result: PlanResult) -> bytes:
    """UTF-8 JSON of :func:`document` (NaN is a bug and raises). O(output size)."""
    return json.dumps(
        document(result), allow_nan=False, ensure_ascii=False, separators=(",", ":")
    ).encode()
