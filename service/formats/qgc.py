"""``qgc-plan``: one route as a QGroundControl ``.plan`` file (JSON).

Layout (QGroundControl "Plan" file, mission version 2, geofence version 2, rally points
version 2); coordinates in .plan files are ``[lat, lon]`` (``[lat, lon, alt]`` for the home
position):

- ``mission.items``: ``SimpleItem`` entries, ``frame`` 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT),
  ``AltitudeMode`` 1 (relative): ``MAV_CMD_NAV_TAKEOFF`` (22) at I, ``MAV_CMD_NAV_WAYPOINT``
  (16) at every intermediate waypoint, ``MAV_CMD_NAV_LAND`` (21) at F. Take-off and waypoints
  fly at ``options.altitude_m``; the landing item has altitude 0 (touch-down at F, relative
  to home). Each waypoint's acceptance radius (param 2 of MAV_CMD_NAV_WAYPOINT, metres) is
  its tangent length ``R tan(turn / 2)`` (:mod:`planner_core.track`), so the autopilot
  starts the turn where the planned fillet does (0, the autopilot default, for a straight
  pass). The yaw (param 4) of the landing item is the requested approach azimuth, when
  the mission gives one; every other yaw is NaN, written ``null`` as QGroundControl does
  ("keep the current heading").
- ``geoFence``: every original no-go zone as an exclusion (``inclusion: false``): polygons
  unclosed and clockwise, a polygon with holes split into hole-free pieces (fence polygons
  cannot have holes) and each circle as a ``circles`` entry with its geodesic radius.
- ``rallyPoints``: empty.

The route is ``options.route_rank`` (1 = best).
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from ._common import route_track, selected_route, signed_area

if TYPE_CHECKING:
    from planner_core.mission import Mission
    from planner_core.planner import PlanResult

__all__ = [
    "MAV_CMD_NAV_LAND",
    "MAV_CMD_NAV_TAKEOFF",
    "MAV_CMD_NAV_WAYPOINT",
    "fence_polygons",
    "plan_document",
    "render_qgc_plan",
]

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_GENERIC = 0
MAV_TYPE_FIXED_WING = 1


def _item(
    seq: int,
    command: int,
    lat: float,
    lon: float,
    alt: float,
    yaw: float | None,
    accept_m: float = 0.0,
) -> dict[str, Any]:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": alt,
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": command,
        "doJumpId": seq,
        "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": [0, accept_m, 0, yaw, lat, lon, alt],
        "type": "SimpleItem",
    }


def _hole_free(polygon: shapely.Polygon) -> list[shapely.Polygon]:
    """Split a polygon with holes into hole-free pieces covering the same area.

    Each hole is cut by the vertical line through its centroid; the two halves are split
    again until no piece has a hole. O(h * n log n) for h holes.
    """
    if not polygon.interiors:
        return [polygon]
    x = shapely.Polygon(polygon.interiors[0]).centroid.x
    minx, miny, maxx, maxy = polygon.bounds
    left = polygon.intersection(shapely.box(minx - 1.0, miny - 1.0, x, maxy + 1.0))
    right = polygon.intersection(shapely.box(x, miny - 1.0, maxx + 1.0, maxy + 1.0))
    out: list[shapely.Polygon] = []
    for half in (left, right):
        parts = half.geoms if hasattr(half, "geoms") else [half]
        for p in parts:
            if isinstance(p, shapely.Polygon) and p.area > 0:
                out.extend(_hole_free(p))
    return out


def fence_polygons(mission: Mission) -> list[NDArray[np.float64]]:
    """Exclusion polygons of the original zones: unclosed ``(lon, lat)`` rings, clockwise."""
    out: list[NDArray[np.float64]] = []
    for zone in mission.nogo_zones:
        for rings in zone.polygons:
            poly = shapely.Polygon(rings[0], [np.asarray(h) for h in rings[1:]])
            for piece in _hole_free(poly):
                ring = np.asarray(piece.exterior.coords, dtype=np.float64)
                if signed_area(ring) > 0:
                    ring = ring[::-1]
                out.append(ring[:-1])
    return out


def plan_document(result: PlanResult) -> dict[str, Any]:
    """The .plan document of route ``options.route_rank``. O(waypoints + zone vertices).

    Raises
    ------
    MissionValidationError
        ``/options/route_rank`` beyond the routes found.
    """
    mission = result.mission
    route = selected_route(result)
    alt = float(mission.options.altitude_m)
    pts = np.asarray(route.lonlat, dtype=np.float64)
    land_yaw = None if mission.approach_azimuth_deg is None else float(mission.approach_azimuth_deg)
    items = [_item(1, MAV_CMD_NAV_TAKEOFF, float(pts[0, 1]), float(pts[0, 0]), alt, None)]
    tangents = route_track(result, route).tangent_lengths_m
    for (lon, lat), accept in zip(pts[1:-1], tangents, strict=True):
        items.append(
            _item(
                len(items) + 1,
                MAV_CMD_NAV_WAYPOINT,
                float(lat),
                float(lon),
                alt,
                None,
                float(accept),
            )
        )
    items.append(
        _item(len(items) + 1, MAV_CMD_NAV_LAND, float(pts[-1, 1]), float(pts[-1, 0]), 0.0, land_yaw)
    )
    polygons = [
        {
            "inclusion": False,
            "polygon": [[float(lat), float(lon)] for lon, lat in ring],
            "version": 1,
        }
        for ring in fence_polygons(mission)
    ]
    circles = [
        {
            "circle": {"center": [z.circle[1], z.circle[0]], "radius": z.circle[2]},
            "inclusion": False,
            "version": 1,
        }
        for z in mission.nogo_zones
        if z.circle is not None
    ]
    speed = float(mission.vehicle.cruise_speed_mps)
    return {
        "fileType": "Plan",
        "geoFence": {"circles": circles, "polygons": polygons, "version": 2},
        "groundStation": "uav-mission-planner",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": MAV_AUTOPILOT_GENERIC,
            "hoverSpeed": speed,
            "items": items,
            "plannedHomePosition": [float(pts[0, 1]), float(pts[0, 0]), 0],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def _nan_to_none(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    return value


def render_qgc_plan(result: PlanResult) -> bytes:
    """The .plan file as UTF-8 JSON (indented as QGroundControl writes it)."""
    return json.dumps(_nan_to_none(plan_document(result)), indent=4, allow_nan=False).encode()
