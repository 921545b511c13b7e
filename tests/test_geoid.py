"""saropt.geoid: EGM96 undulations against published values and PROJ."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.geoid import egm96_undulation, ellipsoid_to_geoid, geoid_to_ellipsoid

#: NGA's EGM96 readme test values (outintpt.dat): lat, lon (0..360), N [m]
NGA_TEST_VALUES = [
    (38.6281550, 269.7791550, -31.628),
    (-14.6212170, 305.0211140, -2.969),
    (46.8743190, 102.4487290, -43.575),
    (-23.6174460, 133.8747120, 15.871),
    (38.6254730, 359.9995000, 50.066),
    (-0.4667440, 0.0023000, 17.329),
]
#: NGA interpolates the 15' grid with a bicubic spline, we bilinearly: <= 6 cm apart [m]
NGA_TOL_M = 0.07
#: GeographicLib GeoidEval man page: EGM96 at Timbuktu 16:46:33N 3:00:34W is 28.7068 m
TIMBUKTU = (-(3 + 0 / 60 + 34 / 3600), 16 + 46 / 60 + 33 / 3600, 28.7068)
#: GeoidEval uses the 5' egm96 grid with cubic interpolation; 15' bilinear differs [m]
GEOIDEVAL_TOL_M = 0.03
#: the shipped grid is rounded to 1 cm, so it matches the float32 original within 5 mm [m]
QUANTISATION_TOL_M = 0.005 + 1e-6
GTX = Path("/usr/share/proj/egm96_15.gtx")


def test_nga_published_values():
    lat, lon, n = np.array(NGA_TEST_VALUES).T
    np.testing.assert_allclose(egm96_undulation(lon, lat), n, atol=NGA_TOL_M)
    # the same points with longitudes in -180..180
    np.testing.assert_allclose(egm96_undulation(lon - 360.0, lat), n, atol=NGA_TOL_M)


def test_geoideval_timbuktu():
    lon, lat, n = TIMBUKTU
    assert abs(float(egm96_undulation(lon, lat)) - n) < GEOIDEVAL_TOL_M


def test_shapes_scalars_and_round_trip():
    assert np.ndim(egm96_undulation(11.5, 48.1)) == 0
    lon = np.linspace(-180, 180, 7)[:, None]
    lat = np.linspace(-90, 90, 5)[None, :]
    n = egm96_undulation(lon, lat)
    assert n.shape == (7, 5) and np.all(np.abs(n) < 110.0)
    # the poles are single values whatever the longitude
    assert np.ptp(n[:, 0]) < 1e-9 and np.ptp(n[:, -1]) < 1e-9
    # longitude wraps: -180 and 180 are the same meridian
    np.testing.assert_allclose(n[0], n[-1])
    h = geoid_to_ellipsoid(11.5, 48.1, 500.0)
    assert abs(float(ellipsoid_to_geoid(11.5, 48.1, h)) - 500.0) < 1e-12
    # Munich: the geoid is about 47 m above the ellipsoid
    assert 45.0 < float(egm96_undulation(11.57, 48.14)) < 49.0


def test_bad_latitude():
    with pytest.raises(InputError, match="latitude"):
        egm96_undulation(0.0, 91.0)
    with pytest.raises(InputError, match="non-finite"):
        egm96_undulation(np.nan, 0.0)


@pytest.mark.skipif(not GTX.is_file(), reason="PROJ's egm96_15.gtx not installed (proj-data)")
def test_against_proj_vgridshift():
    pyproj = pytest.importorskip("pyproj")
    pyproj.datadir.append_data_dir(str(GTX.parent))
    t = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg "
        "+xy_out=rad +step +proj=vgridshift +grids=egm96_15.gtx +multiplier=1 "
        "+step +proj=unitconvert +xy_in=rad +xy_out=deg +step +proj=axisswap +order=2,1"
    )
    rng = np.random.default_rng(7)
    lat = rng.uniform(-89.9, 89.9, 20000)
    lon = rng.uniform(-180, 180, 20000)
    _, _, n_proj = t.transform(lat, lon, np.zeros_like(lat))
    np.testing.assert_allclose(egm96_undulation(lon, lat), n_proj, atol=QUANTISATION_TOL_M)


def test_the_grid_is_package_data():
    """The shipped grid lives inside the package (found by an installed wheel wherever it
    runs; tests/cli/test_install.py installs one), its notes beside it."""
    from saropt import geoid

    package = Path(geoid.__file__).parent
    assert geoid.DEFAULT_GRID == package / "data" / "geoid" / geoid.GRID_NAME
    assert geoid.DEFAULT_GRID.is_file() and (geoid.DEFAULT_GRID.parent / "README.md").is_file()
