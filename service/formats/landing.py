"""Fixed-wing landing approach of a route: where the glide to the end point starts.

A fixed wing descends from the mission altitude (``options.altitude_m``, relative to the
take-off point) to the end point F along the route's arrival direction, no steeper than
``vehicle.max_glide_slope_deg``: the glide needs a horizontal approach of at least
``altitude_m / tan(max_glide_slope_deg)`` (rounded up to the metre). The glide starts at the
*slope start*, that distance before F on the geodesic of the route's last leg (WGS84,
pyproj.Geod). When the last leg's straight part (its length less the fillet's tangent
length at the last waypoint, :mod:`planner_core.track`) is at least that long, the slope
start lies on the route and the aircraft flies on; otherwise it lies beyond the last
waypoint and the pattern adds a loiter-to-altitude circle of the turn radius beside it,
flown clockwise and left on the tangent at the slope start, as QGroundControl's fixed-wing
landing pattern places it (``LandingComplexItem::_recalcFromHeadingAndDistanceChange``).
That extension is not part of the planned route, so :func:`landing_warnings` reports it,
with whether it stays out of the expanded no-go zones (checked conservatively).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely

from planner_core.errors import PlanWarning
from planner_core.geodesy import GEOD

from ._common import route_track

if TYPE_CHECKING:
    from planner_core.mission import LonLat
    from planner_core.planner import PlanResult
    from planner_core.routes import Route

__all__ = ["LandingApproach", "landing_approach", "landing_warnings"]


@dataclass(frozen=True, slots=True)
class LandingApproach:
    """The glide of a fixed-wing landing at a route's end.

    Attributes
    ----------
    heading_deg : float
        Azimuth of the glide at F (deg clockwise from true north): the route's arrival.
    distance_m : float
        Horizontal length of the glide, slope start to F (m).
    slope_start : LonLat
        Where the glide starts, at the mission altitude.
    straight_m : float
        Straight part of the route's last leg before F (m).
    loiter_centre : LonLat or None
        Centre of the loiter-to-altitude circle (radius ``loiter_radius_m``), only when the
        slope start lies beyond the last leg's straight part.
    loiter_radius_m : float
        The vehicle's turn radius (m).
    """

    heading_deg: float
    distance_m: float
    slope_start: LonLat
    straight_m: float
    loiter_centre: LonLat | None
    loiter_radius_m: float

    @property
    def extended(self) -> bool:
        """Whether the pattern reaches beyond the planned route."""
        return self.loiter_centre is not None


def _fwd(point: LonLat, az_deg: float, dist_m: float) -> tuple[LonLat, float]:
    """The point ``dist_m`` from ``point`` at ``az_deg`` and the azimuth there back to it."""
    lon, lat, back = GEOD.fwd(point[0], point[1], az_deg, dist_m)
    return (float(lon), float(lat)), float(back)


def landing_approach(result: PlanResult, route: Route) -> LandingApproach:
    """The landing approach of ``route`` for the mission's vehicle. O(waypoints)."""
    mission = result.mission
    vehicle = mission.vehicle
    pts = np.asarray(route.lonlat, dtype=np.float64)
    end = (float(pts[-1, 0]), float(pts[-1, 1]))
    prev = (float(pts[-2, 0]), float(pts[-2, 1]))
    _, back_az, leg_m = GEOD.inv(prev[0], prev[1], end[0], end[1])
    tangents = route_track(result, route).tangent_lengths_m
    straight = float(leg_m) - (float(tangents[-1]) if len(tangents) else 0.0)
    slope = math.radians(float(vehicle.max_glide_slope_deg))
    distance = float(math.ceil(float(mission.options.altitude_m) / math.tan(slope)))
    slope_start, towards_end_az = _fwd(end, float(back_az), distance)
    radius = float(vehicle.turn_radius_m)
    centre = None
    if distance > straight:
        # clockwise loiter: the centre lies to the right of the approach flown towards F
        centre, _ = _fwd(slope_start, towards_end_az + 90.0, radius)
    return LandingApproach(
        heading_deg=(float(back_az) + 180.0) % 360.0,
        distance_m=distance,
        slope_start=slope_start,
        straight_m=straight,
        loiter_centre=centre,
        loiter_radius_m=radius,
    )


def _zones_hit(result: PlanResult, approach: LandingApproach, end: LonLat) -> list[str] | None:
    """Ids of the expanded zones the extension may touch: the convex hull of the glide line
    and the loiter circle's disk (enlarged by the plane's scale bound there: conservative),
    in the graph's gnomonic plane, where geodesics are straight; ``None`` when the graph has
    no zones."""
    zones = getattr(result.graph, "zones", None)
    frame = getattr(result.graph, "frame", None)
    centre = approach.loiter_centre
    if zones is None or frame is None or centre is None:
        return None
    lon = np.array([approach.slope_start[0], end[0], centre[0]])
    lat = np.array([approach.slope_start[1], end[1], centre[1]])
    x, y = frame.to_xy(lon, lat)
    radius = approach.loiter_radius_m
    # plane lengths are at least the true ones, at most the scale bound times them; the
    # buffer's 128-gon is inscribed in its circle
    scale = frame.scale_bound(math.hypot(x[2], y[2]) + 2.0 * radius) / math.cos(math.pi / 128)
    glide = shapely.LineString([(x[0], y[0]), (x[1], y[1])])
    circle = shapely.Point(x[2], y[2]).buffer(radius * scale, quad_segs=32)
    # the flight from the last waypoint (on the glide line) into the loiter stays in the hull
    envelope = glide.union(circle).convex_hull
    return [z.id for z in zones.zones if z.expanded.intersects(envelope)]


def landing_warnings(result: PlanResult) -> list[PlanWarning]:
    """A ``landing-approach-extended`` warning per ranked route whose last leg is too short
    for the fixed-wing glide (none for other vehicle types)."""
    mission = result.mission
    if mission.vehicle.type != "fixed_wing":
        return []
    out: list[PlanWarning] = []
    for route in result.routes:
        approach = landing_approach(result, route)
        if not approach.extended:
            continue
        end = (float(route.lonlat[-1][0]), float(route.lonlat[-1][1]))
        hit = _zones_hit(result, approach, end)
        zones = (
            "not checked against the no-go zones"
            if hit is None
            else f"it touches the expanded no-go zone(s) {', '.join(hit)}: do not fly it as is"
            if hit
            else "it stays out of the expanded no-go zones"
        )
        out.append(
            PlanWarning(
                "landing-approach-extended",
                mission.end_field,
                f"route {route.rank}: a glide of at most {mission.vehicle.max_glide_slope_deg:g}"
                f" deg from options.altitude_m {mission.options.altitude_m:g} m needs "
                f"{approach.distance_m:.0f} m of straight approach, the last leg has "
                f"{max(approach.straight_m, 0.0):.0f} m; the fixed-wing landing pattern "
                f"starts the glide {approach.distance_m:.0f} m before the end on the "
                f"approach line (azimuth {approach.heading_deg:.1f} deg), after a loiter of "
                f"radius {approach.loiter_radius_m:g} m beyond the last waypoint; {zones}",
            )
        )
    return out
