"""Write ``paper_scenario.json``, ``dense_scenario.json`` and ``drone_scenario.json``
(deterministic; re-run to regenerate).

The scenario mirrors section VII of the paper: a 3 x 3 degree area (lon 10..13, lat 44..47),
start I near the south-west corner, end F near the north-east corner, 8 no-go zones and 20
areas of interest.

How the numbers come about (no randomness):

- I = (10.25, 44.25), F = (12.75, 46.75); ``max_range_m`` = 1.4 x the geodesic |IF|, rounded
  to the km.
- Zones are hand-placed on or near the diagonal I-F so that the straight line is blocked:
  ``nogo-1`` an L-shaped (concave) polygon, ``nogo-2`` a U-shaped (concave) polygon
  opening to the south (towards I), ``nogo-3`` a square with a square hole (an AOI sits in
  the hole), ``nogo-4`` and ``nogo-5`` geodesic circles, ``nogo-6`` a triangle,
  ``nogo-7`` a MultiPolygon of two rectangles, ``nogo-8`` a pentagon
  overlapping circle ``nogo-4`` (their expansions merge).
- AOIs: ``aoi-1`` sits in the hole of ``nogo-3``, ``aoi-2`` in the bay of the U ``nogo-2``,
  ``aoi-3`` just behind (north-east of) the L ``nogo-1``. The rest are the first points of
  the 2-D Halton sequence (bases 2 and 3) scaled to lon 10.1..12.9, lat 44.1..46.9, skipping
  points within 0.05 deg of a zone's bounding box or within 20 km of I or F. Values
  ``0.3 + 0.7 * halton_5(k)``; radii ``2000 + 1000 * (k % 4)`` m.
- Vehicle as in the paper: turn radius 5 km, max turn 60 deg, 50 m/s; drift 0.05 m/s,
  safety factor 1.5. Weights: AOIs only (W_L=0, W_D=1, W_N=0, W_H=0); 3 routes.
- The dense scenario is the same mission with ``ring_spacing_m`` and ``points_per_ring``
  chosen to give about 2,000 nodes (about 2 million forward candidate pairs).
- The drone scenario is a 3 km multirotor hop at drone scale (turn radius 5 m, max turn
  90 deg, 10 m/s, no drift, ``max_range_m`` 1.5 x |IF|) with default options: 10 small no-go
  zones (8 polygons of 40..120 m, 2 circles of 35 and 50 m radius) placed on or beside the
  straight line at a tenth of it apart, alternately to its left and right, so that the route
  must weave. Its default ring spacing is derived from its size (57.3 m, not 5 m).

Usage: ``python examples/make_examples.py`` (writes next to this file).
"""

from __future__ import annotations

import json
import math
import pathlib
from typing import Any

from pyproj import Geod

GEOD = Geod(ellps="WGS84")
HERE = pathlib.Path(__file__).resolve().parent

START = (10.25, 44.25)
END = (12.75, 46.75)

Ring = list[list[float]]


def _closed(points: list[tuple[float, float]]) -> Ring:
    ring = [[round(x, 6), round(y, 6)] for x, y in points]
    return [*ring, ring[0]]


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _zones() -> list[dict[str, Any]]:
    """The 8 no-go features: (id, geometry, extra properties)."""
    l_shape = [
        (10.8, 44.8),
        (11.3, 44.8),
        (11.3, 44.95),
        (10.95, 44.95),
        (10.95, 45.3),
        (10.8, 45.3),
    ]
    # U opening to the south (roughly towards I): a 0.4 x 0.35 deg block minus a bay.
    u_shape = [
        (11.55, 45.35),
        (11.65, 45.35),
        (11.65, 45.55),
        (11.85, 45.55),
        (11.85, 45.35),
        (11.95, 45.35),
        (11.95, 45.7),
        (11.55, 45.7),
    ]
    zones: list[dict[str, Any]] = [
        {"id": "nogo-1", "geometry": {"type": "Polygon", "coordinates": [_closed(l_shape)]}},
        {"id": "nogo-2", "geometry": {"type": "Polygon", "coordinates": [_closed(u_shape)]}},
        {
            "id": "nogo-3",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    _closed(_rect(12.0, 45.9, 12.45, 46.3)),
                    _closed(list(reversed(_rect(12.1, 46.0, 12.35, 46.2)))),
                ],
            },
        },
        {
            "id": "nogo-4",
            "geometry": {"type": "Point", "coordinates": [11.3, 45.9]},
            "radius_m": 15000.0,
        },
        {
            "id": "nogo-5",
            "geometry": {"type": "Point", "coordinates": [12.1, 45.15]},
            "radius_m": 20000.0,
        },
        {
            "id": "nogo-6",
            "geometry": {
                "type": "Polygon",
                "coordinates": [_closed([(10.5, 45.5), (10.9, 45.7), (10.6, 46.0)])],
            },
        },
        {
            "id": "nogo-7",
            "geometry": {
                "type": "MultiPolygon",
                "coordinates": [
                    [_closed(_rect(12.45, 45.4, 12.75, 45.6))],
                    [_closed(_rect(11.4, 44.4, 11.7, 44.6))],
                ],
            },
        },
        {
            "id": "nogo-8",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    _closed(
                        [(11.4, 45.95), (11.7, 46.0), (11.75, 46.2), (11.5, 46.3), (11.35, 46.15)]
                    )
                ],
            },
        },
    ]
    return zones


