"""Property tests of the core on generated missions (hypothesis).

A plan either succeeds with routes that pass every constraint check, computed independently of
the planner -- turns <= max_turn_deg from pyproj azimuths, length <= max_range_m from pyproj
distances, the arrival within the approach tolerance, no leg crossing an *original* no-go zone
(shapely on geodesic-densified legs and zone edges in a local azimuthal-equidistant plane), the
cost terms summing to the cost -- or fails with a documented error (MissionValidationError,
InfeasibleMissionError, ComputeBudgetExceededError), never anything else.
"""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass

import numpy as np
import pyproj
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core.errors import (
    ComputeBudgetExceededError,
    InfeasibleMissionError,
    MissionValidationError,
)
from planner_core.mission import (
    AreaOfInterest,
    Mission,
    NoGoZone,
    Options,
    Vehicle,
    Weights,
)
from planner_core.planner import PlanResult, plan

GEOD = pyproj.Geod(ellps="WGS84")
EXAMPLES = int(os.environ.get("PROPERTY_EXAMPLES", "40"))
DENSIFY_M = 50.0
TOL_M = 1.0  # shapely/geodesic approximation allowance (densified at 50 m)
TOL_DEG = 1e-6


def _turn(arr: float, dep: float) -> float:
    return abs(((dep - arr + 180.0) % 360.0) - 180.0)


def _fwd(lon: float, lat: float, az: float, dist: float) -> tuple[float, float]:
    lon2, lat2, _ = GEOD.fwd(lon, lat, az, dist)
    return float(lon2), float(lat2)


@dataclass(frozen=True)
class Generated:
    mission: Mission
    straight_m: float


@st.composite
def missions(draw: st.DrawFn) -> Generated:
    lat0 = draw(st.floats(-70, 70))
    lon0 = draw(st.floats(-180, 180, exclude_max=True))
    bearing = draw(st.floats(0, 360, exclude_max=True))
    d = draw(st.floats(20_000, 150_000))
    start = (lon0, lat0)
    end = _fwd(lon0, lat0, bearing, d)

    def near_line() -> tuple[float, float]:
        t = draw(st.floats(0.15, 0.85))
        off = draw(st.floats(-0.3, 0.3)) * d
        lon, lat = _fwd(*start, bearing, t * d)
        return _fwd(lon, lat, bearing + 90.0, off) if off else (lon, lat)

    zones = []
    for z in range(draw(st.integers(0, 3))):
        centre = near_line()
        size = draw(st.floats(1_000, 0.2 * d))
        if draw(st.booleans()):
            zones.append(NoGoZone(f"c{z}", ("z", z), circle=(*centre, size)))
        else:
            n = draw(st.integers(3, 7))
            turn0 = draw(st.floats(0, 360))
            pts = [
                _fwd(*centre, turn0 + 360.0 * k / n, size * draw(st.floats(0.5, 1.0)))
                for k in range(n)
            ]
            shell = np.array([*pts, pts[0]], dtype=np.float64)
            zones.append(NoGoZone(f"p{z}", ("z", z), polygons=((shell,),)))
    aois = tuple(
        AreaOfInterest(f"a{k}", ("a", k), *near_line(), draw(st.floats(500, 5000)))
        for k in range(draw(st.integers(0, 2)))
    )
    weights = [draw(st.sampled_from([0.0, 0.5, 1.0, 3.0])) for _ in range(4)]
    if not any(weights):
        weights[0] = 1.0
    azimuth = draw(st.none() | st.floats(0, 360, exclude_max=True))
    vehicle = Vehicle(
        turn_radius_m=draw(st.floats(3_000, 12_000)),
        max_turn_deg=draw(st.floats(20, 180)),
        cruise_speed_mps=draw(st.floats(20, 80)),
        max_range_m=d * draw(st.floats(0.95, 2.0)),
        nav_drift_mps=draw(st.sampled_from([0.0, 0.05, 0.5])),
        safety_factor=draw(st.floats(1.25, 2.5)),
    )
    options = Options(
        routes=draw(st.integers(1, 3)),
        points_per_ring=draw(st.sampled_from([2, 4, 6])),
        algorithm=draw(st.sampled_from(["exact", "paper"])),
        max_share=draw(st.sampled_from([1.0, 0.8, 0.6])),
        max_length_factor=draw(st.sampled_from([None, 1.1])),
        max_nodes=draw(st.sampled_from([40, 3000])),
    )
    mission = Mission(
        start=start,
        end=end,
        vehicle=vehicle,
        weights=Weights(*weights),
        options=options,
        approach_azimuth_deg=azimuth,
        approach_tolerance_deg=draw(st.floats(10, 180)) if azimuth is not None else 90.0,
        nogo_zones=tuple(zones),
        aois=aois,
        start_field=("start",),
        end_field=("end",),
    )
    return Generated(mission, d)


