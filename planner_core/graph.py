"""The search graph (paper sections III-IV) as plain numpy arrays.

:func:`build_graph` runs the pipeline mission -> geodesy -> zones -> nodes -> edges and
returns a :class:`Graph`. Nodes are in the paper's sorted order: index 0 is the start I,
index ``n_nodes - 1`` the end F, and every edge goes forward (``src < dst``), so the graph
is a DAG whose topological order is the node index.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .edges import build_edges, sort_order
from .errors import Deadline, PlanWarning
from .geodesy import LocalFrame
from .nodes import RingSpacing, check_range, generate_nodes
from .zones import ExpandedZones, expand_zones

if TYPE_CHECKING:
    from .mission import Mission

__all__ = ["Graph", "build_graph"]


@dataclass(frozen=True, eq=False)
class Graph:
    """A forward-only search graph.

    Attributes
    ----------
    lonlat : ndarray, shape (N, 2)
        Node positions ``(lon, lat)`` degrees, sorted (0 = start, N-1 = end).
    xy : ndarray, shape (N, 2)
        Node positions in the mission's local plane (m), see :class:`~.geodesy.LocalFrame`.
    kinds : ndarray of int8, shape (N,)
        :class:`NodeKind` values.
    aoi_index : ndarray of int64, shape (N,)
        Index into ``Mission.aois`` for AOI nodes, else -1.
    waypoint_index : ndarray of int64, shape (N,)
        Index into ``Mission.waypoints`` for manual nodes, else -1.
    src, dst : ndarray of int64, shape (E,)
        Edge endpoints, ``src < dst``; edges sorted by ``(src, dst)``.
    length_m : ndarray, shape (E,)
        Geodesic length of each leg (m).
    azimuth_departure_deg : ndarray, shape (E,)
        Geodesic azimuth of travel leaving ``src`` (deg clockwise from north, [0, 360)).
    azimuth_arrival_deg : ndarray, shape (E,)
        Geodesic azimuth of travel arriving at ``dst`` (deg, [0, 360)).
    removed : dict of str to int
        Nodes removed and why: ``inside_nogo``, ``takeoff_clearance``, ``range_ellipse``
        (plus ``duplicate`` for coincident nodes).
    frame : LocalFrame
        The local projection used for planning.
    zones : ExpandedZones
        Original and expanded no-go geometry in the local plane.
    candidate_edges : int
        Forward pairs considered before the no-go test.
    timings_ms : dict of str to float
        Phase timings of the build (``zones``, ``nodes``, ``edges``).
    warnings : tuple of PlanWarning
        ``Mission.warnings`` followed by the build's own (``aoi-inside-nogo``,
        ``waypoint-inside-nogo``).
    generated_nodes : int
        Candidate nodes before removal.
    ring_spacing : RingSpacing or None
        Spacing of the regular rings and its source (``options.ring_spacing_m`` or the
        default rule of :func:`~.nodes.ring_spacing`); None for graphs built by hand.
    start_course_deg : float or None
        Course (deg) the vehicle flies at the start (``Mission.start_heading_deg``): the
        search's source course; None for a take-off.
    start_lead_m : float
        How far (m) before the start the vehicle flies its course straight
        (``Mission.start_lead_in_m``): the longest tangent of the fillet at the start.
    """

    lonlat: NDArray[np.float64]
    xy: NDArray[np.float64]
    kinds: NDArray[np.int8]
    aoi_index: NDArray[np.int64]
    waypoint_index: NDArray[np.int64]
    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    length_m: NDArray[np.float64]
    azimuth_departure_deg: NDArray[np.float64]
    azimuth_arrival_deg: NDArray[np.float64]
    removed: dict[str, int]
    frame: LocalFrame
    zones: ExpandedZones
    candidate_edges: int = 0
    timings_ms: dict[str, float] = field(default_factory=dict)
    warnings: tuple[PlanWarning, ...] = ()
    generated_nodes: int = 0
    ring_spacing: RingSpacing | None = None
    start_course_deg: float | None = None
    start_lead_m: float = 0.0

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return int(self.lonlat.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of edges E."""
        return int(self.src.shape[0])


def build_graph(mission: Mission, *, deadline: Deadline | None = None) -> Graph:
    """Build the search graph of a mission (paper sections III-IV).

    Parameters
    ----------
    mission : Mission
    deadline : Deadline, optional
        Checked between phases and between edge chunks.

    Returns
    -------
    Graph
        Nodes sorted (0 = I, N-1 = F), feasible forward edges with geodesic lengths and
        azimuths, removal counts, warnings and phase timings (ms).

    Raises
    ------
    InfeasibleMissionError
        ``"range"``: ``d(I, F) > vehicle.max_range_m``.
    MissionValidationError
        Start or end inside an expanded no-go zone; a feature too far from the mission
        centre for the local plane; an invalid polygon.
    ComputeBudgetExceededError
        ``"max_nodes"`` (grid too fine) or ``"time_budget_s"`` (deadline).

    Notes
    -----
    Complexity O(M log M) for M candidate nodes, plus O(N^2 P) array work for the edges
    (N surviving nodes, P merged no-go parts; see :mod:`.edges`), O(V) more for each of the
    few legs the wedge certificates leave undecided, and one inverse geodesic per feasible
    edge (split over two threads for large graphs).
    """
    dl = deadline if deadline is not None else Deadline()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    d_if = check_range(mission)
    frame = LocalFrame.for_endpoints(mission.start, mission.end)
    zones = expand_zones(mission, frame)
    t1 = time.perf_counter()
    timings["zones"] = (t1 - t0) * 1e3
    dl.check("zones")
    nodes = generate_nodes(mission, frame, zones, d_if_m=d_if)
    order = sort_order(nodes.lonlat, mission.start, mission.end, mission.vehicle.max_range_m)
    lonlat = nodes.lonlat[order]
    xy = nodes.xy[order]
    t2 = time.perf_counter()
    timings["nodes"] = (t2 - t1) * 1e3
    dl.check("nodes")
    edges = build_edges(lonlat, xy, zones, deadline=dl)
    timings["edges"] = (time.perf_counter() - t2) * 1e3
    return Graph(
        lonlat=lonlat,
        xy=xy,
        kinds=nodes.kinds[order],
        aoi_index=nodes.aoi_index[order],
        waypoint_index=nodes.waypoint_index[order],
        src=edges.src,
        dst=edges.dst,
        length_m=edges.length_m,
        azimuth_departure_deg=edges.azimuth_departure_deg,
        azimuth_arrival_deg=edges.azimuth_arrival_deg,
        removed=dict(nodes.removed),
        frame=frame,
        zones=zones,
        candidate_edges=edges.candidate_edges,
        timings_ms=timings,
        warnings=tuple(mission.warnings) + nodes.warnings,
        generated_nodes=nodes.generated,
        ring_spacing=nodes.ring_spacing,
        start_course_deg=mission.start_heading_deg,
        start_lead_m=mission.start_lead_in_m,
    )
