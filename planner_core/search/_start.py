"""The first leg of a re-plan in flight: which edges may leave the source, at what tangent.

A :class:`~.problem.SearchProblem` with :attr:`~.problem.SearchProblem.source_course_deg`
starts at a vehicle already flying that course (the planner's commit point, see
:mod:`planner_core.heading`). The source is then a corner like any waypoint: the "incoming
edge" is the course. An edge ``b`` leaving the source is admissible when

- it is usable and its departure lies within ``alpha`` of the course (``_turn(dep_b,
  course) <= alpha``, the kernels' turn formula);
- in fillet mode, the fillet from the course onto ``b``, of tangent ``t = R tan(turn / 2)``
  (m), starts at most :attr:`~.problem.SearchProblem.source_lead_m` before the source (on
  the straight the vehicle flies towards it), fits ``b`` (``t <= L_b``, the kernels' relative
  slack) and is clear of the source's obstacles: ``t`` within the source's clearance, else
  the directional clearances, else the exact arc distance above the tolerance (the tests of
  every fillet in :mod:`._fillet`).

The searches start their labels from these tangents (``inf``: not a first leg), so the
turn at the end of the first leg sees the tangent its start already spent, as at every
other leg. O(out-degree of the source) in one compiled loop.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._numba import jit as _jit
from ._fillet import FIT_REL, _clear, _tangent
from ._kernels import _turn

if TYPE_CHECKING:
    from .problem import SearchProblem

__all__ = ["source_tangents"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def _source_tangents_py(
    s0: int,
    s1: int,
    v: int,
    course: float,
    alpha: float,
    lead: float,
    edges: tuple[BoolArray, FloatArray, FloatArray],
    fillet: tuple[float, float, FloatArray, FloatArray, IntArray, FloatArray],
    out: FloatArray,
) -> None:
    """``out[b - s0]`` for the source ``v``'s edges ``s0 .. s1 - 1`` (module docstring);
    ``fillet = (R, tol, clearance, dir_clearance, seg_ptr, seg)``, ``R = 0``: point mode."""
    usable, length, dep = edges
    radius, tol, clear, dirc, seg_ptr, seg = fillet
    for b in range(s0, s1):
        out[b - s0] = np.inf
        if not usable[b]:
            continue
        turn = _turn(dep[b], course)
        if turn > alpha:
            continue
        if radius <= 0.0:
            out[b - s0] = 0.0
            continue
        t = _tangent(turn, radius)
        if t > lead or t > length[b] * (1.0 + FIT_REL):
            continue
        if t > clear[v] and not _clear(v, course, dep[b], t, radius, dirc, seg_ptr, seg, tol):
            continue
        out[b - s0] = t


_source_tangents = _jit(_source_tangents_py)


def source_tangents(problem: SearchProblem, alpha_deg: float) -> FloatArray:
    """Tangent (m) of each edge leaving the source, ``inf`` where it cannot be the first leg.

    See :meth:`~.problem.SearchProblem.source_tangents`. O(out-degree of the source).
    """
    p = problem
    s0, s1 = int(p.out_ptr[p.source]), int(p.out_ptr[p.source + 1])
    out = np.full(s1 - s0, np.inf)
    if p.source_course_deg is None:
        out[p.usable[s0:s1]] = 0.0
        return out
    turns = p.turns
    n = p.n_nodes
    radius = 0.0 if turns is None else float(turns.turn_radius_m)
    fillet = (
        radius,
        1e-3 if turns is None else float(turns.tolerance_m),
        np.full(n, math.inf) if turns is None else turns.clearance_m,
        np.full((n, 1), math.inf) if turns is None else turns.dir_clearance_m,
        np.zeros(n + 1, dtype=np.int64) if turns is None else turns.seg_ptr,
        np.zeros((0, 4)) if turns is None else turns.seg,
    )
    edges = (p.usable, p.length_m, p.azimuth_departure_deg)
    _source_tangents(
        s0, s1, int(p.source), float(p.source_course_deg), float(alpha_deg),
        float(p.source_lead_m), edges, fillet, out,
    )  # fmt: skip
    return out
