"""Geoid undulations from PROJ's own grids, when one is installed offline.

saropt ships the EGM96 grid (:mod:`saropt.geoid`); other geoids come from PROJ. EGM2008
(the datum of Copernicus DEM GLO-30, EPSG:3855 "EGM2008 height") needs PROJ's grid
``us_nga_egm08_25.tif`` (or the older ``egm08_25.gtx``), 2.5 arc-minutes, about 80 MB: it is
not in pyproj's wheel nor in Debian's ``proj-data``, and PROJ's network (CDN) is not used
here, so :func:`find_proj_grid` looks only in folders on disk: ``$PROJ_DATA`` /
``$PROJ_LIB``, pyproj's data folders, pyproj's user data folder and ``/usr/share/proj``.
Where no grid is found, :func:`proj_undulation` raises
:class:`~saropt.errors.InputError` naming the grid and the way around it (convert the DEM to
ellipsoidal or EGM96 heights first); nothing is approximated.

The undulation N is PROJ's ``vgridshift`` of a zero height with ``+multiplier=1`` (h = H + N),
bilinear in the grid, the same interpolation as :func:`saropt.geoid.egm96_undulation`.
"""

from __future__ import annotations

import functools
import logging
import os
from pathlib import Path

import numpy as np

from saropt.errors import InputError

log = logging.getLogger(__name__)

#: PROJ's grid file names of each geoid, preferred first
PROJ_GEOID_GRIDS = {
    "egm2008": ("us_nga_egm08_25.tif", "egm08_25.gtx"),
    "egm96": ("us_nga_egm96_15.tif", "egm96_15.gtx"),
}
#: a folder PROJ grids are installed in by Debian's proj-data, beside the data folders
SYSTEM_PROJ_DIR = Path("/usr/share/proj")


def proj_search_dirs() -> list[Path]:
    """The folders searched for PROJ grids, in order (no network)."""
    import pyproj

    dirs: list[str] = []
    for env in ("PROJ_DATA", "PROJ_LIB"):
        dirs += [d for d in os.environ.get(env, "").split(os.pathsep) if d]
    dirs += [d for d in pyproj.datadir.get_data_dir().split(os.pathsep) if d]
    dirs.append(pyproj.datadir.get_user_data_dir())
    dirs.append(str(SYSTEM_PROJ_DIR))
    out: list[Path] = []
    for d in dirs:
        p = Path(d)
        if p not in out:
            out.append(p)
    return out


def find_proj_grid(geoid: str) -> Path | None:
    """The first PROJ grid file of ``geoid`` ("egm2008", "egm96") found on disk, or None."""
    names = PROJ_GEOID_GRIDS.get(geoid)
    if names is None:
        raise InputError(f"unknown geoid {geoid!r}; expected one of {sorted(PROJ_GEOID_GRIDS)}",
                         field="geoid")
    for d in proj_search_dirs():
        for name in names:
            if (d / name).is_file():
                return d / name
    return None


@functools.lru_cache(maxsize=4)
def _transformer(grid: str):
    import pyproj

    return pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg "
        f"+xy_out=rad +step +proj=vgridshift +grids={grid} +multiplier=1 "
        "+step +proj=unitconvert +xy_in=rad +xy_out=deg +step +proj=axisswap +order=2,1")


def proj_undulation(geoid: str, lon, lat, *, field: str = "vertical_datum") -> np.ndarray:
    """Undulation N [m] of ``geoid`` above the WGS84 ellipsoid from PROJ's grid.

    Parameters
    ----------
    geoid : "egm2008" or "egm96".
    lon, lat : array_like, degrees (WGS84), broadcast together.
    field : the key named in the error when no grid is installed.

    Returns
    -------
    N : ndarray of the broadcast shape [m]; ellipsoidal height = geoid height + N.

    Raises
    ------
    InputError : no grid of ``geoid`` on disk (naming the files and folders searched), or
        PROJ returned no value (a point outside the grid).
    """
    grid = find_proj_grid(geoid)
    if grid is None:
        names = " or ".join(PROJ_GEOID_GRIDS[geoid])
        raise InputError(
            f"{geoid} heights need PROJ's geoid grid {names}, which is not installed (searched "
            f"{', '.join(str(d) for d in proj_search_dirs())}; PROJ's network is not used). "
            f"Put the grid in one of those folders, or convert the DEM to ellipsoidal heights "
            f"first (e.g. gdalwarp -s_srs EPSG:4326+3855 -t_srs EPSG:4979 on a machine with the "
            f"grid) and declare it 'ellipsoid'", field=field)
    lon_b, lat_b = np.broadcast_arrays(np.asarray(lon, dtype=np.float64),
                                       np.asarray(lat, dtype=np.float64))
    _, _, n = _transformer(str(grid)).transform(lat_b.ravel(), lon_b.ravel(),
                                                np.zeros(lat_b.size))
    n = np.asarray(n, dtype=np.float64).reshape(lat_b.shape)
    if not np.all(np.isfinite(n)):
        raise InputError(f"PROJ's grid {grid} gave no undulation at some points", path=grid,
                         field=field)
    log.debug("%s undulation from %s at %d points", geoid, grid, n.size)
    return n
