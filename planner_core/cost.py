"""The weighted edge cost of the paper's eq. 4, kept apart from the search.

    E = (W_L C1 + W_D C2 + W_N C3 + W_H C4) / (W_L + W_D + W_N + W_H)

with C1 = L_E / L_max (geodesic leg length over the maximum range), C2 = -D of the area of
interest at the edge's far node (0 otherwise), C3 = c / N_max, and, only for edges into the end
F when an approach azimuth is given, C4 = -(1 - |psi - psi_des| / delta_psi_max), psi being the
geodesic direction of travel on arrival at F. Edges into F whose deviation exceeds
delta_psi_max are infeasible (cost ``+inf``).

:class:`CostModel` holds the weights and parameters; :meth:`CostModel.edge_costs` evaluates all
edges at once. The search only ever sees the resulting arrays (as GraphHopper's ``Weighting``
is kept apart from its algorithms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .geodesy import angle_difference_deg

if TYPE_CHECKING:
    from .graph import Graph
    from .mission import Mission

__all__ = ["TERM_NAMES", "CostModel", "EdgeCosts", "mission_costs"]

#: Names of the four terms, in the column order of :attr:`EdgeCosts.terms`.
TERM_NAMES: tuple[str, str, str, str] = ("length", "aoi", "waypoints", "heading")


@dataclass(frozen=True, slots=True)
class EdgeCosts:
    """Costs of every edge of a graph.

    Attributes
    ----------
    terms : ndarray, shape (E, 4)
        Weighted, normalized contributions ``W_x C_x / sum(W)`` in :data:`TERM_NAMES` order;
        a route's term totals are column sums over its edges and add up to its cost.
    total : ndarray, shape (E,)
        Edge cost E (row sum of ``terms``), ``+inf`` where the edge is infeasible.
    feasible : ndarray of bool, shape (E,)
        False for edges into F outside the approach tolerance.
    approach_deviation_deg : ndarray, shape (E,)
        |psi - psi_des| for edges into F when an approach azimuth is given, NaN otherwise.
    """

    terms: NDArray[np.float64]
    total: NDArray[np.float64]
    feasible: NDArray[np.bool_]
    approach_deviation_deg: NDArray[np.float64]

    def without_aoi(self, where: NDArray[np.bool_] | None = None) -> EdgeCosts:
        """These costs with no AOI value collected on the edges ``where`` (None: on any).

        For the orders that must not count an AOI's value (the free order, whose search needs
        non-negative costs; the branches of an out-and-back plan that credit an AOI once).
        O(E).
        """
        terms = self.terms.copy()
        if where is None:
            terms[:, 1] = 0.0
        else:
            terms[where, 1] = 0.0
        total = terms.sum(axis=1)
        total[~self.feasible] = np.inf
        return EdgeCosts(terms, total, self.feasible, self.approach_deviation_deg)


@dataclass(frozen=True, slots=True)
class CostModel:
    """Weights and parameters of eq. 4.

    Parameters
    ----------
    weight_length, weight_aoi, weight_waypoints, weight_heading : float
        W_L, W_D, W_N, W_H (>= 0, not all zero).
    max_range_m : float
        L_max, normalizes C1 (m).
    max_waypoints : int
        N_max, normalizes C3.
    waypoint_constant : float
        c of C3.
    approach_azimuth_deg : float or None
        psi_des (deg clockwise from north); ``None`` disables C4 and the approach tolerance.
    approach_tolerance_deg : float
        delta_psi_max (deg), in (0, 180].
    """

    weight_length: float = 1.0
    weight_aoi: float = 0.0
    weight_waypoints: float = 0.0
    weight_heading: float = 0.0
    max_range_m: float = 1.0
    max_waypoints: int = 20
    waypoint_constant: float = 1.0
    approach_azimuth_deg: float | None = None
    approach_tolerance_deg: float = 90.0

    def __post_init__(self) -> None:
        weights = (self.weight_length, self.weight_aoi, self.weight_waypoints, self.weight_heading)
        if any(not math.isfinite(w) or w < 0 for w in weights) or sum(weights) <= 0:
            raise ValueError("weights must be finite, >= 0 and not all zero")
        if not self.max_range_m > 0 or self.max_waypoints < 1:
            raise ValueError("max_range_m must be > 0 and max_waypoints >= 1")
        if not 0 < self.approach_tolerance_deg <= 180:
            raise ValueError("approach_tolerance_deg must be in (0, 180]")

    @classmethod
    def from_mission(cls, mission: Mission) -> CostModel:
        """The cost model a mission asks for. O(1)."""
        w, o = mission.weights, mission.options
        return cls(
            weight_length=w.length,
            weight_aoi=w.aoi,
            weight_waypoints=w.waypoints,
            weight_heading=w.heading,
            max_range_m=mission.vehicle.max_range_m,
            max_waypoints=o.max_waypoints,
            waypoint_constant=o.waypoint_constant,
            approach_azimuth_deg=mission.approach_azimuth_deg,
            approach_tolerance_deg=mission.approach_tolerance_deg,
        )

    @property
    def weight_sum(self) -> float:
        """W_L + W_D + W_N + W_H."""
        return self.weight_length + self.weight_aoi + self.weight_waypoints + self.weight_heading

    def evaluate(
        self,
        *,
        length_m: NDArray[np.float64],
        aoi_value_at_dst: NDArray[np.float64],
        into_target: NDArray[np.bool_],
        azimuth_arrival_deg: NDArray[np.float64],
    ) -> EdgeCosts:
        """Evaluate eq. 4 on edge arrays.

        Parameters
        ----------
        length_m : ndarray, shape (E,)
            Geodesic leg lengths L_E (m).
        aoi_value_at_dst : ndarray, shape (E,)
            D of the AOI at each edge's far node, 0 where it is no AOI.
        into_target : ndarray of bool, shape (E,)
            True for edges ending at F.
        azimuth_arrival_deg : ndarray, shape (E,)
            Direction of travel on arrival at the far node (deg).

        Returns
        -------
        EdgeCosts
            Complexity O(E).
        """
        n = int(np.shape(length_m)[0])
        inv = 1.0 / self.weight_sum
        terms = np.zeros((n, 4), dtype=np.float64)
        terms[:, 0] = self.weight_length * inv * (np.asarray(length_m) / self.max_range_m)
        terms[:, 1] = -self.weight_aoi * inv * np.asarray(aoi_value_at_dst, dtype=np.float64)
        terms[:, 2] = self.weight_waypoints * inv * (self.waypoint_constant / self.max_waypoints)
        deviation = np.full(n, np.nan)
        feasible = np.ones(n, dtype=bool)
        if self.approach_azimuth_deg is not None:
            into = np.asarray(into_target, dtype=bool)
            dev = angle_difference_deg(azimuth_arrival_deg[into], self.approach_azimuth_deg)
            deviation[into] = dev
            feasible[into] = dev <= self.approach_tolerance_deg + 1e-9
            terms[into, 3] = -self.weight_heading * inv * (1.0 - dev / self.approach_tolerance_deg)
        total = terms.sum(axis=1)
        total[~feasible] = np.inf
        return EdgeCosts(
            terms=terms, total=total, feasible=feasible, approach_deviation_deg=deviation
        )

    def edge_costs(self, graph: Graph, aoi_values: NDArray[np.float64]) -> EdgeCosts:
        """Evaluate eq. 4 on every edge of ``graph``.

        Parameters
        ----------
        graph : Graph
        aoi_values : ndarray, shape (n_aois,)
            D of each mission AOI, indexed by ``graph.aoi_index``.

        Returns
        -------
        EdgeCosts
            Complexity O(E).
        """
        node_value = np.zeros(graph.n_nodes, dtype=np.float64)
        is_aoi = graph.aoi_index >= 0
        if np.any(is_aoi):
            node_value[is_aoi] = np.asarray(aoi_values, dtype=np.float64)[graph.aoi_index[is_aoi]]
        return self.evaluate(
            length_m=graph.length_m,
            aoi_value_at_dst=node_value[graph.dst],
            into_target=graph.dst == graph.n_nodes - 1,
            azimuth_arrival_deg=graph.azimuth_arrival_deg,
        )


def mission_costs(mission: Mission, graph: Graph) -> EdgeCosts:
    """Eq. 4 on every edge of a mission's graph: its weights, options and AOI values. O(E)."""
    aoi_values = np.array([a.value for a in mission.aois], dtype=np.float64)
    return CostModel.from_mission(mission).edge_costs(graph, aoi_values)
