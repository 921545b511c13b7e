"""Sparse matches between two optical images and what they tell before dense matching.

- :func:`sparse_matches`: SIFT keypoints matched with Lowe's ratio test (OpenCV).
- :func:`relative_pointing_shift`: the secondary image's shift across its epipolar curves.
  Vendor RPCs of two images carry independent pointing errors; the part across the epipolar
  direction makes a one-dimensional search along the curves miss its match (0.74 px on the
  s2p Pleiades pair), the part along it only moves all heights alike. As in s2p's pointing
  correction (de Franchis et al. 2014, relative pointing error), the median cross-curve
  offset of the sparse matches is removed by shifting the secondary image.
- :func:`height_range_from_matches`: the search range from the matches' two-ray heights
  (robust percentiles plus a margin), as s2p's ``disp_range_method: sift`` does.
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.errors import InputError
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

    sift = cv2.SIFT_create(nfeatures=int(max_features))  # type: ignore[attr-defined]  # in cv2 >= 4.4, not in its stubs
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
    info = {"matches": len(h), "inliers": int(ok.sum()), "median_m": float(np.median(h[ok])),
            "median_residual_px": float(np.median(worst[ok]))}
    log.info("heights of %d inlier matches: %.1f .. %.1f m (percentiles %s), median %.1f m",
             info["inliers"], lo, hi, percentiles, info["median_m"])
    return float(lo - margin_m), float(hi + margin_m), info
