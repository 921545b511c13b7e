"""RPC stereo of a real optical pair against a peer's DSM (issue 7, target ``validation``).

The pieces around the dense matcher for the real Pleiades pair of s2p's test data:

- :func:`roi_window`: s2p's region of interest (``x, y, w, h`` in the reference image) as a
  half-open (row0, row1, col0, col1) window; read it with ``read_raster(window=)``, whose RPC
  is shifted exactly to the crop.
- :func:`sparse_matches`: SIFT keypoints matched with Lowe's ratio test (OpenCV).
- :func:`relative_pointing_shift`: the secondary image's shift across its epipolar curves.
  Vendor RPCs of two images carry independent pointing errors; the part across the epipolar
  direction makes a one-dimensional search along the curves miss its match (here 0.7 px),
  the part along it only moves all heights alike. Like s2p's pointing correction (de
  Franchis et al. 2014, "On stereo-rectification of pushbroom images", relative pointing
  error), the median cross-curve offset of sparse matches is removed by shifting the
  secondary RPC (exact: LINE_OFF / SAMP_OFF).
- :func:`height_range_from_matches`: the search range from the sparse matches' triangulated
  heights (robust percentiles plus a margin), as s2p's ``disp_range_method: sift`` does.
- :func:`height_map_to_dsm`: a height map in the reference image geometry onto a given UTM
  grid (s2p's, so that both DSMs compare cell by cell), by intersecting each cell's vertical
  with the surface the height map describes.
- :func:`compare_with_target`: :func:`saropt.reconstruct.compare_dsms` plus the issue's
  target (median |dz| below a bound over at least as many cells as the reference has valid).
"""

from __future__ import annotations

import logging
from typing import Mapping

import numpy as np

from saropt.errors import InputError
from saropt.geodesy import utm_to_lonlat
from saropt.reconstruct import compare_dsms
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: Lowe's ratio test threshold of SIFT matching [-] (s2p uses 0.6-0.8)
SIFT_RATIO = 0.7
#: percentiles of the grey values mapped to 0 and 255 before SIFT [%]
STRETCH_PERCENTILES = (1.0, 99.0)
#: sparse matches whose two-ray residual exceeds this are outliers [px]
MATCH_RESIDUAL_PX = 1.0
#: percentiles of the matches' heights that bound the search range [%]
HEIGHT_PERCENTILES = (0.5, 99.5)
#: margin added on both sides of the percentile range [m]
HEIGHT_MARGIN_M = 15.0
#: height step used to find the epipolar direction [m]
EPIPOLAR_STEP_M = 50.0
#: iterations of the vertical-line / surface intersection of :func:`height_map_to_dsm`
DSM_ITERATIONS = 12
#: a cell converged when successive heights differ by less than this [m]
DSM_CONVERGED_M = 0.01
#: the issue's target: median |ours - s2p| below this [m]
TARGET_MEDIAN_ABS_M = 0.5


def roi_window(roi: Mapping, shape) -> tuple[int, int, int, int]:
    """s2p's ROI ``{"x": col0, "y": row0, "w": cols, "h": rows}`` as (row0, row1, col0, col1).

    Raises InputError (naming the field) when a key is missing, not a positive integer, or
    when the window leaves the image of ``shape`` (rows, cols).
    """
    vals = {}
    for key in ("x", "y", "w", "h"):
        if key not in roi:
            raise InputError(f"ROI lacks {key!r}; expected keys x, y, w, h [px]", field=f"roi.{key}")
        v = roi[key]
        if isinstance(v, bool) or int(v) != v or v < 0 or (key in "wh" and v == 0):
            raise InputError(f"ROI {key}={v!r}; expected a non-negative integer (w, h > 0)",
                             field=f"roi.{key}")
        vals[key] = int(v)
    r0, c0 = vals["y"], vals["x"]
    r1, c1 = r0 + vals["h"], c0 + vals["w"]
    if r1 > shape[0] or c1 > shape[1]:
        raise InputError(f"ROI rows {r0}:{r1}, cols {c0}:{c1} leave the {shape[0]} x {shape[1]} "
                         "image", field="roi")
    return r0, r1, c0, c1


