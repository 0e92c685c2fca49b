"""Small helpers shared by the formats: route selection, waypoint names, zone rings, XML."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from planner_core.errors import FieldPath, MissionValidationError
from planner_core.track import build_track

if TYPE_CHECKING:
    from planner_core.mission import Mission
    from planner_core.planner import PlanResult
    from planner_core.routes import Route
    from planner_core.track import Track

__all__ = [
    "DENSIFY_FLOOR_FRACTION",
    "MAX_OUTPUT_VERTICES",
    "check_densify",
    "check_size",
    "densify_budget",
    "densify_refused",
    "estimated_size",
    "expanded_zone_polygons",
    "lonlat_polygons",
    "route_track",
    "selected_route",
    "signed_area",
    "summary",
    "waypoint_names",
    "weights_text",
    "xml_child",
    "xml_text",
]

#: Characters XML 1.0 does not allow (C0 controls but tab, newline and carriage return;
#: lone surrogates; U+FFFE and U+FFFF).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 forbids written as ``\\uXXXX``. O(len)."""
    return _NOT_XML.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


def xml_child(
    parent: ET.Element, ns: str, tag: str, text: str | None = None, **attrs: str
) -> ET.Element:
    """A child element ``{ns}tag`` with XML-safe text and attributes."""
    el = ET.SubElement(parent, f"{{{ns}}}{tag}", {k: xml_text(v) for k, v in attrs.items()})
    if text is not None:
        el.text = xml_text(text)
    return el


#: ``options.densify_m`` may not be finer than this fraction of the longest route (1 mm a
#: kilometre: 0.5 m for a 500 km route, 3 mm for a 3 km hop).
DENSIFY_FLOOR_FRACTION = 1e-6

#: Most route vertices one rendering may hold (about 4 MB of GeoJSON).
MAX_OUTPUT_VERTICES = 100_000


def check_densify(result: PlanResult) -> None:
    """Refuse an ``options.densify_m`` finer than :data:`DENSIFY_FLOOR_FRACTION` of the
    longest route, before rendering anything.

    Raises
    ------
    MissionValidationError
        At ``options.densify_m``, with the least value this plan accepts.
    """
    densify_m = result.mission.options.densify_m
    if densify_m is None or not result.routes:
        return
    longest = max(r.length_m for r in result.routes)
    floor = DENSIFY_FLOOR_FRACTION * longest
    if densify_m < floor:
        raise MissionValidationError.single(
            ("options", "densify_m"),
            f"options.densify_m {densify_m:.3g} m is finer than this plan allows: at least "
            f"{floor:.3g} m ({DENSIFY_FLOOR_FRACTION:g} of its longest route, "
            f"{longest / 1000:.1f} km)",
        )


#: Upper estimates of the written text: bytes per coordinate pair, graph node and edge, and
#: of everything else (title, legend, plan member, styles).
_VERTEX_BYTES, _NODE_BYTES, _EDGE_BYTES, _FIXED_BYTES = 48, 56, 16, 65_536


def _drawn_vertices(result: PlanResult) -> int:
    """Coordinate pairs a map of the plan draws besides the routes' own waypoints: zone
    rings densified (at most 4x), circles (130 each, original and expanded), AOI circles,
    expanded-zone rings (merged, and per zone as KML draws them), the range ellipse, route
    lines densified every 2 km."""
    m = result.mission
    zones = m.nogo_zones
    polygon_vertices = sum(len(r) for z in zones for rings in z.polygons for r in rings)
    circles = sum(z.circle is not None for z in zones)
    expanded = getattr(result.graph, "zones", None)
    merged = len(getattr(expanded, "ring_xy", ()))
    per_zone = sum(
        int(shapely.get_num_coordinates(z.expanded)) for z in getattr(expanded, "zones", ())
    )
    route_km = sum(r.length_m for r in result.routes) / 1000.0
    return int(
        4 * polygon_vertices + 130 * circles + 50 * len(m.aois) + merged + per_zone + 400 + route_km
    )


def estimated_size(result: PlanResult, fmt: str) -> dict[FieldPath, int]:
    """Upper estimate of a rendering's size in bytes, by the option that drives each part.

    Known before rendering: route waypoints and lengths, the densification budget, the
    mission's zones and AOIs and, for ``geojson`` with ``options.include: ["graph"]``, the
    graph's nodes and edges (the one part that can reach hundreds of megabytes).
    O(routes + zones).
    """
    o = result.mission.options
    waypoints = sum(len(r.lonlat) for r in result.routes)
    if fmt != "qgc-plan" and (fmt != "geojson" or "track" in o.include):
        # the flown tracks (arcs densified) that geojson (with "track"), gpx, kml, svg carry
        waypoints += 2 * sum(len(route_track(result, r).lonlat) for r in result.routes)
    parts: dict[FieldPath, int] = {(): _FIXED_BYTES + _VERTEX_BYTES * waypoints}
    if o.densify_m is not None and fmt in ("geojson", "kml"):
        parts[("options", "densify_m")] = _VERTEX_BYTES * MAX_OUTPUT_VERTICES
    if fmt in ("kml", "svg", "qgc-plan"):
        parts[("mission", "features")] = _VERTEX_BYTES * _drawn_vertices(result)
    if "graph" in o.include and fmt in ("geojson", "svg"):
        g = result.graph
        edges = g.n_edges if fmt == "geojson" else 0
        parts[("options", "include")] = _NODE_BYTES * g.n_nodes + _EDGE_BYTES * edges
    return parts


