"""The 3-D CRS of saropt's heights (issue 17 item 2): UTM + ellipsoidal height, in the LAS
WKT and in GeoTIFF's PAM sidecar (GeoKeys cannot hold it: see saropt.io.crs)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pyproj
import pytest
import rasterio

from saropt.errors import InputError
from saropt.io.crs import ellipsoidal_crs, horizontal_epsg, write_pam_crs
from saropt.io.raster import write_raster

GDALINFO = shutil.which("gdalinfo")


def test_ellipsoidal_crs_is_utm_with_an_ellipsoidal_height_axis():
    crs = ellipsoidal_crs(32632)
    assert crs.is_projected and len(crs.axis_info) == 3
    assert crs.axis_info[2].name == "Ellipsoidal height" and crs.axis_info[2].unit_name == "metre"
    assert horizontal_epsg(crs) == 32632 and crs.to_epsg() is None  # no EPSG code of its own
    with pytest.raises(InputError, match="not a projected"):
        ellipsoidal_crs(4326)


def test_pam_sidecar_gives_the_geotiff_its_3d_crs(tmp_path):
    path = tmp_path / "dsm.tif"
    write_raster(path, np.zeros((4, 5), np.float32), crs=32632, transform=(690000, 1, 0, 5334000, 0, -1))
    write_pam_crs(path, ellipsoidal_crs(32632))
    with rasterio.open(path) as src:
        crs = pyproj.CRS.from_wkt(src.crs.to_wkt())
    assert len(crs.axis_info) == 3 and horizontal_epsg(crs) == 32632
    (tmp_path / "dsm.tif.aux.xml").unlink()  # without the sidecar: still the 2-D zone
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 32632


@pytest.mark.skipif(GDALINFO is None, reason="gdalinfo not installed (Debian package gdal-bin)")
def test_gdalinfo_reads_the_ellipsoidal_height(tmp_path):
    path = tmp_path / "dsm.tif"
    write_raster(path, np.zeros((4, 5), np.float32), crs=32632, transform=(690000, 1, 0, 5334000, 0, -1))
    write_pam_crs(path, ellipsoidal_crs(32632))
    out = subprocess.run([GDALINFO, str(path)], capture_output=True, text=True, check=True).stdout
    assert "CS[Cartesian,3]" in out and 'AXIS["ellipsoidal height (h)",up' in out