def to_uint8(image: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Linear stretch of the valid grey values between :data:`STRETCH_PERCENTILES` to 0..255."""
    img = np.asarray(image, dtype=np.float64)
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, bool) & np.isfinite(img))
    if not ok.any():
        raise InputError("image has no valid pixel to stretch", field="image")
    lo, hi = np.percentile(img[ok], STRETCH_PERCENTILES)
    out = np.clip((np.where(ok, img, lo) - lo) / max(hi - lo, 1e-12) * 255.0, 0, 255)
    return out.astype(np.uint8)


def sparse_matches(ref_image, sec_image, *, ratio: float = SIFT_RATIO, max_features: int = 0):
    """SIFT keypoints of both images matched by Lowe's ratio test (OpenCV).

    Parameters
    ----------
    ref_image, sec_image : 2-D grey images (any dtype; stretched to 8 bits).
    ratio : ratio test threshold; max_features : keypoints per image (0: all).

    Returns
    -------
    ref_rc, sec_rc : (N, 2) float64 (row, col) [px, pixel-centre convention] of the matches.
    """
    import cv2

    sift = cv2.SIFT_create(nfeatures=int(max_features))
    ka, da = sift.detectAndCompute(to_uint8(ref_image), None)
    kb, db = sift.detectAndCompute(to_uint8(sec_image), None)
    if da is None or db is None or len(ka) < 2 or len(kb) < 2:
        raise InputError("too few SIFT keypoints to match (flat or empty image?)", field="image")
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(da, db, k=2)
    good = [m for m, *rest in pairs if rest and m.distance < ratio * rest[0].distance]
    # OpenCV keypoints are (x, y) with integer values at pixel centres, as here
    ref_rc = np.array([ka[m.queryIdx].pt[::-1] for m in good], dtype=np.float64).reshape(-1, 2)
    sec_rc = np.array([kb[m.trainIdx].pt[::-1] for m in good], dtype=np.float64).reshape(-1, 2)
    log.info("SIFT: %d / %d keypoints, %d matches pass the ratio test", len(ka), len(kb), len(good))
    return ref_rc, sec_rc


def epipolar_geometry(ref: SensorModel, sec: SensorModel, ref_rc: np.ndarray, h0: float,
                      step_m: float = EPIPOLAR_STEP_M):
    """Points and unit directions of the epipolar curves of reference pixels in ``sec``.

    Returns (q0, direction): (N, 2) (row, col) in ``sec`` of each pixel localized at ``h0``
    [m], and the (N, 2) unit tangent of its curve there (towards increasing height).
    """
    rc = np.asarray(ref_rc, dtype=np.float64).reshape(-1, 2)

    def along(h):
        lon, lat = ref.localize(rc[:, 0], rc[:, 1], np.full(len(rc), float(h)))
        return np.stack(sec.project(lon, lat, np.full(len(rc), float(h))), axis=-1)

    q0 = along(h0)
    t = along(h0 + step_m) - q0
    return q0, t / np.linalg.norm(t, axis=1, keepdims=True)


def relative_pointing_shift(ref: SensorModel, sec: SensorModel, ref_rc, sec_rc, h0: float):
    """Shift (drow, dcol) [px] of the secondary image that removes the cross-curve offset.

    Each match's offset from its reference pixel's epipolar curve (:func:`epipolar_geometry`
    at ``h0``, straight over a few pixels) is measured along the curve normal; the median
    times the median normal is the shift. Apply it as ``sec_rpc.shifted(drow, dcol)``.

    Returns (drow, dcol, offsets) with ``offsets`` the (N,) signed cross-curve offsets [px]
    before the correction.
    """
    sec_rc = np.asarray(sec_rc, dtype=np.float64).reshape(-1, 2)
    if len(sec_rc) < 3:
        raise InputError(f"{len(sec_rc)} sparse matches; at least 3 are needed for the "
                         "pointing correction", field="matches")
    q0, t = epipolar_geometry(ref, sec, ref_rc, h0)
    normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
    offsets = np.sum((sec_rc - q0) * normal, axis=1)
    med = float(np.median(offsets))
    n = np.median(normal, axis=0)
    n /= np.linalg.norm(n)
    log.info("relative pointing: median cross-curve offset %.3f px (IQR %.3f px)", med,
             float(np.subtract(*np.percentile(offsets, [75, 25]))))
    return med * float(n[0]), med * float(n[1]), offsets


def height_range_from_matches(ref: SensorModel, sec: SensorModel, ref_rc, sec_rc, *,
                              h0: float, percentiles=HEIGHT_PERCENTILES,
                              margin_m: float = HEIGHT_MARGIN_M,
                              max_residual_px: float = MATCH_RESIDUAL_PX):
    """Height search range from sparse matches: two-ray heights, percentiles, margin.

    Matches whose largest reprojection residual exceeds ``max_residual_px`` are outliers.
    Returns (h_min, h_max, info) [m]; info has ``matches``, ``inliers``, ``median_m`` and
    ``median_residual_px``.
    """
    from saropt.triangulate import triangulate

    a = np.asarray(ref_rc, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(sec_rc, dtype=np.float64).reshape(-1, 2)
    _, _, h, res = triangulate([ref, sec], [a[:, 0], b[:, 0]], [a[:, 1], b[:, 1]], h0=h0)
    worst = np.nanmax(res, axis=0)
    ok = np.isfinite(h) & (worst <= max_residual_px)
    if ok.sum() < 3:
        raise InputError(f"only {int(ok.sum())} of {len(h)} sparse matches triangulate within "
                         f"{max_residual_px} px; cannot bound the heights", field="matches")
    lo, hi = np.percentile(h[ok], percentiles)
    info = {"matches": int(len(h)), "inliers": int(ok.sum()), "median_m": float(np.median(h[ok])),
            "median_residual_px": float(np.median(worst[ok]))}
    log.info("heights of %d inlier matches: %.1f .. %.1f m (percentiles %s), median %.1f m",
             info["inliers"], lo, hi, percentiles, info["median_m"])
    return float(lo - margin_m), float(hi + margin_m), info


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


def height_map_to_dsm(ref: SensorModel, height: np.ndarray, transform, shape, epsg: int, *,
                      offset=(0, 0), iterations: int = DSM_ITERATIONS,
                      converged_m: float = DSM_CONVERGED_M) -> np.ndarray:
    """A height map in reference image geometry onto a UTM grid (cell-centre sampling).

    For every cell centre (x, y) the vertical line is intersected with the surface the
    height map describes: h <- H(ref.project(x, y, h)) by fixed-point iteration from the
    map's median, H the bilinear interpolation of the valid heights (:func:`_bilinear_valid`).
    It converges where the surface slope times the view's off-nadir tangent is below 1
    (all but near-vertical walls for a near-nadir view); cells that do not converge within
    ``iterations``, or whose vertical meets no valid height, are NaN.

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
    t = tuple(transform)[:6] if not hasattr(transform, "to_gdal") else transform.to_gdal()
    x_left, res_x, _, y_top, _, res_y = (float(v) for v in t)
    rr, cc = np.mgrid[0:int(shape[0]), 0:int(shape[1])]
    lon, lat = utm_to_lonlat(x_left + (cc + 0.5) * res_x, y_top + (rr + 0.5) * res_y, int(epsg))
    lon, lat = np.asarray(lon).ravel(), np.asarray(lat).ravel()
    h = np.full(lon.shape, float(np.nanmedian(h_map)))
    done = np.zeros(lon.shape, dtype=bool)
    for _ in range(int(iterations)):
        todo = np.flatnonzero(~done & np.isfinite(h))
        if todo.size == 0:
            break
        try:
            r, c = ref.project(lon[todo], lat[todo], h[todo], check_validity=False)
        except TypeError:
            r, c = ref.project(lon[todo], lat[todo], h[todo])
        new = _bilinear_valid(h_map, np.asarray(r) - offset[0], np.asarray(c) - offset[1])
        done[todo] = np.abs(new - h[todo]) < converged_m
        h[todo] = new
    h[~done] = np.nan
    log.info("height map onto a %d x %d grid: %d cells (%.1f %%) filled", shape[0], shape[1],
             int(done.sum()), 100.0 * done.mean())
    return h.reshape(int(shape[0]), int(shape[1]))


def compare_with_target(dsm: np.ndarray, reference: np.ndarray,
                        target_median_abs_m: float = TARGET_MEDIAN_ABS_M) -> dict:
    """:func:`saropt.reconstruct.compare_dsms` plus the issue's target.

    Adds ``target`` = {``median_abs_diff_below_m``, ``met_accuracy`` (median |d| below it),
    ``met_coverage`` (our valid cells >= the reference's), ``met`` (both)}.
    """
    out = compare_dsms(dsm, reference)
    acc = out["median_abs_diff_m"] < target_median_abs_m
    cov = out["cells_valid"] >= out["cells_valid_reference"]
    out["target"] = {"median_abs_diff_below_m": float(target_median_abs_m),
                     "met_accuracy": bool(acc), "met_coverage": bool(cov), "met": bool(acc and cov)}
    return out
