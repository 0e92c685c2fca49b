"""``gpx``: the ranked routes as GPX 1.1 routes (``http://www.topografix.com/GPX/1/1``).

One ``<rte>`` per ranked route, in rank order: ``<name>`` carries the rank and cost,
``<desc>`` the length, waypoint count and AOIs visited, ``<number>`` the rank, then one
``<rtept lat lon>`` per waypoint named ``I``, the AOI or manual-waypoint id, ``WP<n>``, ``F``.
A GPS receiver joins route points by its own straight lines; the legs are geodesics, so
for long legs use the ``geojson`` or ``kml`` output with ``options.densify_m`` to draw them.

Beside each ``<rte>``, a ``<trk>`` (``<name>`` "Route n flown track", ``<number>`` the rank,
``<type>`` "flown-track") with one ``<trkseg>`` of ``<trkpt lat lon>``: the flown path
(:mod:`planner_core.track`, fillets of the turn radius at the waypoints, arcs densified).
GPX 1.1 puts every ``<rte>`` before any ``<trk>``, so the tracks follow the routes, in
rank order.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

from ._common import route_track, summary, waypoint_names, weights_text, xml_child

if TYPE_CHECKING:
    from planner_core.planner import PlanResult

__all__ = ["GPX_NS", "render_gpx"]

GPX_NS = "http://www.topografix.com/GPX/1/1"


def render_gpx(result: PlanResult) -> bytes:
    """GPX 1.1 document of every ranked route. O(total waypoints)."""
    ET.register_namespace("", GPX_NS)

    def sub(parent: ET.Element, tag: str, text: str | None = None, **attrs: str) -> ET.Element:
        return xml_child(parent, GPX_NS, tag, text, **attrs)

    mission = result.mission
    root = ET.Element(f"{{{GPX_NS}}}gpx", {"version": "1.1", "creator": "uav-mission-planner"})
    meta = sub(root, "metadata")
    sub(meta, "name", "UAV mission plan")
    sub(
        meta,
        "desc",
        f"{len(result.routes)} ranked routes; weights {weights_text(mission)}; "
        f"max turn {mission.vehicle.max_turn_deg:g} deg, "
        f"max range {mission.vehicle.max_range_m / 1000:g} km",
    )
    for route in result.routes:
        rte = sub(root, "rte")
        sub(rte, "name", f"Route {route.rank} (cost {route.cost:.4f})")
        sub(rte, "desc", summary(route))
        sub(rte, "number", str(route.rank))
        for (lon, lat), name in zip(route.lonlat, waypoint_names(result, route), strict=True):
            pt = sub(rte, "rtept", lat=f"{float(lat):.9f}", lon=f"{float(lon):.9f}")
            sub(pt, "name", name)
    for route in result.routes:
        track = route_track(result, route)
        trk = sub(root, "trk")
        sub(trk, "name", f"Route {route.rank} flown track")
        sub(
            trk,
            "desc",
            f"turn radius {track.turn_radius_m:g} m, track length "
            f"{track.track_length_m / 1000:.3f} km",
        )
        sub(trk, "number", str(route.rank))
        sub(trk, "type", "flown-track")
        seg = sub(trk, "trkseg")
        for lon, lat in track.lonlat:
            sub(seg, "trkpt", lat=f"{float(lat):.9f}", lon=f"{float(lon):.9f}")
    ET.indent(root)
    return bytes(ET.tostring(root, encoding="utf-8", xml_declaration=True))
