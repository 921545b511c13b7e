"""Range-Doppler model: real geolocation grids, round trips, synthetic geometry, errors."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saropt.errors import InputError, OutsideValidityError
from saropt.geodesy import SPEED_OF_LIGHT, ecef_to_geodetic
from saropt.sensors.orbit import to_seconds
from saropt.sensors.range_doppler import (
    COL_TOL,
    ROW_TOL,
    Polynomial1D,
    RangeDopplerModel,
)
from saropt.sensors.sar_synthetic import synthetic_model
from tests.conftest import shared_file

S1 = "sar/sentinel1"
S1_S3 = (S1, "S1A_S3_SLC__1SDV_20210401T152855_20210401T152914_037258_04638E_6001.SAFE",
         "annotation", "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml")
S1_GRD = (S1, "S1B_IW_GRDH_1SDV_20211223T051122_20211223T051147_030148_039993_5371.SAFE",
          "annotation", "s1b-iw-grd-vv-20211223t051122-20211223t051147-030148-039993-001.xml")
S1_IW = (S1, "S1B_IW_SLC__1SDV_20210401T052622_20210401T052650_026269_032297_EFA4.SAFE",
         "annotation", "s1b-iw1-slc-vv-20210401t052624-20210401t052649-026269-032297-004.xml")

#: issue 3: the rigorous model reproduces the ESA geolocation grid within 0.01 line ...
GRID_LINE_TOL = 0.01
#: ... and 0.01 range sample
GRID_SAMPLE_TOL = 0.01


def _load(parts, **kw):
    from saropt.io.sentinel1 import read_s1_annotation

    return read_s1_annotation(shared_file(*parts), **kw)


def _grid_residuals(model, grid):
    """(line, sample) residuals of projecting the grid against its annotated times."""
    row, col = model.project(grid["longitude"], grid["latitude"], grid["height"])
    t = to_seconds(grid["azimuth_time"], model.orbit.epoch)
    col_ref = model.col_of_range(0.5 * SPEED_OF_LIGHT * grid["slant_range_time"], t)
    return row - model.row_of_time(t), col - col_ref


@pytest.mark.realdata
@pytest.mark.parametrize("parts, kw, n_points", [
    (S1_S3, {}, 945),          # StripMap S3 SLC, the primary real-orbit case
    (S1_GRD, {}, 210),         # IW GRD through the grsr polynomials
    (S1_IW, {"burst": 3}, 42),  # IW SLC, one burst
])
def test_sentinel1_geolocation_grid(parts, kw, n_points):
    model, meta = _load(parts, **kw)
    grid = meta["geolocation_grid"]
    assert grid["line"].size == n_points
    dl, ds = _grid_residuals(model, grid)
    assert np.abs(dl).max() < GRID_LINE_TOL
    assert np.abs(ds).max() < GRID_SAMPLE_TOL


@pytest.mark.realdata
def test_sentinel1_localize_round_trip_and_incidence():
    model, meta = _load(S1_S3)
    grid = meta["geolocation_grid"]
    lon, lat = model.localize(grid["line"], grid["pixel"], grid["height"])
    row, col = model.project(lon, lat, grid["height"])
    assert np.abs(row - grid["line"]).max() < ROW_TOL
    assert np.abs(col - grid["pixel"]).max() < COL_TOL
    # the annotated incidence angle: ours (on the ellipsoid normal) is 0.016-0.017 deg
    # below ESA's everywhere (measured; ESA's exact convention is not in the annotation),
    # so check the level to 0.02 deg and the variation across the swath to 0.002 deg
    diff = model.incidence_angle(grid["line"], grid["pixel"], grid["height"]) - \
        grid["incidence_angle"]
    assert np.abs(diff).max() < 0.02
    assert np.ptp(diff) < 0.002


def tsx_like(look_side="right", ascending=True):
    """A TerraSAR-X spotlight-like geometry over Munich (paper Table 1: 22.99 deg)."""
    return synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=22.99, rows=2000, cols=1800,
                           line_interval=1.0e-4, range_pixel_spacing_m=0.91,
                           wavelength_m=SPEED_OF_LIGHT / 9.65e9, look_side=look_side,
                           ascending=ascending, height_range=(300.0, 1800.0))


@pytest.mark.parametrize("look_side, ascending", [("right", True), ("left", False)])
def test_synthetic_round_trip(look_side, ascending):
    model = tsx_like(look_side, ascending)
    rng = np.random.default_rng(3)
    row = rng.uniform(-100, 2100, 300)
    col = rng.uniform(-100, 1900, 300)
    h = rng.uniform(-100, 2000, 300)
    lon, lat = model.localize(row, col, h)
    r2, c2 = model.project(lon, lat, h)
    assert np.abs(r2 - row).max() < ROW_TOL
    assert np.abs(c2 - col).max() < COL_TOL
    # the centre pixel sees the aimed point
    r0, c0 = model.project(11.57, 48.14, 520.0)
    assert r0 == pytest.approx(999.5, abs=ROW_TOL) and c0 == pytest.approx(899.5, abs=COL_TOL)
    # off-nadir of the design
    geo = model.look_geometry(999.5, 899.5, 520.0)
    down = -geo.position / np.linalg.norm(geo.position)
    assert np.degrees(np.arccos(geo.look @ down)) == pytest.approx(22.99, abs=1e-6)


def test_localize_satisfies_the_three_equations():
    model = tsx_like()
    row, col, h = np.array([10.0, 1500.0]), np.array([1700.0, 3.0]), np.array([0.0, 1234.5])
    x, y, z = model.localize_ecef(row, col, h)
    tgt = np.stack([x, y, z], -1)
    pos, vel = model.sensor_state(row)
    d = tgt - pos
    assert np.linalg.norm(d, axis=-1) == pytest.approx(model.slant_range(col), abs=1e-6)
    assert np.abs(np.einsum("ij,ij->i", d, vel)).max() < 1e-3  # zero Doppler [m^2/s]
    assert ecef_to_geodetic(x, y, z)[2] == pytest.approx(h, abs=1e-4)


def test_shapes_broadcast():
    model = tsx_like()
    lon, _lat = model.localize(np.array([[0.0], [100.0]]), np.array([0.0, 50.0, 90.0]), 500.0)
    assert lon.shape == (2, 3)
    r, c = model.project(11.57, 48.14, 520.0)
    assert np.shape(r) == () and np.shape(c) == ()


def test_doppler_centroid_shifts_azimuth():
    zd = tsx_like()
    f_dc = 300.0  # Hz
    sq = RangeDopplerModel(zd.orbit, first_line_time=zd.first_line_time,
                           line_interval=zd.line_interval, rows=zd.rows, cols=zd.cols,
                           wavelength_m=zd.wavelength_m, near_range_m=zd.near_range_m,
                           range_pixel_spacing_m=zd.range_pixel_spacing_m,
                           doppler_centroid=Polynomial1D((f_dc,)))
    lon, lat = sq.localize(1000.0, 900.0, 500.0)
    r, c = sq.project(lon, lat, 500.0)
    assert r == pytest.approx(1000.0, abs=ROW_TOL) and c == pytest.approx(900.0, abs=COL_TOL)
    # the same point seen at zero Doppler: along-track shift = lambda f R / (2 v) [m]
    r0, _ = zd.project(lon, lat, 500.0)
    pos, vel = zd.sensor_state(1000.0)
    tgt = np.stack(zd.localize_ecef(1000.0, 900.0, 500.0))
    # effective velocity^2 of a curved geometry: v_sat * v_ground ~ v^2 |T| / |S|
    v2 = (vel @ vel) * np.linalg.norm(tgt) / np.linalg.norm(pos)
    shift_rows = zd.wavelength_m * f_dc * zd.slant_range(900.0) / (2 * v2) / zd.line_interval
    assert abs(r0 - 1000.0) == pytest.approx(shift_rows, rel=0.02)


def test_scene_outside_the_orbit_is_an_error():
    model = tsx_like()
    with pytest.raises(OutsideValidityError):
        RangeDopplerModel(model.orbit, first_line_time=model.orbit.interval[1] - 0.1,
                          line_interval=1e-4, rows=5000, cols=10, wavelength_m=0.031,
                          near_range_m=6e5, range_pixel_spacing_m=1.0)
    with pytest.raises(OutsideValidityError):
        model.localize(1e7, 0.0, 0.0)


def test_bad_parameters_are_errors():
    model = tsx_like()
    base = {"first_line_time": model.first_line_time, "line_interval": 1e-4, "rows": 10,
            "cols": 10, "wavelength_m": 0.031}
    with pytest.raises(InputError, match="near_range_m"):
        RangeDopplerModel(model.orbit, **base)
    with pytest.raises(InputError, match="look side"):
        RangeDopplerModel(model.orbit, **base, near_range_m=6e5, range_pixel_spacing_m=1.0,
                          look_side="up")


@pytest.mark.parametrize("doppler", [None, Polynomial1D((150.0, -2e6), reference=3.8e-3)])
def test_numba_kernels_match_numpy_reference(doppler):
    zd = tsx_like()
    model = RangeDopplerModel(zd.orbit, first_line_time=zd.first_line_time,
                              line_interval=zd.line_interval, rows=zd.rows, cols=zd.cols,
                              wavelength_m=zd.wavelength_m, near_range_m=zd.near_range_m,
                              range_pixel_spacing_m=zd.range_pixel_spacing_m,
                              doppler_centroid=doppler)
    rng = np.random.default_rng(11)
    row, col, h = rng.uniform(0, 2000, 200), rng.uniform(0, 1800, 200), rng.uniform(0, 2e3, 200)
    lon, lat = model.localize(row, col, h)
    lon_ref, lat_ref = model.localize(row, col, h, use_numba=False)
    assert np.abs(lon - lon_ref).max() < 1e-10 and np.abs(lat - lat_ref).max() < 1e-10
    r, c = model.project(lon, lat, h)
    r_ref, c_ref = model.project(lon, lat, h, use_numba=False)
    assert np.abs(r - r_ref).max() < ROW_TOL and np.abs(c - c_ref).max() < COL_TOL
    assert np.abs(r - row).max() < ROW_TOL and np.abs(c - col).max() < COL_TOL


@pytest.mark.realdata
def test_numba_matches_numpy_on_ground_range_products():
    model, meta = _load(S1_GRD)
    g = meta["geolocation_grid"]
    a = model.project(g["longitude"], g["latitude"], g["height"])
    b = model.project(g["longitude"], g["latitude"], g["height"], use_numba=False)
    assert np.abs(a[0] - b[0]).max() < ROW_TOL and np.abs(a[1] - b[1]).max() < COL_TOL
    lon, lat = model.localize(g["line"], g["pixel"], g["height"])
    lon2, lat2 = model.localize(g["line"], g["pixel"], g["height"], use_numba=False)
    assert np.abs(lon - lon2).max() < 1e-10 and np.abs(lat - lat2).max() < 1e-10



@functools.lru_cache(maxsize=1)
def _tsx_cached():
    return tsx_like()


@settings(max_examples=40, deadline=None)
@given(row=st.floats(-500, 2500), col=st.floats(-500, 2300), h=st.floats(-400, 8000))
def test_round_trip_property(row, col, h):
    """localize then project returns the pixel, anywhere near the image, at any height."""
    model = _tsx_cached()
    lon, lat = model.localize(row, col, h)
    r, c = model.project(lon, lat, h)
    assert abs(float(r) - row) < ROW_TOL and abs(float(c) - col) < COL_TOL