def _halton(index: int, base: int) -> float:
    f, r = 1.0, 0.0
    while index > 0:
        f /= base
        r += f * (index % base)
        index //= base
    return r


def _bbox(geometry: dict[str, Any], radius_m: float | None) -> tuple[float, float, float, float]:
    if geometry["type"] == "Point":
        lon, lat = geometry["coordinates"]
        pts = [GEOD.fwd(lon, lat, az, radius_m)[:2] for az in (0.0, 90.0, 180.0, 270.0)]
    elif geometry["type"] == "Polygon":
        pts = [tuple(p) for p in geometry["coordinates"][0]]
    else:
        pts = [tuple(p) for poly in geometry["coordinates"] for p in poly[0]]
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    return min(xs), min(ys), max(xs), max(ys)


def _aois(zones: list[dict[str, Any]]) -> list[tuple[float, float, float, float]]:
    """20 AOIs as (lon, lat, radius_m, value)."""
    fixed = [
        (12.225, 46.1, 3000.0, 0.9),  # in the hole of nogo-3
        (11.75, 45.45, 2500.0, 0.8),  # in the bay of the U nogo-2
        (11.05, 45.1, 3000.0, 0.7),  # behind the L nogo-1
    ]
    boxes = [_bbox(z["geometry"], z.get("radius_m")) for z in zones]
    out = list(fixed)
    k = 1
    while len(out) < 20:
        lon = 10.1 + 2.8 * _halton(k, 2)
        lat = 44.1 + 2.8 * _halton(k, 3)
        value = 0.3 + 0.7 * _halton(k, 5)
        radius = 2000.0 + 1000.0 * (k % 4)
        k += 1
        m = 0.05
        if any(b[0] - m <= lon <= b[2] + m and b[1] - m <= lat <= b[3] + m for b in boxes):
            continue
        if min(GEOD.inv(lon, lat, *p)[2] for p in (START, END)) < 20000.0:
            continue
        out.append((round(lon, 6), round(lat, 6), radius, round(value, 3)))
    return out


def paper_document() -> dict[str, Any]:
    """The request document of the paper-scale scenario."""
    zones = _zones()
    features: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "id": "start",
            "geometry": {"type": "Point", "coordinates": list(START)},
            "properties": {"role": "start"},
        },
        {
            "type": "Feature",
            "id": "end",
            "geometry": {"type": "Point", "coordinates": list(END)},
            "properties": {"role": "end"},
        },
    ]
    for z in zones:
        props: dict[str, Any] = {"role": "nogo"}
        if "radius_m" in z:
            props["radius_m"] = z["radius_m"]
        features.append(
            {"type": "Feature", "id": z["id"], "geometry": z["geometry"], "properties": props}
        )
    for i, (lon, lat, radius, value) in enumerate(_aois(zones), start=1):
        features.append(
            {
                "type": "Feature",
                "id": f"aoi-{i}",
                "geometry": {"type": "Point", "coordinates": [lon, lat]},
                "properties": {"role": "aoi", "radius_m": radius, "value": value},
            }
        )
    dist_if = GEOD.inv(*START, *END)[2]
    return {
        "mission": {"type": "FeatureCollection", "features": features},
        "vehicle": {
            "turn_radius_m": 5000.0,
            "max_turn_deg": 60.0,
            "cruise_speed_mps": 50.0,
            "max_range_m": float(round(1.4 * dist_if, -3)),
            "nav_drift_mps": 0.05,
            "safety_factor": 1.5,
        },
        "weights": {"length": 0.0, "aoi": 1.0, "waypoints": 0.0, "heading": 0.0},
        "options": {"routes": 3},
    }


