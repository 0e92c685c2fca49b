"""Helpers shared by the graph tests: small missions built directly, examples loaded."""

from __future__ import annotations

import json
import pathlib
from typing import Any

import numpy as np
import pyproj
import shapely

from planner_core.mission import (
    AreaOfInterest,
    ManualWaypoint,
    Mission,
    NoGoZone,
    Options,
    Vehicle,
)

GEOD = pyproj.Geod(ellps="WGS84")
EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def load_example(name: str) -> Mission:
    """An example request document as a Mission (via service.request.parse_request)."""
    import pytest

    validation = pytest.importorskip("service.request")
    doc: Any = json.loads((EXAMPLES / name).read_text())
    return validation.parse_request(doc)  # type: ignore[no-any-return]


def square(lon: float, lat: float, half_deg: float) -> np.ndarray:
    """Closed lon/lat ring of a square of half-side ``half_deg`` degrees around (lon, lat)."""
    return np.array(
        [
            [lon - half_deg, lat - half_deg],
            [lon + half_deg, lat - half_deg],
            [lon + half_deg, lat + half_deg],
            [lon - half_deg, lat + half_deg],
            [lon - half_deg, lat - half_deg],
        ]
    )


def ring(points: list[tuple[float, float]]) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    return np.vstack([arr, arr[:1]])


def polygon_zone(
    zid: str, shell: list[tuple[float, float]], *holes: list[tuple[float, float]]
) -> NoGoZone:
    return NoGoZone(zid, ("zones", zid), polygons=((ring(shell), *(ring(h) for h in holes)),))


def circle_zone(zid: str, lon: float, lat: float, radius_m: float) -> NoGoZone:
    return NoGoZone(zid, ("zones", zid), circle=(lon, lat, radius_m))


def mission(
    start: tuple[float, float],
    end: tuple[float, float],
    *,
    zones: tuple[NoGoZone, ...] = (),
    aois: tuple[AreaOfInterest, ...] = (),
    waypoints: tuple[ManualWaypoint, ...] = (),
    max_range_factor: float = 1.4,
    turn_radius_m: float = 5000.0,
    drift_mps: float = 0.05,
    **options: Any,
) -> Mission:
    d = GEOD.inv(*start, *end)[2]
    veh = Vehicle(
        turn_radius_m=turn_radius_m,
        max_turn_deg=60.0,
        cruise_speed_mps=50.0,
        max_range_m=max_range_factor * d,
        nav_drift_mps=drift_mps,
        safety_factor=1.5,
    )
    return Mission(
        start=start,
        end=end,
        vehicle=veh,
        options=Options(**options),
        nogo_zones=zones,
        aois=aois,
        waypoints=waypoints,
        start_field=("mission", "features", 0),
        end_field=("mission", "features", 1),
    )


def geodesic_polyline_xy(
    frame: Any, lonlat_a: np.ndarray, lonlat_b: np.ndarray, n: int = 30
) -> list[np.ndarray]:
    """Legs densified along the true geodesic (Geod.npts), projected to the plane."""
    out = []
    for (lo1, la1), (lo2, la2) in zip(lonlat_a, lonlat_b, strict=True):
        pts = np.array([(lo1, la1), *GEOD.npts(lo1, la1, lo2, la2, n), (lo2, la2)])
        x, y = frame.to_xy(pts[:, 0], pts[:, 1])
        out.append(np.column_stack([x, y]))
    return out


def interior_overlap_m(lines_xy: list[np.ndarray], geom: shapely.Geometry) -> np.ndarray:
    """Length (m, plane) of each polyline inside ``geom``."""
    lines = shapely.linestrings(lines_xy)
    return np.asarray(shapely.length(shapely.intersection(lines, geom)))
