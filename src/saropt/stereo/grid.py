"""A height map in a sensor's image geometry onto a map grid, and back.

:func:`height_map_to_dsm` samples the surface that a height map in reference image geometry
describes at the centres of a given UTM grid (e.g. a peer's DSM grid, so that both compare
cell by cell): each cell's vertical line is intersected with that surface.
:func:`dsm_to_height_map` is the converse (a DSM seen from the sensor: each pixel's ray
intersected with the DSM), used to check the first on a real DSM.

Grid convention: a GDAL geotransform (x_left, res, 0, y_top, 0, -res), cell (i, j) covers
x_left + [j, j+1) * res, y_top - [i, i+1) * res, its centre at +0.5 (as s2p's plyflatten
and :func:`saropt.reconstruction.points.grid_dsm` count cells).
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
#: iterations on the valid heights only after convergence on the gap-free surface
POLISH_ITERATIONS = 4


def gdal_geotransform(transform) -> tuple[float, ...]:
    t = transform.to_gdal() if hasattr(transform, "to_gdal") else tuple(transform)[:6]
    return tuple(float(v) for v in t)


def _bilinear_valid(height: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Bilinear interpolation that uses only the valid (finite) neighbours, renormalised;
    NaN where the valid neighbours weigh less than half or outside the image."""
    rows, cols = height.shape
    known = np.isfinite(row) & np.isfinite(col)
    row, col = np.where(known, row, -2.0), np.where(known, col, -2.0)  # NaN: outside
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
        r, c = model.project(lon, lat, h, check_validity=False)  # type: ignore[call-arg]  # RPC-like
    except TypeError:
        r, c = model.project(lon, lat, h)
    return np.asarray(r, dtype=np.float64), np.asarray(c, dtype=np.float64)


def _pixel_centres(transform, shape, epsg: int):
    """(lon, lat) [deg], flattened, of the cell centres of a UTM grid."""
    x_left, res_x, _, y_top, _, res_y = gdal_geotransform(transform)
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


def _intersect(sample, n: int, h_start: float, iterations: int, converged_m: float):
    """Fixed point h = sample(idx, h) of n lines with a surface, in two phases.

    ``sample(idx, h, gap_free)`` returns the surface height where line ``idx`` is at height
    h: with ``gap_free`` on the gap-free, border-clamped surface (phase 1, which cannot get
    stuck on a gap), else on the valid heights only, NaN outside (phase 2, which decides).
    Returns (n,) heights, NaN where phase 2 does not converge.
    """
    h = np.full(n, float(h_start))
    done = np.zeros(n, dtype=bool)
    for _ in range(int(iterations)):
        todo = np.flatnonzero(~done)
        if todo.size == 0:
            break
        new = sample(todo, h[todo], True)
        done[todo] = np.abs(new - h[todo]) < converged_m
        h[todo] = new
    idx = np.flatnonzero(done)
    ok = np.zeros(idx.size, dtype=bool)
    for _ in range(POLISH_ITERATIONS):
        new = sample(idx, h[idx], False)
        ok = np.abs(new - h[idx]) < converged_m
        h[idx] = new
        if ok.all() or idx.size == 0:
            break
    out = np.full(n, np.nan)
    out[idx[ok]] = h[idx[ok]]
    return out


def sample_dsm(dsm: np.ndarray, transform, epsg: int, lon, lat) -> np.ndarray:
    """Bilinear heights of a UTM DSM at (lon, lat) [deg]; NaN outside or next to a gap.

    Cell centres as in the module docstring; ``transform`` a GDAL 6-tuple or affine.Affine,
    ``epsg`` the grid's UTM code.
    """
    x_left, res_x, _, y_top, _, res_y = gdal_geotransform(transform)
    e, n = lonlat_to_utm(np.asarray(lon, np.float64), np.asarray(lat, np.float64), int(epsg))
    gi = (np.asarray(n) - y_top) / res_y - 0.5
    gj = (np.asarray(e) - x_left) / res_x - 0.5
    return ndimage.map_coordinates(np.asarray(dsm, dtype=np.float64), [gi, gj], order=1,
                                   cval=np.nan)


def height_map_to_dsm(ref: SensorModel, height: np.ndarray, transform, shape, epsg: int, *,
                      offset=(0, 0), iterations: int = DSM_ITERATIONS,
                      converged_m: float = DSM_CONVERGED_M) -> np.ndarray:
    """A height map in reference image geometry onto a UTM grid (cell-centre sampling).

    For every cell centre (x, y) the vertical line is intersected with the surface that the
    height map describes: h <- H(ref.project(x, y, h)), a fixed-point iteration from the
    map's median, H the bilinear interpolation of the heights (:func:`_intersect`). It runs
    first on a copy whose gaps hold their nearest valid height and whose border extends
    outwards (a guess on a gap or beyond the border does not end the search), then on the
    valid heights only (:func:`_bilinear_valid`: the valid corners, renormalised, where
    they weigh at least half), between the outermost pixel centres. Away from gaps this is
    exact for a surface linear between pixel centres; within a pixel of a gap the height is
    the weighted mean of the valid corners. The iteration contracts where the surface slope
    times the view's off-nadir tangent is below 1 (all but near-vertical walls for a
    near-nadir view); cells that do not converge within ``iterations``, or whose vertical
    misses the valid heights, are NaN.

    Unlike binning points into cells (:func:`saropt.reconstruction.points.grid_dsm`), every cell the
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
    top = (h_map.shape[0] - 1, h_map.shape[1] - 1)

    def sample(idx, hh, gap_free):
        r, c = _project_unchecked(ref, lon[idx], lat[idx], hh)
        r, c = r - offset[0], c - offset[1]
        if gap_free:  # a guess beyond the border continues from the border's heights
            return _bilinear_valid(filled, np.clip(r, 0, top[0]), np.clip(c, 0, top[1]))
        inside = (r >= 0) & (r <= top[0]) & (c >= 0) & (c <= top[1])
        return np.where(inside, _bilinear_valid(h_map, r, c), np.nan)

    h = _intersect(sample, lon.size, float(np.nanmedian(h_map)), iterations, converged_m)
    done = np.isfinite(h)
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
    x_left, res_x, _, y_top, _, res_y = gdal_geotransform(transform)
    r, c = np.broadcast_arrays(np.asarray(rows, np.float64), np.asarray(cols, np.float64))
    shape = r.shape
    r, c = r.ravel(), c.ravel()
    filled = _gap_free(d)
    top = (d.shape[0] - 1, d.shape[1] - 1)

    def sample(idx, hh, gap_free):
        lon, lat = ref.localize(r[idx], c[idx], hh)
        e, n = lonlat_to_utm(lon, lat, int(epsg))
        gi = (np.asarray(n) - y_top) / res_y - 0.5
        gj = (np.asarray(e) - x_left) / res_x - 0.5
        if gap_free:  # a guess beyond the border continues from the border's heights
            return _bilinear_valid(filled, np.clip(gi, 0, top[0]), np.clip(gj, 0, top[1]))
        inside = (gi >= 0) & (gi <= top[0]) & (gj >= 0) & (gj <= top[1])
        return np.where(inside, _bilinear_valid(d, gi, gj), np.nan)

    h = _intersect(sample, r.size, float(np.nanmedian(d)), iterations, converged_m)
    return h.reshape(shape)
