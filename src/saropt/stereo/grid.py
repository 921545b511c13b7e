"""A height map in a sensor's image geometry onto a map grid, and back.

:func:`height_map_to_dsm` samples the surface that a height map in reference image geometry
describes at the centres of a given UTM grid (e.g. a peer's DSM grid, so that both compare
cell by cell): each cell's vertical line is intersected with that surface.
:func:`dsm_to_height_map` is the converse (a DSM seen from the sensor: each pixel's ray
intersected with the DSM), used to check the first on a real DSM.

Grid convention: a GDAL geotransform (x_left, res, 0, y_top, 0, -res), cell (i, j) covers
x_left + [j, j+1) * res, y_top - [i, i+1) * res, its centre at +0.5 (as s2p's plyflatten
and :func:`saropt.reconstruct.grid_dsm` count cells).
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import ndimage

from saropt.errors import InputError
from saropt.geodesy import lonlat_to_utm, utm_to_lonlat
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: iterations of the line / surface intersections
DSM_ITERATIONS = 12
#: an intersection converged when successive heights differ by less than this [m]
DSM_CONVERGED_M = 0.01


def _gdal(transform) -> tuple[float, ...]:
    t = transform.to_gdal() if hasattr(transform, "to_gdal") else tuple(transform)[:6]
    return tuple(float(v) for v in t)


def _bilinear_valid(height: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Bilinear interpolation that uses only the valid (finite) neighbours, renormalised;
    NaN where the valid neighbours weigh less than half or outside the image."""
    rows, cols = height.shape
    r0 = np.floor(row).astype(np.int64)
    c0 = np.floor(col).astype(np.int64)
    fr, fc = row - r0, col - c0
    num = np.zeros(row.shape)
    den = np.zeros(row.shape)
    for dr, dc, w in ((0, 0, (1 - fr) * (1 - fc)), (0, 1, (1 - fr) * fc),
                      (1, 0, fr * (1 - fc)), (1, 1, fr * fc)):
        rr, cc = r0 + dr, c0 + dc
        inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        v = np.full(row.shape, np.nan)
        v[inside] = height[rr[inside], cc[inside]]
        ok = np.isfinite(v)
        num += np.where(ok, w * np.where(ok, v, 0.0), 0.0)
        den += np.where(ok, w, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den >= 0.5, num / den, np.nan)


def _project_unchecked(model: SensorModel, lon, lat, h):
    """``model.project`` without the validity-box check where the model has that switch."""
    try:
        r, c = model.project(lon, lat, h, check_validity=False)
    except TypeError:
        r, c = model.project(lon, lat, h)
    return np.asarray(r, dtype=np.float64), np.asarray(c, dtype=np.float64)


def _pixel_centres(transform, shape, epsg: int):
    """(lon, lat) [deg], flattened, of the cell centres of a UTM grid."""
    x_left, res_x, _, y_top, _, res_y = _gdal(transform)
    rr, cc = np.mgrid[0:int(shape[0]), 0:int(shape[1])]
    lon, lat = utm_to_lonlat(x_left + (cc + 0.5) * res_x, y_top + (rr + 0.5) * res_y, int(epsg))
    return np.asarray(lon, dtype=np.float64).ravel(), np.asarray(lat, dtype=np.float64).ravel()


def _gap_free(a: np.ndarray) -> np.ndarray:
    """``a`` with every NaN replaced by its nearest finite value."""
    gaps = ~np.isfinite(a)
    if not gaps.any():
        return a
    nearest = ndimage.distance_transform_edt(gaps, return_distances=False, return_indices=True)
    return a[tuple(nearest)]


