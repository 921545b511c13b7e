"""Optical-optical matching through a local rectification (a cross-check, not the paper's way).

The paper matches along epipolar curves in the reference geometry
(``saropt.matching.epipolar_volume``). For a small crop of two optical RPC images an affine
rectification is as good (s2p works that way): the curves are straight and parallel to
well below a pixel over a few hundred pixels. Here:

1. the secondary image is resampled into the reference crop's geometry through the ground
   plane at height ``h_ref`` (``sec.project(ref.localize(p, h_ref))``), so a point at height
   h appears displaced by about (h - h_ref) * v, v the epipolar direction in the reference
   image [px / m];
2. both are rotated so that v points to -x, and :func:`saropt.matching.match_rectified`
   (left column x matches right column x - d) finds d;
3. each reference pixel's d (rotated back) gives its secondary pixel exactly, and the two
   rays are intersected (:func:`saropt.triangulate.triangulate`): the height map in the
   reference geometry carries no linearisation.

The only approximation is the constant direction v over the crop (measured by
``direction_spread_px`` in the returned info).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from saropt.errors import InputError
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: height step used to measure the epipolar direction in the reference image [m]
DIRECTION_STEP_M = 10.0
#: resampling margin beyond the largest parallax (covers a 9 x 7 census window) [px]
PAD_EXTRA_PX = 8


def _rotation(v_rowcol: np.ndarray, shape) -> tuple[np.ndarray, tuple[int, int]]:
    """2 x 3 affine (OpenCV, x = col, y = row) turning v to -x, and the output (w, h)."""
    ang = math.atan2(float(v_rowcol[0]), float(v_rowcol[1]))  # angle of v in (x, y)
    rot = math.pi - ang  # rotate v by this to point along -x
    c, s = math.cos(rot), math.sin(rot)
    lin = np.array([[c, -s], [s, c]])
    rows, cols = shape
    corners = np.array([[-0.5, -0.5], [cols - 0.5, -0.5], [-0.5, rows - 0.5],
                        [cols - 0.5, rows - 0.5]])
    turned = corners @ lin.T
    lo = np.floor(turned.min(axis=0) + 0.5)
    size = np.ceil(turned.max(axis=0) + 0.5) - lo
    m = np.hstack([lin, -lo[:, None]])
    return m, (int(size[0]), int(size[1]))


def _epipolar_direction(ref, sec, shape, h_ref, step=DIRECTION_STEP_M):
    """v [px / m] (row, col) in the reference image at a 3 x 3 grid of the crop."""
    rows, cols = shape
    r, c = np.meshgrid(np.linspace(0, rows - 1, 3), np.linspace(0, cols - 1, 3), indexing="ij")
    r, c = r.ravel(), c.ravel()
    lon, lat = ref.localize(r, c, np.full(r.size, h_ref + step))
    qr, qc = sec.project(lon, lat, np.full(r.size, h_ref + step))
    lon2, lat2 = sec.localize(np.asarray(qr), np.asarray(qc), np.full(r.size, h_ref))
    pr, pc = ref.project(lon2, lat2, np.full(r.size, h_ref))
    return np.stack([np.asarray(pr) - r, np.asarray(pc) - c], axis=1) / step


def match_locally_rectified(ref_image, sec_image, ref: SensorModel, sec: SensorModel,
                            h_min: float, h_max: float, *, h_ref: float | None = None,
                            **match_params):
    """Height map of the reference crop by rectified SGM and two-ray intersection.

    Parameters
    ----------
    ref_image : (rows, cols) reference crop; ``ref`` its model (crop coordinates).
    sec_image : secondary image (whole or crop); ``sec`` its model.
    h_min, h_max : height search range [m above the ellipsoid].
    h_ref : height of the resampling plane [m]; default the middle of the range.
    **match_params : passed to :func:`saropt.matching.match_rectified` (cost, paths,
        levels, p1, p2, census_window, lr_threshold_px, ...).

    Returns
    -------
    height : (rows, cols) float64 [m], NaN where unmatched.
    info : dict with ``h_ref_m``, ``px_per_m``, ``disparity_range``, ``direction_spread_px``
        (largest cross-direction drift of v over the crop across the disparity range),
        ``valid_share``.
    """
    import cv2

    from saropt.matching import match_rectified
    from saropt.triangulate import triangulate

    left = np.asarray(ref_image, dtype=np.float32)
    if left.ndim != 2 or not h_max > h_min:
        raise InputError(f"need a 2-D reference and h_max > h_min, got shape {left.shape}, "
                         f"range [{h_min}, {h_max}]", field="h_max")
    shape = left.shape
    h_ref = 0.5 * (h_min + h_max) if h_ref is None else float(h_ref)
    v_all = _epipolar_direction(ref, sec, shape, h_ref)
    v = np.median(v_all, axis=0)
    px_per_m = float(np.hypot(*v))
    d_lo = math.floor((h_min - h_ref) * px_per_m)
    d_hi = math.ceil((h_max - h_ref) * px_per_m)
    # the secondary is resampled on the crop grown by the largest parallax and a census
    # half-window, so that edge pixels keep their whole search range
    pad = max(abs(d_lo), abs(d_hi)) + PAD_EXTRA_PX
    big = (shape[0] + 2 * pad, shape[1] + 2 * pad)
    rr, cc = np.mgrid[0:big[0], 0:big[1]].astype(np.float64) - pad
    lon, lat = ref.localize(rr, cc, np.full(big, h_ref))
    qr, qc = sec.project(lon, lat, np.full(big, h_ref))
    warped = cv2.remap(np.asarray(sec_image, dtype=np.float32), np.asarray(qc, np.float32),
                       np.asarray(qr, np.float32), cv2.INTER_CUBIC,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
    nan = float("nan")
    lpad = np.full(big, np.nan, dtype=np.float32)
    lpad[pad:pad + shape[0], pad:pad + shape[1]] = left
    m, size = _rotation(v, big)
    lrot = cv2.warpAffine(lpad, m, size, flags=cv2.INTER_CUBIC, borderValue=nan)
    rrot = cv2.warpAffine(warped, m, size, flags=cv2.INTER_CUBIC, borderValue=nan)
    cross = np.abs(v_all[:, 0] * v[1] - v_all[:, 1] * v[0]) / px_per_m  # |v_i x unit v|
    spread = float(np.max(cross) * max(abs(d_lo), abs(d_hi)) / px_per_m)
    log.info("rectified: v = (%.4f, %.4f) px/m, disparities %d..%d, direction drift %.3f px",
             v[0], v[1], d_lo, d_hi, spread)
    disp = match_rectified(lrot, rrot, d_lo, d_hi, **match_params)
    # back to the padded grid: dst(p) = disp(m p) (nearest keeps invalid pixels apart)
    d_big = cv2.warpAffine(disp, m, (big[1], big[0]),
                           flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderValue=nan)
    d_ref = d_big[pad:pad + shape[0], pad:pad + shape[1]]
    # left pixel p matches rotated-right (x - d, y): back in the reference, p - d * u
    u = np.linalg.inv(m[:, :2]) @ np.array([1.0, 0.0])  # (x, y) per unit disparity
    ok = np.isfinite(d_ref)
    r, c = np.nonzero(ok)
    r, c, d = r.astype(np.float64), c.astype(np.float64), d_ref[ok].astype(np.float64)
    pr, pc = r - d * u[1], c - d * u[0]
    lo2, la2 = ref.localize(pr, pc, np.full(r.size, h_ref))
    sr, sc = sec.project(lo2, la2, np.full(r.size, h_ref))
    _, _, h, _ = triangulate([ref, sec], [r, np.asarray(sr)], [c, np.asarray(sc)], h0=h_ref)
    height = np.full(shape, np.nan)
    height[ok] = h
    info = {"h_ref_m": h_ref, "px_per_m": px_per_m, "disparity_range": [d_lo, d_hi],
            "direction_spread_px": spread, "valid_share": float(np.isfinite(height).mean())}
    return height, info