#: Grid of the dense scenario (about 2,000 nodes after removals).
DENSE_RING_SPACING_M = 1900.0
DENSE_POINTS_PER_RING = 16


def dense_document() -> dict[str, Any]:
    """The paper scenario with a finer grid (about 2,000 nodes)."""
    doc = paper_document()
    doc["options"] = {
        "routes": 3,
        "ring_spacing_m": DENSE_RING_SPACING_M,
        "points_per_ring": DENSE_POINTS_PER_RING,
    }
    return doc


DRONE_START = (8.54, 47.37)
#: (fraction of |IF| along the line, lateral offset m (+ = right of travel), shape, size m)
DRONE_ZONES: tuple[tuple[float, float, str, float], ...] = (
    (0.08, 0.0, "square", 60.0),
    (0.17, 40.0, "circle", 35.0),
    (0.27, -30.0, "triangle", 90.0),
    (0.36, 20.0, "rect", 80.0),
    (0.45, 0.0, "square", 120.0),
    (0.55, -45.0, "circle", 50.0),
    (0.64, 35.0, "triangle", 70.0),
    (0.73, -10.0, "rect", 100.0),
    (0.82, 25.0, "square", 40.0),
    (0.91, -20.0, "l", 90.0),
)


def _drone_shape(lon: float, lat: float, heading: float, shape: str, size: float) -> Ring:
    """A polygon around (lon, lat), axes along / across ``heading``; vertices by GEOD.fwd."""
    h = size / 2.0
    local = {
        "square": [(-h, -h), (h, -h), (h, h), (-h, h)],
        "rect": [(-0.4 * h, -h), (0.4 * h, -h), (0.4 * h, h), (-0.4 * h, h)],
        "triangle": [(-h, -h), (h, -h), (0.0, h)],
        "l": [(-h, -h), (h, -h), (h, -0.2 * h), (-0.2 * h, -0.2 * h), (-0.2 * h, h), (-h, h)],
    }[shape]
    pts = []
    for along, across in local:
        dist = (along**2 + across**2) ** 0.5
        az = heading + math.degrees(math.atan2(across, along))
        pts.append(GEOD.fwd(lon, lat, az, dist)[:2])
    return _closed(pts)


def drone_document() -> dict[str, Any]:
    """A 3 km multirotor hop (turn radius 5 m) through 10 small zones; default options."""
    heading = 60.0
    end_lon, end_lat, _ = GEOD.fwd(*DRONE_START, heading, 3000.0)
    end = (round(end_lon, 6), round(end_lat, 6))
    features: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "id": "start",
            "geometry": {"type": "Point", "coordinates": list(DRONE_START)},
            "properties": {"role": "start"},
        },
        {
            "type": "Feature",
            "id": "end",
            "geometry": {"type": "Point", "coordinates": list(end)},
            "properties": {"role": "end"},
        },
    ]
    for k, (frac, offset, shape, size) in enumerate(DRONE_ZONES, start=1):
        lon, lat, _ = GEOD.fwd(*DRONE_START, heading, frac * 3000.0)
        if offset:
            lon, lat, _ = GEOD.fwd(lon, lat, heading + 90.0, offset)
        if shape == "circle":
            geometry: dict[str, Any] = {
                "type": "Point",
                "coordinates": [round(lon, 6), round(lat, 6)],
            }
            props: dict[str, Any] = {"role": "nogo", "radius_m": size}
        else:
            geometry = {
                "type": "Polygon",
                "coordinates": [_drone_shape(lon, lat, heading, shape, size)],
            }
            props = {"role": "nogo"}
        features.append(
            {"type": "Feature", "id": f"zone-{k}", "geometry": geometry, "properties": props}
        )
    dist_if = GEOD.inv(*DRONE_START, *end)[2]
    return {
        "mission": {"type": "FeatureCollection", "features": features},
        "vehicle": {
            "turn_radius_m": 5.0,
            "max_turn_deg": 90.0,
            "cruise_speed_mps": 10.0,
            "max_range_m": float(round(1.5 * dist_if)),
        },
        "weights": {"length": 1.0},
        "options": {"routes": 3},
    }


def main() -> None:
    for name, doc in (
        ("paper_scenario", paper_document()),
        ("dense_scenario", dense_document()),
        ("drone_scenario", drone_document()),
    ):
        path = HERE / f"{name}.json"
        path.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {path} ({len(doc['mission']['features'])} features)")


if __name__ == "__main__":
    main()