def height_map_to_dsm(ref: SensorModel, height: np.ndarray, transform, shape, epsg: int, *,
                      offset=(0, 0), iterations: int = DSM_ITERATIONS,
                      converged_m: float = DSM_CONVERGED_M) -> np.ndarray:
    """A height map in reference image geometry onto a UTM grid (cell-centre sampling).

    For every cell centre (x, y) the vertical line is intersected with the surface that the
    height map describes: h <- H(ref.project(x, y, h)), a fixed-point iteration from the
    map's median, H the bilinear interpolation of the heights. The iteration runs on a copy
    whose gaps hold their nearest valid height (a guess that falls on a gap does not end
    the search); a converged cell keeps its height only where the valid heights around the
    final position weigh at least half (:func:`_bilinear_valid`). The iteration contracts
    where the surface slope times the view's off-nadir tangent is below 1 (all but
    near-vertical walls for a near-nadir view); cells that do not converge within
    ``iterations``, or whose vertical misses the image, are NaN.

    Unlike binning points into cells (:func:`saropt.reconstruct.grid_dsm`), every cell the
    matched surface covers gets a value, however the pixel lattice falls on the grid.

    Parameters
    ----------
    ref : reference sensor model (image coordinates of the full image).
    height : (rows, cols) heights [m above the ellipsoid], NaN = none.
    transform : the grid's affine.Affine or GDAL 6-tuple (x_left, res, 0, y_top, 0, -res).
    shape : (rows, cols) of the grid; epsg : its UTM EPSG code.
    offset : (row0, col0) of ``height``'s pixel (0, 0) in ``ref``'s image.

    Returns
    -------
    (rows, cols) float64 DSM [m], NaN where empty.
    """
    h_map = np.asarray(height, dtype=np.float64)
    if h_map.ndim != 2 or not np.isfinite(h_map).any():
        raise InputError(f"height map must be 2-D with valid heights, got shape {h_map.shape}",
                         field="height")
    lon, lat = _pixel_centres(transform, shape, epsg)
    filled = _gap_free(h_map)
    h = np.full(lon.shape, float(np.nanmedian(h_map)))
    done = np.zeros(lon.shape, dtype=bool)
    for _ in range(int(iterations)):
        todo = np.flatnonzero(~done & np.isfinite(h))
        if todo.size == 0:
            break
        r, c = _project_unchecked(ref, lon[todo], lat[todo], h[todo])
        new = _bilinear_valid(filled, r - offset[0], c - offset[1])
        done[todo] = np.abs(new - h[todo]) < converged_m
        h[todo] = new
    idx = np.flatnonzero(done)
    r, c = _project_unchecked(ref, lon[idx], lat[idx], h[idx])
    keep = np.isfinite(_bilinear_valid(h_map, r - offset[0], c - offset[1]))
    done[idx[~keep]] = False
    h[~done] = np.nan
    log.info("height map onto a %d x %d grid: %d cells (%.1f %%) filled", shape[0], shape[1],
             int(done.sum()), 100.0 * done.mean())
    return h.reshape(int(shape[0]), int(shape[1]))


def dsm_to_height_map(ref: SensorModel, dsm: np.ndarray, transform, epsg: int, rows, cols, *,
                      iterations: int = DSM_ITERATIONS,
                      converged_m: float = DSM_CONVERGED_M) -> np.ndarray:
    """Heights of a DSM where the rays of reference pixels meet it.

    For each pixel (row, col) of ``ref``'s image: h <- D(ref.localize(row, col, h)), D the
    bilinear interpolation of the DSM at the UTM position (cell centres as in the module
    docstring; gaps as in :func:`height_map_to_dsm`), from the DSM's median height.

    Parameters
    ----------
    dsm : (rows, cols) heights [m], NaN = none, on the grid ``transform`` (GDAL order or
        affine.Affine) in UTM ``epsg``.
    rows, cols : pixel coordinates (any broadcastable shapes) in ``ref``'s image.

    Returns
    -------
    heights [m] of the broadcast shape, NaN where the ray meets no valid height.
    """
    d = np.asarray(dsm, dtype=np.float64)
    if d.ndim != 2 or not np.isfinite(d).any():
        raise InputError(f"DSM must be 2-D with valid heights, got shape {d.shape}", field="dsm")
    x_left, res_x, _, y_top, _, res_y = _gdal(transform)
    r, c = np.broadcast_arrays(np.asarray(rows, np.float64), np.asarray(cols, np.float64))
    shape = r.shape
    r, c = r.ravel(), c.ravel()
    filled = _gap_free(d)
    h = np.full(r.shape, float(np.nanmedian(d)))
    done = np.zeros(r.shape, dtype=bool)

    def sample(table, idx, hh):
        lon, lat = ref.localize(r[idx], c[idx], hh)
        e, n = lonlat_to_utm(lon, lat, int(epsg))
        return _bilinear_valid(table, (y_top - np.asarray(n)) / -res_y - 0.5,
                               (np.asarray(e) - x_left) / res_x - 0.5)

    for _ in range(int(iterations)):
        todo = np.flatnonzero(~done & np.isfinite(h))
        if todo.size == 0:
            break
        new = sample(filled, todo, h[todo])
        done[todo] = np.abs(new - h[todo]) < converged_m
        h[todo] = new
    idx = np.flatnonzero(done)
    keep = np.isfinite(sample(d, idx, h[idx]))
    done[idx[~keep]] = False
    h[~done] = np.nan
    return h.reshape(shape)
