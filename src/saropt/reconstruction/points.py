"""From a height map in SAR geometry to a point cloud and a DSM (paper 3.5, Fig 17).

Dense matching along epipolar curves gives, per SAR pixel (row, col), the height h at which
its ray meets the optical ray of the matched pixel. The ground point is then simply the SAR
model's localization at that height, ``sar.localize(row, col, h)`` (any
:class:`~saropt.sensors.base.SensorModel`: SAR RPC, range-Doppler). As in the paper, it is
checked by intersecting the two rays: the optical conjugate is ``optical.project`` of that
point, and :func:`saropt.triangulate.triangulate` intersects the SAR and optical rays; the
3-D difference between the two solutions measures the numerical consistency of the models'
inversions (it is not an accuracy: the two observations agree by construction).

Outputs are in the area's UTM zone (x = easting, y = northing [m], z = height above the
WGS84 ellipsoid [m]) with per-point extra values: the source SAR pixel (``sar_row``,
``sar_col``), the cost function (``cost_id``, :data:`COST_IDS`) and a quality value
(``quality``, see :func:`height_consistency`). :func:`grid_dsm` grids the points to a DSM.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.streaming import sizes
from saropt.reconstruction.dsm import cell_statistic
from saropt.errors import ConvergenceError, InputError, OutsideValidityError
from saropt.geodesy import geodetic_to_ecef, lonlat_to_utm, utm_epsg
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: numeric code of each cost function, stored per point as ``cost_id``
COST_IDS = {"census": 1, "mi": 2, "mi_census": 3, "structural": 4, "structural_census": 5}
#: points checked by two-ray intersection (random, seeded subset) [-]
DEFAULT_CHECK_POINTS = 20_000
#: DSM nodata value
DSM_NODATA = -9999.0
#: window of the height-consistency quality measure [px]
QUALITY_WINDOW_PX = 3
QUALITY_CHUNK_PIXELS = sizes.QUALITY_CHUNK_PIXELS  # saropt.streaming.sizes


@dataclass(frozen=True)
class PointCloud:
    """Points in UTM with their extra values.

    xyz : (N, 3) easting, northing [m], ellipsoidal height [m].
    epsg : EPSG code of the UTM zone.
    extra : name -> (N,) array (``sar_row``, ``sar_col`` int32, ``cost_id`` uint8,
        ``quality`` float32 [m]).
    lonlat : (N, 2) longitude, latitude [deg] of the same points.
    """

    xyz: np.ndarray
    epsg: int
    extra: dict
    lonlat: np.ndarray


def height_consistency(height: np.ndarray, valid: np.ndarray,
                       window_px: int = QUALITY_WINDOW_PX) -> np.ndarray:
    """Quality of each height: |h - median of the valid heights in its window| [m].

    Small on smooth surfaces, large for isolated mismatches (the matcher writes no per-pixel
    confidence). The window (``window_px`` square, the pixel included) ignores invalid
    pixels. Invalid pixels get NaN. Shape (rows, cols), float32.
    """
    h = np.where(np.asarray(valid, dtype=bool), height, np.nan).astype(np.float64)
    r = window_px // 2
    padded = np.pad(h, r, mode="constant", constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(padded, (window_px, window_px))
    out = np.full(h.shape, np.nan, dtype=np.float32)
    step = max(1, QUALITY_CHUNK_PIXELS // max(h.shape[1], 1))
    for r0 in range(0, h.shape[0], step):
        block = win[r0:r0 + step].reshape(-1 if h.shape[1] else 0, window_px * window_px)
        own = h[r0:r0 + step].ravel()
        with np.errstate(all="ignore"):
            med = np.full(own.shape, np.nan)
            has = np.isfinite(own)
            if has.any():
                med[has] = np.nanmedian(block[has], axis=1)
        out[r0:r0 + step] = np.abs(own - med).reshape(-1, h.shape[1])
    return out


def points_from_height_map(
    sar: SensorModel,
    height: np.ndarray,
    valid: np.ndarray | None = None,
    *,
    cost: str | None = None,
    quality: np.ndarray | None = None,
    confidence: np.ndarray | None = None,
    epsg: int | None = None,
    offset: tuple[int, int] = (0, 0),
) -> PointCloud:
    """Localize every valid SAR pixel at its matched height (paper 3.5).

    Parameters
    ----------
    sar : the SAR sensor model (RPC or rigorous).
    height : (rows, cols) height map in SAR geometry [m above the ellipsoid]; NaN = none.
    valid : (rows, cols) bool (or nonzero) validity mask; default: finite heights.
    cost : cost function name (``census``, ``mi``, ``mi_census``) stored as ``cost_id``.
    quality : (rows, cols) per-pixel quality; default :func:`height_consistency`.
    confidence : optional (rows, cols) match confidence [0..1] (matching/{cost}/
        confidence.tif), kept as the extra value ``confidence``.
    epsg : UTM EPSG code; default the zone of the cloud's centre.
    offset : (row0, col0) of the height map's pixel (0, 0) in the sensor image, for a crop
        or a tile; ``sar_row`` / ``sar_col`` are image coordinates.

    Returns
    -------
    PointCloud (rows major order of the valid pixels).
    """
    h = np.asarray(height, dtype=np.float64)
    if h.ndim != 2:
        raise InputError(f"height map must be 2-D, got shape {h.shape}", field="height")
    ok = np.isfinite(h)
    if valid is not None:
        v = np.asarray(valid)
        if v.shape != h.shape:
            raise InputError(f"valid mask shape {v.shape} differs from height {h.shape}",
                             field="valid")
        ok &= v.astype(bool)
    if cost is not None and cost not in COST_IDS:
        raise InputError(f"unknown cost {cost!r}; expected one of {sorted(COST_IDS)}", field="cost")
    rows, cols = np.nonzero(ok)
    r_off, c_off = int(offset[0]), int(offset[1])
    if rows.size == 0:
        raise InputError("no valid pixel in the height map: nothing to reconstruct",
                         field="valid")
    hh = h[rows, cols]
    keep, lon, lat = _localize_dropping_failures(sar, rows + r_off, cols + c_off, hh)
    rows, cols, hh = rows[keep], cols[keep], hh[keep]
    if rows.size == 0:
        raise InputError("no valid pixel could be localized with the SAR model", field="height")
    if epsg is None:
        epsg = utm_epsg(float(np.median(lon)), float(np.median(lat)))
    e, n = lonlat_to_utm(lon, lat, epsg)
    if quality is None:
        quality = height_consistency(h, ok)
    q = np.asarray(quality, dtype=np.float32)[rows, cols]
    extra = {
        "sar_row": (rows + r_off).astype(np.int32),
        "sar_col": (cols + c_off).astype(np.int32),
        "cost_id": np.full(rows.size, 0 if cost is None else COST_IDS[cost], dtype=np.uint8),
        "quality": q,
    }
    if confidence is not None:
        extra["confidence"] = np.asarray(confidence, dtype=np.float32)[rows, cols]
    xyz = np.column_stack([np.asarray(e), np.asarray(n), hh])
    log.info("%d points from %d valid pixels (EPSG:%d)", len(xyz), int(ok.sum()), epsg)
    return PointCloud(xyz, int(epsg), extra, np.column_stack([lon, lat]))


def _localize_dropping_failures(model: SensorModel, rows, cols, h, attempts: int = 3):
    """``model.localize`` of many pixels; the points it refuses are dropped, not fatal.

    An :class:`OutsideValidityError` (a height beyond the RPC's box) or a
    :class:`ConvergenceError` names the offending indices; they are removed and the rest is
    localized again. Returns (kept mask, lon, lat) with lon, lat of the kept points.
    """
    keep = np.ones(rows.size, dtype=bool)
    for _ in range(attempts):
        idx = np.flatnonzero(keep)
        try:
            lon, lat = model.localize(rows[idx].astype(np.float64), cols[idx].astype(np.float64),
                                      h[idx])
        except (OutsideValidityError, ConvergenceError) as exc:
            bad = np.asarray(exc.indices, dtype=np.int64)
            if bad.size == 0:
                raise
            log.warning("%d of %d pixels not localized (%s); dropped", bad.size, idx.size,
                        type(exc).__name__)
            keep[idx[bad]] = False
            continue
        lon, lat = np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)
        fine = np.isfinite(lon) & np.isfinite(lat)
        keep[idx[~fine]] = False
        return keep, lon[fine], lat[fine]
    raise InputError(f"SAR localization kept failing after {attempts} attempts", field="height")


def _project_unchecked(model: SensorModel, lon, lat, h):
    """``model.project`` without the validity-box check where the model has that switch."""
    try:
        return model.project(lon, lat, h, check_validity=False)  # type: ignore[call-arg]  # RPC-like
    except TypeError:
        return model.project(lon, lat, h)


def two_ray_check(
    sar: SensorModel,
    optical: SensorModel,
    cloud: PointCloud,
    *,
    max_points: int = DEFAULT_CHECK_POINTS,
    tolerance_m: float = 1.0,
    seed: int = 0,
) -> dict:
    """Compare SAR localization with the two-ray intersection (SAR + optical RPC).

    For a random subset of the points: the optical conjugate is ``optical.project`` of the
    point; :func:`saropt.triangulate.triangulate` intersects the SAR pixel's and that
    optical pixel's rays. Returns figures [m] of the 3-D difference: ``checked``,
    ``median_m``, ``p95_m``, ``max_m``, ``over_tolerance`` (count above ``tolerance_m``),
    ``tolerance_m``, ``max_residual_px`` (largest reprojection residual of the
    intersection) and ``failed`` (points the intersection did not return).
    """
    idx = check_sample(len(cloud.xyz), max_points, seed)
    return two_ray_check_points(
        sar, optical, cloud.extra["sar_row"][idx], cloud.extra["sar_col"][idx],
        cloud.lonlat[idx], cloud.xyz[idx, 2], tolerance_m=tolerance_m)


def check_sample(n_points: int, max_points: int = DEFAULT_CHECK_POINTS, seed: int = 0) -> np.ndarray:
    """Sorted indices of the points :func:`two_ray_check` checks: a seeded random subset of
    ``min(n_points, max_points)`` of ``n_points``, so a streamed cloud can gather them."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n_points, size=min(n_points, max_points), replace=False))


def two_ray_check_points(sar: SensorModel, optical: SensorModel, sar_row, sar_col, lonlat,
                         h, *, tolerance_m: float = 1.0) -> dict:
    """:func:`two_ray_check` on given points: their source SAR pixel (row, col) [px],
    (n, 2) longitude, latitude [deg] and ellipsoidal height h [m]; the same figures."""
    from saropt.triangulate import triangulate

    row = np.asarray(sar_row).astype(np.float64)
    col = np.asarray(sar_col).astype(np.float64)
    lonlat = np.asarray(lonlat)
    lon, lat, h = lonlat[:, 0], lonlat[:, 1], np.asarray(h)
    orow, ocol = _project_unchecked(optical, lon, lat, h)
    tlon, tlat, th, res = triangulate([sar, optical], [row, np.asarray(orow)],
                                      [col, np.asarray(ocol)], h0=float(np.median(h)))
    a = np.stack(geodetic_to_ecef(lon, lat, h))
    b = np.stack(geodetic_to_ecef(tlon, tlat, th))
    diff = np.linalg.norm(a - b, axis=0)
    fine = np.isfinite(diff)
    d = diff[fine]
    out = {
        "checked": int(row.size),
        "failed": int((~fine).sum()),
        "tolerance_m": float(tolerance_m),
        "median_m": float(np.median(d)) if d.size else None,
        "p95_m": float(np.percentile(d, 95)) if d.size else None,
        "max_m": float(d.max()) if d.size else None,
        "over_tolerance": int((d > tolerance_m).sum()),
        "max_residual_px": float(np.nanmax(res)) if np.isfinite(res).any() else None,
    }
    log.info("two-ray check on %d points: median %.3g m, max %.3g m, %d over %.2f m",
             out["checked"], out["median_m"] or np.nan, out["max_m"] or np.nan,
             out["over_tolerance"], tolerance_m)
    return out


def grid_dsm(
    xyz: np.ndarray,
    resolution_m: float,
    *,
    origin: tuple[float, float] | None = None,
    shape: tuple[int, int] | None = None,
    statistic: str = "median",
) -> tuple[np.ndarray, tuple[float, float, float, float, float, float]]:
    """Grid points to a DSM: the median (or max / mean) height of the points in each cell.

    Parameters
    ----------
    xyz : (N, 3) x, y, z [m].
    resolution_m : cell size [m].
    origin : (x_left, y_top) of the grid [m]; default the points' extent snapped to
        multiples of the resolution.
    shape : (rows, cols); default enough to hold all points.
    statistic : "median", "max" or "mean".

    Returns
    -------
    dsm : (rows, cols) float64, NaN in empty cells.
    transform : GDAL-order geotransform (x_left, res, 0, y_top, 0, -res).
    """
    pts = np.asarray(xyz, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise InputError(f"expected a non-empty (N, 3) array, got shape {pts.shape}", field="xyz")
    if not resolution_m > 0:
        raise InputError(f"resolution must be > 0 m, got {resolution_m}", field="resolution_m")
    if statistic not in ("median", "max", "mean"):
        raise InputError(f"statistic must be median, max or mean, got {statistic!r}",
                         field="statistic")
    res = float(resolution_m)
    if origin is None:
        origin = (np.floor(pts[:, 0].min() / res) * res, np.ceil(pts[:, 1].max() / res) * res)
    x0, y0 = float(origin[0]), float(origin[1])
    col = np.floor((pts[:, 0] - x0) / res).astype(np.int64)
    row = np.floor((y0 - pts[:, 1]) / res).astype(np.int64)
    if shape is None:
        shape = (int(row.max()) + 1, int(col.max()) + 1)
    rows, cols = shape
    inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
    cell = row[inside] * cols + col[inside]
    dsm = cell_statistic(cell, pts[inside, 2], rows * cols, statistic)
    return dsm.reshape(rows, cols), (x0, res, 0.0, y0, 0.0, -res)


def grid_dsm_loop(xyz: np.ndarray, resolution_m: float, origin, shape) -> np.ndarray:
    """Plain per-cell reference of :func:`grid_dsm` with the median (for tests)."""
    pts = np.asarray(xyz, dtype=np.float64)
    rows, cols = shape
    out = np.full(shape, np.nan)
    for r in range(rows):
        for c in range(cols):
            x_left = origin[0] + c * resolution_m
            y_top = origin[1] - r * resolution_m
            m = ((pts[:, 0] >= x_left) & (pts[:, 0] < x_left + resolution_m)
                 & (pts[:, 1] <= y_top) & (pts[:, 1] > y_top - resolution_m))
            if m.any():
                out[r, c] = np.median(pts[m, 2])
    return out


#: NMAD scale: 1.4826 * median absolute deviation estimates a Gaussian STD [-]
NMAD_SCALE = 1.4826


def compare_dsms(dsm: np.ndarray, reference: np.ndarray) -> dict:
    """Compare two DSMs on the same grid (e.g. ours against s2p's in the validation).

    Parameters
    ----------
    dsm, reference : (rows, cols) heights [m] on one grid; NaN = no data.

    Returns
    -------
    dict: ``median_abs_diff_m``, ``nmad_m`` (1.4826 * median |d - median d|), ``median_diff_m``
    (signed, dsm - reference), ``cells_valid`` / ``cells_valid_reference`` /
    ``cells_valid_both``, ``share_valid_both`` (of the reference's valid cells).
    """
    a = np.asarray(dsm, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        raise InputError(f"DSM shapes differ: {a.shape} vs reference {b.shape}; grid them alike",
                         field="dsm")
    both = np.isfinite(a) & np.isfinite(b)
    if not both.any():
        raise InputError("no cell is valid in both DSMs", field="dsm")
    d = a[both] - b[both]
    med = float(np.median(d))
    return {
        "median_abs_diff_m": float(np.median(np.abs(d))),
        "nmad_m": float(NMAD_SCALE * np.median(np.abs(d - med))),
        "median_diff_m": med,
        "cells_valid": int(np.isfinite(a).sum()),
        "cells_valid_reference": int(np.isfinite(b).sum()),
        "cells_valid_both": int(both.sum()),
        "share_valid_both": float(both.sum() / max(int(np.isfinite(b).sum()), 1)),
    }
