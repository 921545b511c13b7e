"""Layer 1, geodesy: WGS84 geodetic <-> ECEF and UTM, by properties (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saropt.geodesy import (
    WGS84_A,
    WGS84_B,
    ecef_to_geodetic,
    enu_basis,
    geodetic_to_ecef,
    lonlat_to_utm,
    utm_epsg,
    utm_to_lonlat,
    utm_zone,
)

#: round-trip tolerance on the ground [m] (issue 2: below 1 mm everywhere)
ROUND_TRIP_M = 1e-3
#: UTM forward/back tolerance [m] (pyproj's Poisson/Krueger series is ~nm accurate)
UTM_ROUND_TRIP_M = 1e-6

lons = st.floats(-180.0, 180.0, allow_nan=False)
lats = st.floats(-90.0, 90.0, allow_nan=False)
#: from a deep trench to beyond geostationary orbit [m]
heights = st.floats(-1.1e4, 4.0e7, allow_nan=False)


def _ecef_dist(a, b):
    return np.sqrt(sum((np.asarray(x) - np.asarray(y)) ** 2 for x, y in zip(a, b)))


@settings(max_examples=300, deadline=None)
@given(lons, lats, heights)
def test_round_trip_below_1mm(lon, lat, h):
    xyz = geodetic_to_ecef(lon, lat, h)
    lon2, lat2, h2 = ecef_to_geodetic(*xyz)
    # compared in ECEF: longitude is arbitrary at the poles
    assert _ecef_dist(xyz, geodetic_to_ecef(lon2, lat2, h2)) < ROUND_TRIP_M
    assert abs(h2 - h) < ROUND_TRIP_M
    assert -180.0 < lon2 <= 180.0
    # latitude error as an arc on the ellipsoid [m]
    assert abs(lat2 - lat) * np.pi / 180 * WGS84_A < ROUND_TRIP_M


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.0e4, 1.0e4, allow_nan=False), lons, st.sampled_from([-90.0, 90.0]))
def test_poles(h, lon, lat):
    x, y, z = geodetic_to_ecef(lon, lat, h)
    assert np.hypot(x, y) < 1e-6  # on the axis
    assert z == pytest.approx(np.sign(lat) * (WGS84_B + h), abs=1e-6)
    lon2, lat2, h2 = ecef_to_geodetic(x, y, z)
    assert lat2 == pytest.approx(lat, abs=1e-12)
    assert h2 == pytest.approx(h, abs=ROUND_TRIP_M)


@pytest.mark.parametrize("lon", [180.0, -180.0, np.nextafter(180.0, 0.0), -179.9999999])
def test_antimeridian(lon):
    lon2, lat2, h2 = ecef_to_geodetic(*geodetic_to_ecef(lon, 12.5, 100.0))
    # same meridian, reported in (-180, 180]
    assert -180.0 < lon2 <= 180.0
    d = (lon2 - lon + 180.0) % 360.0 - 180.0
    assert abs(d) * np.pi / 180 * WGS84_A < ROUND_TRIP_M
    assert h2 == pytest.approx(100.0, abs=ROUND_TRIP_M)


def test_known_points():
    # equator / prime meridian, equator / 90 E, north pole: textbook values
    assert np.allclose(geodetic_to_ecef(0.0, 0.0, 0.0), (WGS84_A, 0.0, 0.0), atol=1e-9)
    assert np.allclose(geodetic_to_ecef(90.0, 0.0, 10.0), (0.0, WGS84_A + 10.0, 0.0), atol=1e-8)
    assert np.allclose(geodetic_to_ecef(0.0, 90.0, 0.0), (0.0, 0.0, WGS84_B), atol=1e-8)


def test_scalars_and_arrays_agree():
    rng = np.random.default_rng(10)
    lon = rng.uniform(-180, 180, (4, 5))
    lat = rng.uniform(-90, 90, (4, 5))
    h = rng.uniform(-100, 9000, (4, 5))
    xa, ya, za = geodetic_to_ecef(lon, lat, h)
    assert xa.shape == (4, 5)
    lo_a, la_a, h_a = ecef_to_geodetic(xa, ya, za)
    assert lo_a.shape == la_a.shape == h_a.shape == (4, 5)
    for idx in [(0, 0), (3, 4), (2, 1)]:
        xs = geodetic_to_ecef(float(lon[idx]), float(lat[idx]), float(h[idx]))
        assert all(np.shape(v) == () for v in xs)
        assert np.allclose(xs, (xa[idx], ya[idx], za[idx]), rtol=0, atol=0)
        gs = ecef_to_geodetic(*xs)
        assert all(np.shape(v) == () for v in gs)
        assert np.allclose(gs, (lo_a[idx], la_a[idx], h_a[idx]), rtol=0, atol=1e-12)
    # broadcasting: one height for a grid
    x1, _, _ = geodetic_to_ecef(lon, lat, 0.0)
    assert x1.shape == (4, 5)


@settings(max_examples=100, deadline=None)
@given(st.floats(-179.9, 179.9), st.floats(-79.5, 83.5))
def test_utm_round_trip(lon, lat):
    epsg = utm_epsg(lon, lat)
    e, n = lonlat_to_utm(lon, lat, epsg)
    assert 100_000 < e < 900_000  # inside its own zone, far from the false easting limits
    lon2, lat2 = utm_to_lonlat(e, n, epsg)
    e2, n2 = lonlat_to_utm(lon2, lat2, epsg)
    assert np.hypot(e2 - e, n2 - n) < UTM_ROUND_TRIP_M


def test_utm_zones_and_axis_order():
    assert utm_zone(11.58, 48.14) == 32 and utm_epsg(11.58, 48.14) == 32632  # Munich
    assert utm_zone(13.40, 52.52) == 33 and utm_epsg(13.40, 52.52) == 32633  # Berlin
    assert utm_epsg(-58.6, -34.5) == 32721  # Buenos Aires, south
    assert utm_zone(180.0, 0.0) == 1 and utm_zone(-180.0, 0.0) == 1
    assert utm_zone(179.99, 0.0) == 60
    assert utm_zone(5.0, 60.0) == 32  # Norway exception
    assert utm_zone(10.0, 78.0) == 33  # Svalbard exception
    # (lon, lat) in, (easting, northing) out: zone 32 central meridian 9 E
    e, n = lonlat_to_utm(9.0, 48.0, 32632)
    assert e == pytest.approx(500_000.0, abs=1e-6) and 5.3e6 < n < 5.4e6
    ea, na = lonlat_to_utm(np.array([9.0, 11.5]), np.array([48.0, 48.1]), 32632)
    assert ea.shape == (2,) and ea[0] == pytest.approx(e, abs=1e-9)


def test_enu_basis_orthonormal_and_up():
    R = enu_basis(11.5, 48.1)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)
    # "up" is the ellipsoid normal: the direction of a height change
    a = np.array(geodetic_to_ecef(11.5, 48.1, 0.0))
    b = np.array(geodetic_to_ecef(11.5, 48.1, 1.0))
    assert np.allclose(b - a, R[2], atol=1e-9)
    # east is the direction of increasing longitude
    c = np.array(geodetic_to_ecef(11.5 + 1e-6, 48.1, 0.0))
    assert np.dot(c - a, R[0]) > 0.99 * np.linalg.norm(c - a)
