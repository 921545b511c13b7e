"""VRTs that give an image its RPC (issue 17 item 1): the VRT's RPC wins over the image's
own, the pixels are the image's, the source is found relative to the VRT, and GDAL's RPC
transformer (gdaltransform, gdalwarp; Debian gdal-bin, skipped when absent) reproduces the
model through the VRT."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pyproj
import pytest
from scipy.ndimage import gaussian_filter

from saropt.io.raster import read_raster, write_raster
from saropt.io.vrt import RPC_ROLE_KEY, write_rpc_vrt
from saropt.reconstruction.ortho import grid_lonlat, orthorectify, phase_correlation_shift
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from tests.conftest import analytic_optical

GDALTRANSFORM = shutil.which("gdaltransform")
GDALWARP = shutil.which("gdalwarp")
#: GDAL's RPC transformer and ours evaluate the same polynomials: only rounding [px]
TRANSFORMER_TOL_PX = 1e-3
#: gdalwarp -rpc against orthorectify on one grid, bilinear both: the sub-pixel criterion of
#: the issue (measured 0.000 px with the exact transformer, -et 0) [px]
WARP_SHIFT_TOL_PX = 0.1


def _images(tmp_path):
    """An image written with the analytic RPC, and a VRT over it with that RPC shifted."""
    vendor = analytic_optical()
    adjusted = BiasCorrectedModel(vendor, ImageBias.shift(2.5, -1.25)).to_rpc()
    img = gaussian_filter(np.random.default_rng(3).normal(size=(1000, 1500)), 3) * 400 + 1000
    (tmp_path / "pre").mkdir()
    (tmp_path / "adj").mkdir()
    write_raster(tmp_path / "pre" / "img.tif", img.astype(np.uint16), rpc=vendor)
    write_rpc_vrt(tmp_path / "adj" / "img.vrt", tmp_path / "pre" / "img.tif", adjusted,
                  tags={RPC_ROLE_KEY: "adjusted"})
    return vendor, adjusted, img.astype(np.uint16)


def test_vrt_carries_its_rpc_over_the_image(tmp_path):
    vendor, adjusted, img = _images(tmp_path)
    pix, meta = read_raster(tmp_path / "adj" / "img.vrt")
    np.testing.assert_array_equal(pix, img)
    assert meta["tags"][RPC_ROLE_KEY] == "adjusted"
    lon, lat, h = 11.571, 48.139, 600.0
    assert np.allclose(meta["rpc"].project(lon, lat, h), adjusted.project(lon, lat, h), atol=1e-9)
    assert not np.allclose(meta["rpc"].project(lon, lat, h), vendor.project(lon, lat, h), atol=1)
    # a copied results folder keeps working: the source is relative to the VRT
    shutil.copytree(tmp_path, tmp_path.parent / f"{tmp_path.name}_copy")
    shutil.rmtree(tmp_path / "pre")
    again, _ = read_raster(tmp_path.parent / f"{tmp_path.name}_copy" / "adj" / "img.vrt")
    np.testing.assert_array_equal(again, img)


@pytest.mark.skipif(GDALTRANSFORM is None, reason="gdaltransform not installed (Debian package gdal-bin)")
def test_gdal_rpc_transformer_on_the_vrt_reproduces_the_model(tmp_path):
    _, adjusted, _ = _images(tmp_path)
    rng = np.random.default_rng(5)
    pts = np.column_stack([11.57 + rng.uniform(-0.008, 0.008, 20), 48.14 + rng.uniform(-0.005, 0.005, 20),
                           rng.uniform(500, 700, 20)])
    res = subprocess.run([GDALTRANSFORM, "-rpc", "-i", str(tmp_path / "adj" / "img.vrt")],
                         input="\n".join(" ".join(f"{v:.9f}" for v in p) for p in pts),
                         capture_output=True, text=True, check=True, timeout=60)
    got = np.array([[float(v) for v in line.split()[:2]] for line in res.stdout.splitlines()])
    row, col = adjusted.project(pts[:, 0], pts[:, 1], pts[:, 2])
    # GDAL counts pixel corners: our pixel centre (0, 0) is its (0.5, 0.5)
    np.testing.assert_allclose(got[:, 0], col + 0.5, atol=TRANSFORMER_TOL_PX)
    np.testing.assert_allclose(got[:, 1], row + 0.5, atol=TRANSFORMER_TOL_PX)


@pytest.mark.skipif(GDALWARP is None, reason="gdalwarp not installed (Debian package gdal-bin)")
def test_gdalwarp_on_the_vrt_equals_orthorectify(tmp_path):
    """gdalwarp -rpc -to RPC_DEM= of the VRT and orthorectify with the adjusted RPC over the
    same DEM (a tilted plane: bilinear DEM sampling is exact on it) give one image."""
    _, adjusted, img = _images(tmp_path)
    t = pyproj.Transformer.from_crs(4326, 32632, always_xy=True)
    x0, y0 = (round(v) for v in t.transform(11.565, 48.143))
    # finer than the image's 1.3 m: GDAL's bilinear widens its kernel when downsampling
    res, rows, cols = 1.0, 300, 450
    gt = (float(x0), res, 0.0, float(y0), 0.0, -res)
    dem_x, dem_y = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    dem = 560.0 + 0.03 * dem_x + 0.05 * dem_y  # heights [m, ellipsoidal] on the same grid
    write_raster(tmp_path / "dem.tif", dem.astype(np.float32), crs=32632, transform=gt)
    subprocess.run([GDALWARP, "-q", "-et", "0", "-rpc", "-to", f"RPC_DEM={tmp_path / 'dem.tif'}",
                    "-t_srs", "EPSG:32632", "-te", str(x0), str(y0 - rows * res), str(x0 + cols * res),
                    str(y0), "-tr", str(res), str(res), "-r", "bilinear", "-ot", "Float32",
                    "-dstnodata", "-9999", str(tmp_path / "adj" / "img.vrt"), str(tmp_path / "gdal.tif")],
                   check=True, capture_output=True, timeout=120)
    gdal, _ = read_raster(tmp_path / "gdal.tif")
    lon, lat = grid_lonlat(gt, (rows, cols), 32632)
    ours = orthorectify(adjusted, img, lon, lat, dem)
    gdal = np.where(gdal == -9999, np.nan, gdal.astype(np.float64))
    inner = (slice(20, -20), slice(20, -20))
    drow, dcol, _ = phase_correlation_shift(gdal[inner], ours[inner])
    print(f"gdalwarp vs orthorectify: shift {drow:+.3f}, {dcol:+.3f} px, median |diff| "
          f"{np.nanmedian(np.abs(gdal[inner] - ours[inner])):.3f} DN")
    assert abs(drow) < WARP_SHIFT_TOL_PX and abs(dcol) < WARP_SHIFT_TOL_PX
    assert np.nanmedian(np.abs(gdal[inner] - ours[inner])) < 0.01 * np.nanstd(ours[inner])