def check_size(result: PlanResult, fmt: str, max_bytes: int | None) -> None:
    """Refuse a rendering whose estimated size exceeds ``max_bytes``, before rendering.

    Raises
    ------
    MissionValidationError
        Naming the option whose part of the estimate is largest.
    """
    if max_bytes is None:
        return
    parts = estimated_size(result, fmt)
    total = sum(parts.values())
    if total <= max_bytes:
        return
    field = max(parts, key=lambda f: parts[f])
    what = ".".join(str(p) for p in field) or "the plan"
    raise MissionValidationError.single(
        field,
        f"the {fmt} answer would be about {total / 1e6:.1f} MB ({what}: "
        f"{parts[field] / 1e6:.1f} MB), more than the server's limit of {max_bytes / 1e6:.1f} MB"
        + ('; leave "graph" out of options.include' if field == ("options", "include") else ""),
    )


def densify_budget(result: PlanResult) -> int:
    """Vertices each route's densified line may have: the output budget shared out."""
    return MAX_OUTPUT_VERTICES // max(len(result.routes), 1)


def densify_refused(result: PlanResult) -> MissionValidationError:
    """The error of a densification over :func:`densify_budget`."""
    return MissionValidationError.single(
        ("options", "densify_m"),
        f"options.densify_m {result.mission.options.densify_m:.3g} m would put more than "
        f"{MAX_OUTPUT_VERTICES} vertices on the routes; raise it",
    )


def selected_route(result: PlanResult) -> Route:
    """The route ``options.route_rank`` names (1 = best).

    Raises
    ------
    MissionValidationError
        At ``/options/route_rank`` when the rank is beyond the routes found.
    """
    rank = int(result.mission.options.route_rank)
    if not 1 <= rank <= len(result.routes):
        raise MissionValidationError.single(
            ("options", "route_rank"),
            f"options.route_rank {rank} is beyond the {len(result.routes)} route"
            f"{'s' if len(result.routes) != 1 else ''} found (use 1..{len(result.routes)})",
        )
    return result.routes[rank - 1]


def waypoint_names(result: PlanResult, route: Route) -> list[str]:
    """A name per waypoint: ``I``, the AOI or manual-waypoint id, ``WP<n>``, ``F``."""
    g, m = result.graph, result.mission
    names: list[str] = []
    nodes = np.asarray(route.nodes)
    for i, v in enumerate(nodes):
        if i == 0:
            names.append("I")
        elif i == nodes.shape[0] - 1:
            names.append("F")
        elif int(g.aoi_index[v]) >= 0:
            names.append(m.aois[int(g.aoi_index[v])].id)
        elif int(g.waypoint_index[v]) >= 0:
            names.append(m.waypoints[int(g.waypoint_index[v])].id)
        else:
            names.append(f"WP{i}")
    return names


def weights_text(mission: Mission) -> str:
    """``W_L=0 W_D=1 W_N=0 W_H=10`` (the paper's notation)."""
    w = mission.weights
    return f"W_L={w.length:g} W_D={w.aoi:g} W_N={w.waypoints:g} W_H={w.heading:g}"


def summary(route: Route) -> str:
    """One line: length, waypoints, AOIs."""
    aois = ", ".join(route.aois_visited) if route.aois_visited else "none"
    return (
        f"length {route.length_m / 1000:.1f} km, {route.waypoint_count} waypoints, "
        f"{len(route.aois_visited)} AOIs ({aois})"
    )


def signed_area(ring: NDArray[np.float64]) -> float:
    """Shoelace area of a ring in its own x/y (positive = counter-clockwise)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def _rings_of(geom: Any) -> Iterator[list[NDArray[np.float64]]]:
    """Polygons of a shapely geometry as lists of rings (shell first)."""
    gtype = getattr(geom, "geom_type", "")
    if gtype == "Polygon":
        if not geom.is_empty:
            yield [np.asarray(geom.exterior.coords)] + [
                np.asarray(r.coords) for r in geom.interiors
            ]
    elif gtype in ("MultiPolygon", "GeometryCollection"):
        for part in geom.geoms:
            yield from _rings_of(part)


def lonlat_polygons(geom: Any, frame: Any) -> list[list[NDArray[np.float64]]]:
    """A shapely geometry of the local plane as lon/lat polygons (rings, shell first),
    converted with ``frame.to_lonlat``."""
    out: list[list[NDArray[np.float64]]] = []
    for rings in _rings_of(geom):
        converted = []
        for ring in rings:
            lon, lat = frame.to_lonlat(ring[:, 0], ring[:, 1])
            converted.append(np.column_stack([np.asarray(lon), np.asarray(lat)]))
        out.append(converted)
    return out


def expanded_zone_polygons(result_graph: Any) -> list[list[NDArray[np.float64]]]:
    """The expanded no-go geometry as lon/lat polygons (rings), [] when unavailable.

    Reads ``graph.zones.merged`` (``planner_core.zones.ExpandedZones``: the union of the
    expanded zones in the local gnomonic plane) and converts it with
    ``graph.frame.to_lonlat``; nothing else of the graph's zone model is used.
    """
    zones = getattr(result_graph, "zones", None)
    frame = getattr(result_graph, "frame", None)
    if zones is None or frame is None:
        return []
    geom = getattr(zones, "merged", None)
    if geom is None:
        return []
    return lonlat_polygons(geom, frame)


def route_track(result: PlanResult, route: Route) -> Track:
    """The flown track of a route: ``route.track``, else built from its waypoints with the
    mission's turn radius and ``options.densify_m`` (routes made without the planner)."""
    if route.track is not None:
        return route.track
    m = result.mission
    return build_track(
        np.asarray(route.lonlat, dtype=np.float64),
        turn_radius_m=m.vehicle.turn_radius_m,
        densify_m=m.options.densify_m,
    )
