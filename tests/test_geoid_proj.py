"""saropt.geoid_proj: geoid undulations from PROJ's grids found offline; EGM2008 refused
honestly where its grid is not installed; the EGM96 path checked against our own grid."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest
from affine import Affine

from saropt.errors import InputError
from saropt.geoid import egm96_undulation
from saropt.geoid_proj import find_proj_grid, proj_undulation
from saropt.io.dem import declared_vertical_datum, read_dem, write_dem, write_ellipsoidal_dem
from saropt.io.raster import write_raster

#: our centimetre grid against PROJ's float32 EGM96 grid, both bilinear [m]
#: (tests/test_geoid.py: the 5 mm quantisation of the shipped grid)
QUANTISATION_TOL_M = 5e-3
#: float32 storage of ellipsoidal heights of a few hundred metres [m]
FLOAT32_TOL_M = 1e-3
ARCSEC = 1.0 / 3600.0


@pytest.mark.skipif(find_proj_grid("egm96") is None, reason="no PROJ EGM96 grid (proj-data)")
def test_proj_egm96_agrees_with_the_shipped_grid():
    rng = np.random.default_rng(18)
    lon = rng.uniform(-180, 180, 5000)
    lat = rng.uniform(-89.5, 89.5, 5000)
    np.testing.assert_allclose(proj_undulation("egm96", lon, lat), egm96_undulation(lon, lat),
                               atol=QUANTISATION_TOL_M)
    # scalars and broadcasting, like egm96_undulation
    assert proj_undulation("egm96", 11.56, 48.14).shape == ()
    assert proj_undulation("egm96", np.zeros((2, 3)), 48.0).shape == (2, 3)


@pytest.mark.skipif(find_proj_grid("egm2008") is not None, reason="EGM2008 grid installed")
def test_egm2008_without_its_grid_is_refused(tmp_path):
    with pytest.raises(InputError, match=r"us_nga_egm08_25\.tif.*not installed.*ellipsoid"):
        proj_undulation("egm2008", 11.5, 48.1)
    tr = Affine(ARCSEC, 0, 11.5, 0, -ARCSEC, 48.2)
    write_dem(tmp_path / "dem.tif", np.full((4, 4), 520.0), tr)
    with pytest.raises(InputError, match="vertical_datum"):
        read_dem(tmp_path / "dem.tif", vertical_datum="egm2008")


def test_a_dem_in_egm2008_height_is_recognised(tmp_path):
    """Copernicus DEM GLO-30's CRS: WGS 84 + EGM2008 height (EPSG:4326 + EPSG:3855)."""
    crs = pyproj.CRS.from_wkt(pyproj.crs.CompoundCRS(
        "WGS 84 + EGM2008 height", [pyproj.CRS.from_epsg(4326),
                                    pyproj.CRS.from_epsg(3855)]).to_wkt())
    tr = Affine(ARCSEC, 0, 11.5, 0, -ARCSEC, 48.2)
    write_raster(tmp_path / "cop.tif", np.full((4, 4), 520.0, np.float32), crs=crs.to_wkt(),
                 transform=tr)
    assert declared_vertical_datum(tmp_path / "cop.tif") == "egm2008"


def test_ellipsoidal_copy_of_an_egm96_dem(tmp_path):
    tr = Affine(ARCSEC, 0, 11.5, 0, -ARCSEC, 48.2)
    h = 500.0 + np.arange(30.0).reshape(5, 6)
    write_dem(tmp_path / "srtm.tif", h, tr)
    write_ellipsoidal_dem(tmp_path / "srtm.tif", tmp_path / "ell.tif", vertical_datum="egm96")
    assert declared_vertical_datum(tmp_path / "ell.tif") == "ellipsoid"
    # exactly the heights a reader converting the original on the fly gets (float64 copy:
    # a real area reads the values the synthetic path reads)
    np.testing.assert_array_equal(read_dem(tmp_path / "ell.tif").heights,
                                  read_dem(tmp_path / "srtm.tif").heights)
    # the same DEM declared ellipsoidal by the area: kept as it is
    write_ellipsoidal_dem(tmp_path / "srtm.tif", tmp_path / "kept.tif", vertical_datum="ellipsoid")
    np.testing.assert_allclose(read_dem(tmp_path / "kept.tif").heights, h, atol=FLOAT32_TOL_M)
