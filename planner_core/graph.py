"""The search graph (paper sections III-IV) as plain numpy arrays.

:func:`build_graph` runs the pipeline mission -> geodesy -> zones -> nodes -> edges and
returns a :class:`Graph`. Nodes are in the paper's sorted order: index 0 is the start I,
index ``n_nodes - 1`` the end F, and every edge goes forward (``src < dst``), so the graph
is a DAG whose topological order is the node index.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .geodesy import LocalFrame
    from .zones import ExpandedZones

__all__ = ["Graph", "NodeKind", "build_graph"]


class NodeKind(enum.IntEnum):
    """What a node is (the ``kinds`` array holds these values)."""

    START = 0
    END = 1
    REGULAR = 2
    NOGO_VERTEX = 3
    AOI = 4
    WAYPOINT = 5

    @property
    def label(self) -> str:
        """Lower-case name used in responses (``"nogo_vertex"``)."""
        return self.name.lower()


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

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return int(self.lonlat.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of edges E."""
        return int(self.src.shape[0])


def build_graph(mission: object, **kwargs: object) -> Graph:  # pragma: no cover - placeholder
    """Build the search graph of a mission (implemented with the nodes and edges modules)."""
    raise NotImplementedError
