"""A gap-free DSM from the measured one: inverse-distance fill, SRTM where too far.

The measured DSM (:func:`saropt.reconstruction.points.grid_dsm`) is empty wherever no
point fell (68-82 % of the tiny area's cells): GDAL's RPC transformer with
``RPC_DEM=dsm.tif`` then fails on most of the image. :func:`fill_dsm` keeps every measured
cell as it is, fills a gap cell from the measured cells within ``max_distance_m`` by
inverse-distance weighting (weight 1 / d**``power``, d the distance between cell centres,
like GDAL's ``gdal_fillnodata`` without its smoothing passes), and takes the fallback
surface (SRTM, ellipsoidal) where no measured cell is that close. Each cell's source is a
code of :data:`SOURCE_CODES`.
"""

from __future__ import annotations

import numpy as np

from saropt.errors import InputError

#: source code of each filled-DSM cell (band 3 of dsm_filled.tif)
SOURCE_NONE, SOURCE_MEASURED, SOURCE_INTERPOLATED, SOURCE_FALLBACK = 0, 1, 2, 3
SOURCE_CODES = {SOURCE_NONE: "no height", SOURCE_MEASURED: "measured (points in the cell)",
                SOURCE_INTERPOLATED: "inverse-distance fill from measured cells",
                SOURCE_FALLBACK: "SRTM (no measured cell within the fill distance)"}  # fmt: skip
#: the inverse-distance power (2: GDAL's gdal_grid invdist default) [-]
IDW_POWER = 2.0


def _disc_kernel(radius_cells: float, power: float) -> np.ndarray:
    r = int(np.floor(radius_cells))
    y, x = np.mgrid[-r:r + 1, -r:r + 1].astype(np.float64)
    d = np.hypot(x, y)
    with np.errstate(divide="ignore"):
        k = np.where((d <= radius_cells) & (d > 0), d ** -power, 0.0)
    return k


def fill_dsm(dsm: np.ndarray, *, resolution_m: float, max_distance_m: float,
             fallback: np.ndarray | None = None,
             power: float = IDW_POWER) -> tuple[np.ndarray, np.ndarray]:
    """Fill the empty cells of a DSM.

    Parameters
    ----------
    dsm : (rows, cols) heights [m], NaN where no point fell.
    resolution_m : cell size [m]; max_distance_m : farthest measured cell a gap cell is
        filled from [m] (centre to centre).
    fallback : (rows, cols) heights [m] used beyond that distance (NaN: none), or None.
    power : inverse-distance power.

    Returns
    -------
    filled : (rows, cols) float64 heights [m], NaN only where neither source has one.
    source : (rows, cols) uint8 codes of :data:`SOURCE_CODES`.
    """
    from scipy.ndimage import distance_transform_edt
    from scipy.signal import fftconvolve

    z = np.asarray(dsm, dtype=np.float64)
    if z.ndim != 2:
        raise InputError(f"expected a 2-D DSM, got shape {z.shape}", field="dsm")
    if not resolution_m > 0 or not max_distance_m >= 0:
        raise InputError(f"resolution {resolution_m} m must be > 0 and the fill distance "
                         f"{max_distance_m} m >= 0", field="max_distance_m")
    if fallback is not None and np.shape(fallback) != z.shape:
        raise InputError(f"fallback is {np.shape(fallback)}, the DSM {z.shape}", field="fallback")
    measured = np.isfinite(z)
    filled = np.where(measured, z, np.nan)
    source = np.where(measured, SOURCE_MEASURED, SOURCE_NONE).astype(np.uint8)
    radius = max_distance_m / resolution_m
    if measured.any() and radius >= 1 and not measured.all():
        near = (distance_transform_edt(~measured) <= radius) & ~measured
        k = _disc_kernel(radius, power)
        num = fftconvolve(np.where(measured, z, 0.0), k, mode="same")
        den = fftconvolve(measured.astype(np.float64), k, mode="same")
        # fftconvolve leaves ~1e-12 noise: the weights of cells with a measured neighbour
        # within the radius are >= radius**-power, far above it
        ok = near & (den > 0.5 * k[k > 0].min())
        filled[ok] = num[ok] / den[ok]
        source[ok] = SOURCE_INTERPOLATED
    if fallback is not None:
        fb = np.asarray(fallback, dtype=np.float64)
        use = (source == SOURCE_NONE) & np.isfinite(fb)
        filled[use] = fb[use]
        source[use] = SOURCE_FALLBACK
    return filled, source


def cell_counts(row: np.ndarray, col: np.ndarray, shape) -> np.ndarray:
    """(rows, cols) int64: the number of points in each cell, from their (row, col)
    (points outside the grid are left out)."""
    rows, cols = (int(v) for v in shape)
    row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
    ok = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
    return np.bincount(row[ok] * cols + col[ok], minlength=rows * cols).reshape(rows, cols)
