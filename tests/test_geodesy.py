"""LocalFrame and geodesic helpers against pyproj's Geod (independent oracle)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.errors import MissionValidationError
from planner_core.geodesy import GEOD, LocalFrame, geodesic_inverse, geodesic_midpoint


def test_inverse_matches_geod_and_ranges() -> None:
    rng = np.random.default_rng(1)
    lon1, lat1 = rng.uniform(-180, 180, 200), rng.uniform(-80, 80, 200)
    lon2, lat2 = rng.uniform(-180, 180, 200), rng.uniform(-80, 80, 200)
    dep, arr, dist = geodesic_inverse(lon1, lat1, lon2, lat2)
    az12, az21, d = GEOD.inv(lon1, lat1, lon2, lat2)
    assert np.allclose(dist, d)
    assert np.all((dep >= 0) & (dep < 360) & (arr >= 0) & (arr < 360))
    assert np.allclose(np.cos(np.radians(dep - az12)), 1.0)
    # arrival azimuth = direction of travel: a step further along the geodesic
    lo, la, _ = GEOD.fwd(lon2, lat2, arr, np.ones_like(arr))
    _, _, d_more = GEOD.inv(lon1, lat1, lo, la)
    assert np.allclose(d_more - d, 1.0, atol=1e-3)
    assert np.allclose(np.cos(np.radians(arr - (az21 + 180))), 1.0)


@pytest.mark.parametrize(
    ("start", "end"),
    [
        ((10.0, 65.0), (20.6, 65.0)),
        ((179.5, -10.0), (-179.5, -9.0)),
        ((10.25, 44.25), (12.75, 46.75)),
    ],
)
def test_geodesics_are_straight_lines(start: tuple[float, float], end: tuple[float, float]) -> None:
    frame = LocalFrame.for_endpoints(start, end)
    pts = np.array([start, *GEOD.npts(*start, *end, 200), end])
    x, y = frame.to_xy(pts[:, 0], pts[:, 1])
    a, b = np.array([x[0], y[0]]), np.array([x[-1], y[-1]])
    u = (b - a) / np.linalg.norm(b - a)
    off = (x - a[0]) * u[1] - (y - a[1]) * u[0]
    assert np.max(np.abs(off)) < 1e-3  # metres
    lon, lat = frame.to_lonlat(x, y)
    _, _, err = GEOD.inv(lon, lat, pts[:, 0], pts[:, 1])
    assert np.max(err) < 1e-6


@settings(max_examples=30, deadline=None)
@given(
    lat0=st.floats(-80, 80),
    dist=st.floats(0, 2_000_000),
    az=st.floats(0, 360),
    az2=st.floats(0, 360),
)
def test_scale_bound_bounds_plane_overstatement(
    lat0: float, dist: float, az: float, az2: float
) -> None:
    frame = LocalFrame(30.0, lat0)
    lon, lat, _ = GEOD.fwd(30.0, lat0, az, dist)
    lon2, lat2, _ = GEOD.fwd(lon, lat, az2, 100.0)
    x, y = frame.to_xy([lon, lon2], [lat, lat2])
    k = np.hypot(x[1] - x[0], y[1] - y[0]) / 100.0
    assert 1.0 - 1e-6 <= k <= frame.scale_bound(max(np.hypot(x, y)))


def test_midpoint_across_antimeridian() -> None:
    lon, lat = geodesic_midpoint(179.5, 0.0, -179.5, 0.0)
    assert abs(abs(lon) - 180.0) < 1e-6 and abs(lat) < 1e-6


def test_check_lonlat_rejects_far_points_with_pointer() -> None:
    frame = LocalFrame(10.0, 45.0)
    x, y = frame.check_lonlat(11.0, 45.0, field=("p",), what="thing")
    assert np.isfinite(x).all() and np.isfinite(y).all()
    with pytest.raises(MissionValidationError) as err:
        frame.check_lonlat(
            [11.0, 60.0], [45.0, 10.0], field=("mission", "features", 4), what="no-go zone 'z'"
        )
    assert err.value.errors[0].field == ("mission", "features", 4)
    assert "'z'" in err.value.errors[0].detail
    with pytest.raises(MissionValidationError):
        frame.check_lonlat(float("nan"), 45.0, field=("p",), what="thing")


@pytest.mark.parametrize("threads", ["2", "1"])
def test_inverse_two_thread_split_is_identical_and_leaves_inputs(
    threads: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from planner_core.geodesy import PARALLEL_MIN_PAIRS, THREADS_ENV

    monkeypatch.setenv(THREADS_ENV, threads)  # the worker pool sets 1; both paths identical

    rng = np.random.default_rng(7)
    n = 2 * PARALLEL_MIN_PAIRS + 3
    lon1, lat1 = rng.uniform(-180, 180, n), rng.uniform(-80, 80, n)
    lon2, lat2 = rng.uniform(-180, 180, n), rng.uniform(-80, 80, n)
    before = [x.copy() for x in (lon1, lat1, lon2, lat2)]
    dep, arr, dist = geodesic_inverse(lon1, lat1, lon2, lat2)
    for x, y in zip((lon1, lat1, lon2, lat2), before, strict=True):
        assert np.array_equal(x, y)
    az12, az21, d = GEOD.inv(lon1, lat1, lon2, lat2)
    assert np.array_equal(dist, d)
    assert np.array_equal(dep, np.where(np.mod(az12, 360.0) >= 360.0, 0.0, np.mod(az12, 360.0)))
    ref_arr = np.mod(az21 + 180.0, 360.0)
    assert np.array_equal(arr, np.where(ref_arr >= 360.0, 0.0, ref_arr))
    # broadcasting a scalar start, and 2-D shapes, through the split path
    _, _, dist2 = geodesic_inverse(10.0, 45.0, lon2.reshape(-1, 1), lat2.reshape(-1, 1))
    assert dist2.shape == (n, 1)
    _, _, d2 = GEOD.inv(np.full(n, 10.0), np.full(n, 45.0), lon2, lat2)
    assert np.array_equal(dist2.ravel(), d2)
