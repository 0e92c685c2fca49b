"""WGS84 geodesics and the mission's local plane (paper section IV, step 1).

The planner works in PROJ's gnomonic projection on the WGS84 ellipsoid
(``+proj=gnom +ellps=WGS84``), which is Karney's ellipsoidal gnomonic: a geodesic is a
straight line in it to well under a millimetre over several hundred kilometres. Legs and
polygon edges are geodesics, so segment tests in this plane are tests of the legs as flown.

The gnomonic scale factor is 1 at the centre and grows away from it, so plane distances
overstate true (geodesic) distances; :meth:`LocalFrame.scale_bound` gives an upper bound of
the scale factor within a plane radius, used to make no-go expansion conservative and
clearance estimates safe.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import overload

import numpy as np
import pyproj
from numpy.typing import ArrayLike, NDArray

from .errors import FieldError, FieldPath, MissionValidationError

__all__ = [
    "GEOD",
    "MAX_FRAME_RADIUS_M",
    "PARALLEL_MIN_PAIRS",
    "THREADS_ENV",
    "LocalFrame",
    "angle_difference_deg",
    "geodesic_forward",
    "geodesic_inverse",
    "geodesic_midpoint",
    "wrap_longitude_deg",
]

#: The WGS84 ellipsoid's geodesic solver (Karney's algorithms, vectorized).
GEOD = pyproj.Geod(ellps="WGS84")

#: Inverse problems from which :func:`geodesic_inverse` uses two threads.
PARALLEL_MIN_PAIRS = 8192

#: Environment variable capping the planner's threads (``1``: never split a batch). A pool
#: of planner processes, one per core, sets it to 1: the pool is the parallelism there.
THREADS_ENV = "PLANNER_CORE_THREADS"

#: Farthest distance (m) from the frame centre at which features are accepted.
MAX_FRAME_RADIUS_M = 2_500_000.0

#: Radius (m) of the scale bound ``1 + (r / R)**2``; smaller than the WGS84 semi-minor axis
#: (6 356 752 m) so that the bound exceeds the measured ellipsoidal gnomonic scale everywhere
#: within :data:`MAX_FRAME_RADIUS_M` (measured margin > 3e-4 at 2500 km, any latitude).
_SCALE_RADIUS_M = 6_350_000.0


def _arr(value: ArrayLike) -> NDArray[np.float64]:
    return np.atleast_1d(np.asarray(value, dtype=np.float64))


def _inv_in_place(
    lon1: NDArray[np.float64],
    lat1: NDArray[np.float64],
    lon2: NDArray[np.float64],
    lat2: NDArray[np.float64],
) -> None:
    """``GEOD.inv`` writing (az12, az21, s12) into ``lon1``, ``lat1``, ``lon2``.

    Arrays of at least :data:`PARALLEL_MIN_PAIRS` are split in two halves solved
    concurrently (``Geod.inv`` releases the GIL), unless :data:`THREADS_ENV` is ``1``; each
    half is written in place, so the result is identical to one call.
    """
    n = lon1.shape[0]
    if n < PARALLEL_MIN_PAIRS or os.environ.get(THREADS_ENV, "2").strip() == "1":
        GEOD.inv(lon1, lat1, lon2, lat2, inplace=True)
        return
    h = n // 2
    failure: list[BaseException] = []

    def _second_half() -> None:
        try:
            GEOD.inv(lon1[h:], lat1[h:], lon2[h:], lat2[h:], inplace=True)
        except BaseException as exc:  # pragma: no cover - re-raised below
            failure.append(exc)

    worker = threading.Thread(target=_second_half, name="geodesic-inverse", daemon=True)
    worker.start()
    try:
        GEOD.inv(lon1[:h], lat1[:h], lon2[:h], lat2[:h], inplace=True)
    finally:
        worker.join()
    if failure:  # pragma: no cover
        raise failure[0]


def geodesic_inverse(
    lon1: ArrayLike, lat1: ArrayLike, lon2: ArrayLike, lat2: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Solve the inverse geodesic problem on WGS84, vectorized.

    Parameters
    ----------
    lon1, lat1, lon2, lat2 : array_like
        Endpoints (deg), broadcastable to one shape.

    Returns
    -------
    azimuth_departure_deg : ndarray
        Direction of travel leaving point 1 (deg clockwise from north, [0, 360)).
    azimuth_arrival_deg : ndarray
        Direction of travel arriving at point 2 (the back azimuth + 180, [0, 360)).
    distance_m : ndarray
        Geodesic distance (m).

    Notes
    -----
    Complexity O(n); about 0.6 us per pair on one core, split over two threads from
    :data:`PARALLEL_MIN_PAIRS` pairs.
    """
    a, b, c, d = np.broadcast_arrays(_arr(lon1), _arr(lat1), _arr(lon2), _arr(lat2))
    shape = a.shape
    # private contiguous copies: the solver overwrites the first three with its results
    az12 = np.array(a, dtype=np.float64, order="C").reshape(-1)
    az21 = np.array(b, dtype=np.float64, order="C").reshape(-1)
    dist = np.array(c, dtype=np.float64, order="C").reshape(-1)
    lat2_c = np.ascontiguousarray(d, dtype=np.float64).reshape(-1)
    _inv_in_place(az12, az21, dist, lat2_c)
    dep = np.mod(az12, 360.0)
    arr = az21
    arr += 180.0
    np.mod(arr, 360.0, out=arr)
    # mod can return 360.0 for tiny negative inputs
    dep[dep >= 360.0] = 0.0
    arr[arr >= 360.0] = 0.0
    return dep.reshape(shape), arr.reshape(shape), dist.reshape(shape)


