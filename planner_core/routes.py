"""Ranked routes: the search's edge sequences turned into flyable, checked results.

A :class:`Route` is a sequence of waypoints (start first, end last) joined by WGS84 geodesics,
with the cost split into the four weighted terms of eq. 4 and the figures a mission manager
checks: geodesic length (what cost and range use), the flown track (each intermediate
waypoint flown as a fillet of the turn radius, :mod:`.track`) with its length, flight time
and least clearance from the original no-go zones, turn angles, the AOIs visited and the
arrival azimuth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

from .cost import TERM_NAMES
from .geodesy import angle_difference_deg
from .track import MarginEntry, Track, build_track, margin_entries, track_clearance_m

if TYPE_CHECKING:
    from .cost import EdgeCosts
    from .graph import Graph
    from .mission import Mission
    from .search import RouteCandidate

__all__ = ["SAME_PATH_TOLERANCE_M", "Route", "build_route", "shared_fraction", "short_legs"]

#: Two legs closer than this (m, in the planning plane) fly the same path; the planner widens
#: it to a tenth of the turn radius for the corridor test of alternatives.
SAME_PATH_TOLERANCE_M = 10.0


@dataclass(frozen=True, eq=False)
class Route:
    """One ranked route.

    Attributes
    ----------
    rank : int
        1 = best.
    nodes : ndarray of int64
        Graph node indices, start first, end last.
    edges : ndarray of int64
        Graph edge indices in flight order.
    lonlat : ndarray, shape (n, 2)
        Waypoints ``(lon, lat)`` degrees.
    cost : float
        Sum of the edge costs (eq. 2).
    cost_terms : dict of str to float
        Weighted, normalized contributions ``length``, ``aoi``, ``waypoints``, ``heading``;
        they sum to ``cost``.
    length_m : float
        Geodesic length of the legs (m); eq. 4 and the range check use it.
    flight_time_s : float
        ``track_length_m / cruise_speed_mps`` (s) (``length_m`` based without a track).
    turn_angles_deg : ndarray
        Heading change at each intermediate waypoint (deg).
    aois_visited : tuple of str
        Ids of the AOIs whose centres the route passes, in flight order.
    approach_azimuth_deg : float
        Geodesic direction of travel on arrival at the end (deg).
    min_clearance_m : float or None
        Least geodesic distance from the flown track (the legs when there is no track) to any
        original no-go zone, as a conservative lower bound (see
        :func:`~.track.track_clearance_m`); ``None`` without zones.
    track : Track or None
        The flown path (fillets of the turn radius at the waypoints); ``None`` for routes
        built without one (then the track properties fall back to the polyline).
    margin_entries : tuple of MarginEntry
        Arcs of the track that enter a drift-expanded or original no-go zone.
    """

    rank: int
    nodes: NDArray[np.int64]
    edges: NDArray[np.int64]
    lonlat: NDArray[np.float64]
    cost: float
    cost_terms: dict[str, float]
    length_m: float
    flight_time_s: float
    turn_angles_deg: NDArray[np.float64]
    aois_visited: tuple[str, ...]
    approach_azimuth_deg: float
    min_clearance_m: float | None
    track: Track | None = None
    margin_entries: tuple[MarginEntry, ...] = field(default=())

    @property
    def turn_radius_m(self) -> float:
        """Turn radius R the track is flown with (m); 0 without a track."""
        return 0.0 if self.track is None else self.track.turn_radius_m

    @property
    def tangent_lengths_m(self) -> NDArray[np.float64]:
        """Distance (m) before (and after) each intermediate waypoint where its arc starts
        (and ends); zeros without a track."""
        if self.track is None:
            return np.zeros(self.waypoint_count)
        return self.track.tangent_lengths_m

    @property
    def track_length_m(self) -> float:
        """Length of the flown path (m); ``length_m`` without a track."""
        return self.length_m if self.track is None else self.track.track_length_m

    @property
    def waypoint_count(self) -> int:
        """Number of intermediate waypoints (start and end excluded)."""
        return max(int(self.nodes.shape[0]) - 2, 0)


def shared_fraction(
    better_xy: NDArray[np.float64],
    route_xy: NDArray[np.float64],
    *,
    tolerance_m: float = SAME_PATH_TOLERANCE_M,
) -> float:
    """Fraction of a route's length that flies along a better route.

    Geometric, not by graph edges: a route that differs from a better one only by extra
    waypoints on the same straight legs shares all of its length with it.

    Parameters
    ----------
    better_xy, route_xy : ndarray, shape (n, 2)
        Waypoints of the two routes in the planning plane (m); legs are straight there.
    tolerance_m : float
        Distance (m) within which the route counts as on the better one.

    Returns
    -------
    float
        In [0, 1]. Complexity O((n + m) log(n + m)) (a buffer and an intersection).
    """
    line = shapely.linestrings(route_xy)
    total = float(shapely.length(line))
    if total <= 0.0:
        return 1.0
    corridor = shapely.buffer(shapely.linestrings(better_xy), tolerance_m)
    return min(float(shapely.length(shapely.intersection(line, corridor))) / total, 1.0)


def short_legs(route: Route, *, turn_radius_m: float) -> NDArray[np.int64]:
    """Indices of the legs too short for the turns at their ends.

    A turn of angle t flown on a circle of radius R starts R tan(t / 2) before its waypoint
    and ends as far after it; a leg needs the sum of that of its two ends (the start and the
    end have no turn). Geodesic leg lengths from the route's waypoints. O(n).
    """
    n = int(route.lonlat.shape[0]) - 1
    if n < 2:
        return np.zeros(0, dtype=np.int64)
    from .geodesy import geodesic_inverse

    ll = route.lonlat
    _, _, legs = geodesic_inverse(ll[:-1, 0], ll[:-1, 1], ll[1:, 0], ll[1:, 1])
    run_in = np.zeros(n + 1)
    run_in[1:-1] = turn_radius_m * np.tan(np.radians(np.minimum(route.turn_angles_deg, 179.0)) / 2)
    need = run_in[:-1] + run_in[1:]
    return np.flatnonzero(np.asarray(legs) + 1e-6 < need).astype(np.int64)


def turn_angles_deg(graph: Graph, edges: NDArray[np.int64]) -> NDArray[np.float64]:
    """Heading change at each junction of consecutive edges (deg). O(len(edges))."""
    if edges.shape[0] < 2:
        return np.zeros(0, dtype=np.float64)
    return angle_difference_deg(
        graph.azimuth_departure_deg[edges[1:]], graph.azimuth_arrival_deg[edges[:-1]]
    )


def build_route(
    *,
    rank: int,
    candidate: RouteCandidate,
    graph: Graph,
    costs: EdgeCosts,
    mission: Mission,
) -> Route:
    """Turn a search result into a :class:`Route`.

    The flown track is built with the vehicle's turn radius, its arcs densified to
    ``options.densify_m`` (``R / 20`` unset); ``flight_time_s`` and ``min_clearance_m`` are
    those of the track. Complexity O((n + m) log Z) for n legs, m track vertices and Z
    boundary vertices of the zones.
    """
    edges = np.asarray(candidate.edges, dtype=np.int64)
    nodes = np.asarray(candidate.nodes, dtype=np.int64)
    term_totals = costs.terms[edges].sum(axis=0)
    cost_terms = {name: float(v) for name, v in zip(TERM_NAMES, term_totals, strict=True)}
    length_m = float(graph.length_m[edges].sum())
    aoi_ids = tuple(
        mission.aois[int(graph.aoi_index[v])].id for v in nodes[1:-1] if graph.aoi_index[v] >= 0
    )
    track = build_track(
        graph.lonlat[nodes],
        turn_radius_m=mission.vehicle.turn_radius_m,
        densify_m=mission.options.densify_m,
    )
    clearance = track_clearance_m(track, graph.zones, graph.frame) if mission.nogo_zones else None
    entries = tuple(margin_entries(track, graph.zones, graph.frame)) if mission.nogo_zones else ()
    return Route(
        rank=rank,
        nodes=nodes,
        edges=edges,
        lonlat=graph.lonlat[nodes],
        cost=float(costs.total[edges].sum()),
        cost_terms=cost_terms,
        length_m=length_m,
        flight_time_s=track.track_length_m / mission.vehicle.cruise_speed_mps,
        turn_angles_deg=turn_angles_deg(graph, edges),
        aois_visited=aoi_ids,
        approach_azimuth_deg=float(graph.azimuth_arrival_deg[edges[-1]]),
        min_clearance_m=None if clearance is None else float(clearance),
        track=track,
        margin_entries=entries,
    )