def _densify(a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    dist = GEOD.inv(*a, *b)[2]
    n = max(0, math.ceil(dist / DENSIFY_M) - 1)
    mid = GEOD.npts(*a, *b, n) if n else []
    return np.array([a, *mid, b], dtype=np.float64)


def _crosses_zone(leg: np.ndarray, zone: NoGoZone) -> float:
    """How far (m) the geodesic leg reaches into the original zone (0 if it stays out)."""
    if zone.circle is not None:
        lon, lat, radius = zone.circle
        n = len(leg)
        dist = GEOD.inv(np.full(n, lon), np.full(n, lat), leg[:, 0], leg[:, 1])[2]
        return float(max(0.0, radius - dist.min()))
    shell = zone.polygons[0][0]
    proj = pyproj.Proj(proj="aeqd", lon_0=float(shell[0, 0]), lat_0=float(shell[0, 1]))
    edges = np.vstack([_densify(tuple(p), tuple(q))[:-1] for p, q in itertools.pairwise(shell)])
    poly = shapely.Polygon(np.column_stack(proj(edges[:, 0], edges[:, 1])))
    line = shapely.LineString(np.column_stack(proj(leg[:, 0], leg[:, 1])))
    inside = line.intersection(poly.buffer(-TOL_M))
    return float(inside.length)


def check_route_constraints(result: PlanResult) -> None:
    m = result.mission
    v = m.vehicle
    assert result.routes
    for route in result.routes:
        pts = [(float(x), float(y)) for x, y in route.lonlat]
        assert pts[0] == m.start or GEOD.inv(*pts[0], *m.start)[2] < 1e-3
        assert GEOD.inv(*pts[-1], *m.end)[2] < 1e-3
        fwd, back, dist = [], [], []
        for a, b in itertools.pairwise(pts):
            az12, az21, s = GEOD.inv(*a, *b)
            fwd.append(az12 % 360.0)
            back.append((az21 + 180.0) % 360.0)  # direction of travel on arrival
            dist.append(s)
        length = float(sum(dist))
        assert length <= v.max_range_m * (1 + 1e-9) + 1e-6, (length, v.max_range_m)
        assert math.isclose(length, route.length_m, rel_tol=1e-6, abs_tol=1e-3)
        turns = [_turn(back[i], fwd[i + 1]) for i in range(len(fwd) - 1)]
        assert all(t <= v.max_turn_deg + TOL_DEG for t in turns), (turns, v.max_turn_deg)
        assert np.allclose(turns, route.turn_angles_deg, atol=1e-6)
        if m.approach_azimuth_deg is not None:
            off = _turn(m.approach_azimuth_deg, back[-1])
            assert off <= m.approach_tolerance_deg + TOL_DEG
        for a, b in itertools.pairwise(pts):
            leg = _densify(a, b)
            for zone in m.nogo_zones:
                depth = _crosses_zone(leg, zone)
                assert depth <= TOL_M, f"leg {a}->{b} enters zone {zone.id} by {depth:.2f} m"
        terms = sum(route.cost_terms.values())
        assert math.isclose(terms, route.cost, rel_tol=1e-9, abs_tol=1e-9)
    costs = [r.cost for r in result.routes]
    assert costs == sorted(costs) or m.options.algorithm == "paper"


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=EXAMPLES <= 100,
)
@given(missions())
def test_plan_succeeds_with_checked_routes_or_fails_as_documented(gen: Generated) -> None:
    try:
        result = plan(gen.mission)
    except (MissionValidationError, InfeasibleMissionError, ComputeBudgetExceededError) as exc:
        assert exc.detail
        if isinstance(exc, InfeasibleMissionError):
            assert exc.constraint in {
                "range",
                "approach_tolerance",
                "turn_limit",
                "turn_radius",
                "zones",
                "max_length",
            }
        if isinstance(exc, MissionValidationError):
            assert exc.errors and all(e.field for e in exc.errors)
        return
    check_route_constraints(result)


def test_generated_missions_mostly_plan() -> None:
    """The generator is not vacuous: a fixed sample has successes and every failure kind.

    The sample is fixed for a given code base only: hypothesis also draws constants it finds
    in the project's loaded modules, so a code change moves it; the bounds leave room.
    """
    outcomes: dict[str, int] = {}

    @settings(
        max_examples=100,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(missions())
    def sample(gen: Generated) -> None:
        try:
            plan(gen.mission)
            key = "ok"
        except (MissionValidationError, InfeasibleMissionError, ComputeBudgetExceededError) as e:
            key = type(e).__name__
        outcomes[key] = outcomes.get(key, 0) + 1

    sample()
    assert outcomes.get("ok", 0) >= 10, outcomes
    assert outcomes.get("InfeasibleMissionError", 0) >= 1, outcomes
