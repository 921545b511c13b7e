"""EGM96 geoid undulation N: ellipsoidal height h = geoid (orthometric) height H + N.

SRTM and most national DEMs give heights above the EGM96 geoid; saropt works in heights
above the WGS84 ellipsoid (docs/design.md, "Height datum"). :func:`egm96_undulation` converts
at the file boundary (``saropt.io.dem``).

Data: the NGA EGM96 15-arc-minute undulation grid (the grid behind NGA's INTPT.F and
PROJ's ``egm96_15.gtx``; a U.S. Government work, public domain), shipped as
package data ``saropt/data/geoid/egm96_15_cm.npz`` at centimetre resolution (its provenance,
licence and how to regenerate it: ``saropt/data/geoid/README.md`` beside it), read through
:mod:`importlib.resources`, so an installed wheel finds it wherever it runs.
Interpolation is bilinear in (lat, lon), as PROJ's ``vgridshift`` does; against NGA's
published test values (``outintpt.dat``, bicubic from the same grid) it agrees within
a few centimetres, far below the metre-level accuracies evaluated in this project.
"""

from __future__ import annotations

import functools
import logging
import os
from importlib import resources
from pathlib import Path

import numpy as np

from saropt.errors import InputError

log = logging.getLogger(__name__)

#: environment variable that points to another copy of the grid file
GRID_ENV = "SAROPT_EGM96_GRID"
#: the grid's name inside the package's data folder ``saropt/data/geoid/``
GRID_NAME = "egm96_15_cm.npz"
#: default grid file: the package data (a plain file in any installed or editable saropt;
#: setuptools never installs a zipped package)
DEFAULT_GRID = Path(str(resources.files("saropt") / "data" / "geoid" / GRID_NAME))
#: storage unit of the grid [m per count]
GRID_UNIT_M = 0.01


@functools.lru_cache(maxsize=2)
def _load_grid(path: str) -> tuple[np.ndarray, float, float, float, float]:
    p = Path(path)
    if not p.is_file():
        raise InputError(
            f"EGM96 grid not found; expected the package data saropt/data/geoid/{GRID_NAME} "
            f"(a saropt installed without its package data?) or a path in ${GRID_ENV}", path=p,
        )
    with np.load(p) as z:
        cm = np.cumsum(z["delta_cm"].astype(np.int32), axis=1)
        lat0, lon0 = float(z["lat0_deg"]), float(z["lon0_deg"])
        dlat, dlon = float(z["dlat_deg"]), float(z["dlon_deg"])
    grid = cm.astype(np.float64) * GRID_UNIT_M
    rows, cols = grid.shape
    if abs(lat0 + (rows - 1) * dlat - 90.0) > 1e-9 or abs(cols * dlon - 360.0) > 1e-9:
        raise InputError(f"grid {rows}x{cols} does not cover the globe", path=p)
    log.debug("EGM96 grid %s: %dx%d, step %.4f deg", p, rows, cols, dlat)
    return grid, lat0, lon0, dlat, dlon


def grid_path() -> Path:
    """The EGM96 grid file in use (``$SAROPT_EGM96_GRID`` or the shipped one)."""
    return Path(os.environ.get(GRID_ENV, DEFAULT_GRID))


def egm96_undulation(lon, lat) -> np.ndarray:
    """EGM96 geoid undulation N [m] above the WGS84 ellipsoid, bilinear on the 15' grid.

    Parameters
    ----------
    lon, lat : array_like, degrees (WGS84), broadcast together; any longitude (wrapped),
        latitude in [-90, 90].

    Returns
    -------
    N : ndarray of the broadcast shape [m]; ellipsoidal height = geoid height + N.

    Raises
    ------
    InputError : latitude outside [-90, 90] or non-finite input.
    """
    grid, lat0, lon0, dlat, dlon = _load_grid(str(grid_path()))
    lon_b, lat_b = np.broadcast_arrays(np.asarray(lon, dtype=np.float64),
                                       np.asarray(lat, dtype=np.float64))
    if not (np.all(np.isfinite(lon_b)) and np.all(np.isfinite(lat_b))):
        raise InputError("non-finite longitude or latitude", field="lon/lat")
    if np.any(np.abs(lat_b) > 90.0):
        raise InputError(f"latitude outside [-90, 90]: {lat_b[np.abs(lat_b) > 90].flat[0]}",
                         field="lat")
    rows, cols = grid.shape
    fr = (lat_b - lat0) / dlat
    fc = np.mod(lon_b - lon0, 360.0) / dlon
    r0 = np.clip(np.floor(fr).astype(np.int64), 0, rows - 2)
    c0 = np.floor(fc).astype(np.int64) % cols
    c1 = (c0 + 1) % cols
    tr = fr - r0
    tc = fc - np.floor(fc)
    g00 = grid[r0, c0]
    g01 = grid[r0, c1]
    g10 = grid[r0 + 1, c0]
    g11 = grid[r0 + 1, c1]
    return ((1 - tr) * ((1 - tc) * g00 + tc * g01) + tr * ((1 - tc) * g10 + tc * g11))


def geoid_to_ellipsoid(lon, lat, h_geoid) -> np.ndarray:
    """Ellipsoidal height [m] from EGM96 (orthometric) height [m]: h = H + N(lon, lat)."""
    return np.asarray(h_geoid, dtype=np.float64) + egm96_undulation(lon, lat)


def ellipsoid_to_geoid(lon, lat, h_ellipsoid) -> np.ndarray:
    """EGM96 (orthometric) height [m] from ellipsoidal height [m]: H = h - N(lon, lat)."""
    return np.asarray(h_ellipsoid, dtype=np.float64) - egm96_undulation(lon, lat)
