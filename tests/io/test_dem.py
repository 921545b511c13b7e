"""saropt.io.dem: vertical datum rules, SRTM .hgt voids, geoid -> ellipsoid, bilinear sampler."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest
import rasterio
from affine import Affine

from saropt.errors import InputError
from saropt.geoid import egm96_undulation
from saropt.io.dem import DEM, read_dem, sample_dem, write_dem
from saropt.io.raster import write_raster
from tests.conftest import shared_file

#: float32 storage of heights of a few hundred metres [m]
FLOAT32_TOL_M = 1e-3
#: 1 arc-second post spacing [deg]
ARCSEC = 1.0 / 3600.0
#: bilinear interpolation reproduces a plane to rounding [m]
PLANE_TOL_M = 1e-9


def _plane(rows=40, cols=50, lon0=11.5, lat0=48.2):
    tr = Affine(ARCSEC, 0, lon0, 0, -ARCSEC, lat0)
    c, r = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    lon, lat = tr.a * c + tr.c, tr.e * r + tr.f
    h = 500.0 + 3000.0 * (lon - lon0) - 2000.0 * (lat - lat0)
    return h, tr, lon, lat


def test_write_read_egm96_converts_to_ellipsoid(tmp_path):
    h, tr, lon, lat = _plane()
    h[3, 4] = np.nan
    write_dem(tmp_path / "srtm.tif", h, tr)  # EGM96 heights, the SRTM convention
    with rasterio.open(tmp_path / "srtm.tif") as src:
        assert src.crs.to_epsg() == 9707  # WGS 84 + EGM96 height
        assert src.nodata == -32768
    dem = read_dem(tmp_path / "srtm.tif")
    assert dem.crs.to_epsg() == 4326 and dem.transform == tr
    assert np.isnan(dem.heights[3, 4]) and np.isnan(dem.heights).sum() == 1
    ok = np.isfinite(h)
    expected = h + egm96_undulation(lon, lat)
    np.testing.assert_allclose(dem.heights[ok], expected[ok], atol=FLOAT32_TOL_M)
    # Munich: the geoid is ~47 m above the ellipsoid, so ellipsoidal heights are larger
    assert 45.0 < np.nanmean(dem.heights - h) < 49.0


def test_write_read_ellipsoid_unchanged(tmp_path):
    h, tr, _, _ = _plane()
    write_dem(tmp_path / "e.tif", h, tr, vertical_datum="ellipsoid")
    with rasterio.open(tmp_path / "e.tif") as src:
        assert src.crs.to_epsg() == 4979
    np.testing.assert_allclose(read_dem(tmp_path / "e.tif").heights, h, atol=FLOAT32_TOL_M)


def test_projected_dem_with_egm96(tmp_path):
    utm = pyproj.CRS.from_epsg(32632)
    tr = Affine(30.0, 0, 690000.0, 0, -30.0, 5340000.0)
    h = np.full((20, 20), 520.0)
    write_dem(tmp_path / "u.tif", h, tr, crs=32632)
    dem = read_dem(tmp_path / "u.tif")
    assert dem.crs.equals(utm)
    lon, lat = pyproj.Transformer.from_crs(utm, 4326, always_xy=True).transform(690300.0, 5339700.0)
    expected = 520.0 + float(egm96_undulation(lon, lat))
    assert abs(float(sample_dem(dem, lon, lat)) - expected) < 0.01  # 1 cm: N varies slowly


def test_undeclared_datum_refused_tag_and_override(tmp_path):
    h, tr, lon, lat = _plane()
    write_raster(tmp_path / "plain.tif", h.astype(np.float32), crs=4326, transform=tr)
    with pytest.raises(InputError, match="vertical datum"):
        read_dem(tmp_path / "plain.tif")
    got = read_dem(tmp_path / "plain.tif", vertical_datum="ellipsoid").heights
    np.testing.assert_allclose(got, h, atol=FLOAT32_TOL_M)
    write_raster(tmp_path / "tag.tif", h.astype(np.float32), crs=4326, transform=tr,
                 tags={"VERTICAL_DATUM": "EGM96"})
    got = read_dem(tmp_path / "tag.tif").heights
    np.testing.assert_allclose(got, h + egm96_undulation(lon, lat), atol=FLOAT32_TOL_M)
    write_raster(tmp_path / "bad.tif", h.astype(np.float32), crs=4326, transform=tr,
                 tags={"VERTICAL_DATUM": "NAVD88"})
    with pytest.raises(InputError, match="NAVD88"):
        read_dem(tmp_path / "bad.tif")
    with pytest.raises(InputError, match="not found"):
        read_dem(tmp_path / "none.tif")


def test_synthetic_hgt_big_endian_voids(tmp_path):
    n = 1201  # SRTM-3 tile
    rng = np.random.default_rng(3)
    raw = rng.integers(0, 3000, size=(n, n)).astype(">i2")
    raw[10, 20] = -32768
    path = tmp_path / "N48E011.hgt"
    path.write_bytes(raw.tobytes())
    dem = read_dem(path)
    assert np.isnan(dem.heights[10, 20]) and np.isnan(dem.heights).sum() == 1
    # post (0, 0) is the tile's north-west corner, lat 49, lon 11
    t = dem.transform
    np.testing.assert_allclose((t.c + 0.5 * t.a, t.f + 0.5 * t.e), (11.0, 49.0), atol=1e-12)
    assert abs(dem.heights[0, 0] - (raw[0, 0] + float(egm96_undulation(11.0, 49.0)))) < 1e-9


def test_real_hgt_and_rome():
    hgt = read_dem(shared_file("dem", "N44E005.hgt"))
    raw = rasterio.open(shared_file("dem", "N44E005.hgt")).read(1)
    assert np.isnan(hgt.heights).sum() == (raw == -32768).sum() > 0
    n = hgt.heights - raw
    # EGM96 in the Rhone valley / Provence is about 49-51 m (NGA grid)
    assert 47.0 < np.nanmin(n) and np.nanmax(n) < 53.0
    rome = read_dem(shared_file("dem", "Rome-30m-DEM.tif"))  # CRS EPSG:9707 in its keys
    raw = rasterio.open(shared_file("dem", "Rome-30m-DEM.tif")).read(1)
    assert 46.0 < np.nanmean(rome.heights - raw) < 51.0


def test_sample_dem_bilinear_outside_and_voids():
    h, tr, lon, lat = _plane()
    dem = DEM(h.copy(), tr, pyproj.CRS.from_epsg(4326))
    rng = np.random.default_rng(0)
    qlon = rng.uniform(lon.min(), lon.max(), 200)
    qlat = rng.uniform(lat.min(), lat.max(), 200)
    expected = 500.0 + 3000.0 * (qlon - 11.5) - 2000.0 * (qlat - 48.2)
    np.testing.assert_allclose(sample_dem(dem, qlon, qlat), expected, atol=PLANE_TOL_M)
    # exactly at post centres, including the last row and column
    np.testing.assert_allclose(sample_dem(dem, lon, lat), h, atol=PLANE_TOL_M)
    assert np.isnan(sample_dem(dem, 11.0, 48.0))
    assert np.ndim(sample_dem(dem, lon[0, 0], lat[0, 0])) == 0
    dem.heights[5, 5] = np.nan
    around = sample_dem(dem, (lon[5, 5] + lon[5, 6]) / 2, (lat[5, 5] + lat[6, 5]) / 2)
    assert np.isnan(around)