def geodesic_forward(
    lon: ArrayLike, lat: ArrayLike, azimuth_deg: ArrayLike, distance_m: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Solve the direct geodesic problem on WGS84, vectorized.

    Parameters
    ----------
    lon, lat : array_like
        Start points (deg).
    azimuth_deg : array_like
        Departure azimuth (deg clockwise from north).
    distance_m : array_like
        Distance to travel (m).

    Returns
    -------
    lon, lat : ndarray
        End points (deg), longitude in [-180, 180].

    Notes
    -----
    Complexity O(n).
    """
    a, b, c, d = np.broadcast_arrays(_arr(lon), _arr(lat), _arr(azimuth_deg), _arr(distance_m))
    lon2, lat2, _ = GEOD.fwd(
        np.ascontiguousarray(a),
        np.ascontiguousarray(b),
        np.ascontiguousarray(c),
        np.ascontiguousarray(d),
    )
    return np.asarray(lon2, dtype=np.float64), np.asarray(lat2, dtype=np.float64)


def angle_difference_deg(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Smallest absolute difference between azimuths, ``|((a - b + 180) mod 360) - 180|``.

    The one angle formula of the planner: the turn between an arriving leg (azimuth ``b``)
    and the departing one (``a``), and an arrival's deviation from a desired heading.

    Parameters
    ----------
    a, b : array_like
        Azimuths (deg); broadcast against each other.

    Returns
    -------
    ndarray of float64
        Differences in [0, 180] (deg). Complexity O(size).
    """
    diff = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    out: NDArray[np.float64] = np.abs(np.remainder(diff + 180.0, 360.0) - 180.0)
    return out


@overload
def wrap_longitude_deg(lon_deg: float) -> float: ...
@overload
def wrap_longitude_deg(lon_deg: NDArray[np.float64]) -> NDArray[np.float64]: ...
def wrap_longitude_deg(lon_deg: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Longitudes (deg, a number or an array) brought into [-180, 180). O(size)."""
    return (lon_deg + 180.0) % 360.0 - 180.0


def geodesic_midpoint(lon1: float, lat1: float, lon2: float, lat2: float) -> tuple[float, float]:
    """Point halfway along the geodesic between two points (antimeridian-safe). O(1)."""
    dep, _, dist = geodesic_inverse(lon1, lat1, lon2, lat2)
    lon, lat = geodesic_forward(lon1, lat1, dep, dist / 2.0)
    return float(lon[0]), float(lat[0])


@dataclass(frozen=True, eq=False)
class LocalFrame:
    """The ellipsoidal gnomonic plane centred on a mission.

    Parameters
    ----------
    lon0_deg, lat0_deg : float
        Centre of the projection (deg).

    Notes
    -----
    ``x`` points east and ``y`` north at the centre; units are metres. Geodesics map to
    straight lines. The scale factor ``k`` (plane length / true length of a short element) is
    1 at the centre, at least 1 everywhere and at most :meth:`scale_bound` within a plane
    radius ``r``.
    """

    lon0_deg: float
    lat0_deg: float
    _tr: pyproj.Transformer = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # a pipeline avoids the CRS database lookup of from_crs (0.1 ms instead of 12 ms)
        pipeline = (
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            f"+step +proj=gnom +lat_0={self.lat0_deg!r} +lon_0={self.lon0_deg!r} +ellps=WGS84"
        )
        object.__setattr__(self, "_tr", pyproj.Transformer.from_pipeline(pipeline))

    @classmethod
    def for_endpoints(cls, start: Sequence[float], end: Sequence[float]) -> LocalFrame:
        """Frame centred on the geodesic midpoint of start and end. O(1)."""
        lon, lat = geodesic_midpoint(float(start[0]), float(start[1]), float(end[0]), float(end[1]))
        return cls(lon, lat)

    def to_xy(
        self, lon: ArrayLike, lat: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Project ``(lon, lat)`` degrees to plane ``(x, y)`` metres. O(n).

        Points the projection cannot represent come back as ``inf``/``nan``; use
        :meth:`check_lonlat` on user input first.
        """
        x, y = self._tr.transform(_arr(lon), _arr(lat), errcheck=False)
        return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)

    def to_lonlat(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Unproject plane ``(x, y)`` metres to ``(lon, lat)`` degrees ([-180, 180]). O(n)."""
        lon, lat = self._tr.transform(_arr(x), _arr(y), errcheck=False, direction="INVERSE")
        return np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)

    @staticmethod
    def scale_bound(radius_m: float | NDArray[np.float64]) -> float:
        """Upper bound of the scale factor anywhere within plane radius ``radius_m`` (m).

        ``1 + (r / 6 350 000 m)**2``; the spherical gnomonic's radial scale is
        ``1 + (r / R)**2`` and the ellipsoidal one stays below the bound (checked numerically
        at latitudes 0..85 deg up to 2500 km). Complexity O(n) for an array (its max is used).
        """
        r = float(np.max(np.abs(np.asarray(radius_m, dtype=np.float64))))
        return 1.0 + (r / _SCALE_RADIUS_M) ** 2

    def check_lonlat(
        self,
        lon: ArrayLike,
        lat: ArrayLike,
        *,
        field: FieldPath,
        what: str,
        max_radius_m: float = MAX_FRAME_RADIUS_M,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Project user coordinates, rejecting those too far from the centre.

        Parameters
        ----------
        lon, lat : array_like
            Coordinates (deg).
        field : tuple of str or int
            Path of the feature (``FieldPath``), for the error.
        what : str
            Name of the feature in the message (e.g. ``"no-go zone 'nogo-3'"``).
        max_radius_m : float
            Largest accepted geodesic distance from the frame centre (m).

        Returns
        -------
        x, y : ndarray
            Plane coordinates (m).

        Raises
        ------
        MissionValidationError
            A point is non-finite, farther than ``max_radius_m`` from the centre, or cannot
            be projected.

        Notes
        -----
        Complexity O(n).
        """
        lo, la = np.broadcast_arrays(_arr(lon), _arr(lat))
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(la))):
            raise MissionValidationError([FieldError(field, f"{what} has non-finite coordinates")])
        if np.any(np.abs(la) > 90.0):
            raise MissionValidationError([FieldError(field, f"{what} has a latitude beyond 90")])
        _, _, dist = geodesic_inverse(self.lon0_deg, self.lat0_deg, lo, la)
        far = float(np.max(dist)) if dist.size else 0.0
        if far > max_radius_m:
            raise MissionValidationError(
                [
                    FieldError(
                        field,
                        f"{what} lies {far / 1000:.0f} km from the mission centre "
                        f"({self.lon0_deg:.4f}, {self.lat0_deg:.4f}); the planner's local plane "
                        f"accepts features within {max_radius_m / 1000:.0f} km",
                    )
                ]
            )
        x, y = self.to_xy(lo, la)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise MissionValidationError(
                [FieldError(field, f"{what} cannot be projected to the mission's local plane")]
            )
        return x, y
