"""Shi-Tomasi corners of a SAR image by blocks: :func:`saropt.adjustment.tiepoints.match.sar_corners`' result
(same rows and cols, same order) with memory bounded by the block size, not the image.

``cv2.goodFeaturesToTrack`` (OpenCV 4 / 5, ``imgproc/src/featureselect.cpp``; Shi and
Tomasi 1994, "Good features to track") does, on the whole image:

1. the min-eigenvalue map ``cv2.cornerMinEigenVal`` (blockSize 3, Sobel aperture 3);
2. its maximum over the mask, and ``THRESH_TOZERO`` at quality x that maximum;
3. the 3 x 3 dilation of the thresholded map; a corner is a non-zero pixel equal to its
   dilation, inside the mask and off the image's outer pixel frame;
4. the corners sorted by response, ties by address (the later pixel in raster order first);
5. greedy selection: a corner is taken unless a taken one lies closer than ``minDistance``
   (squared integer distance < minDistance^2), until ``maxCorners`` are taken.

Steps 1-3 only look at a neighbourhood (the blurs before them, the Sobel and box filter
of step 1 and the dilation), so each block is computed from a window of the raw image
with a halo (:data:`HALO_PX` plus the smoothing blur's reach) and only its core is kept;
the blocks' cores tile the image. Step 2's maximum is global, so the blocks are visited
twice (first pass: the maximum; second: the local maxima above the threshold), then
steps 4 and 5 run on the collected (response, position) pairs, a few bytes per local
maximum. Windows start at multiples of :data:`ALIGN_PX` columns, so OpenCV's vectorised
filters see every pixel at the same lane as on the whole image (insurance: on this machine
unaligned windows gave the same responses too). tests/adjustment/tiepoints/test_windows.py checks
the corners against :func:`saropt.adjustment.tiepoints.match.sar_corners` on the study areas' SAR images.
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np

from saropt.streaming import sizes
from saropt.streaming.readers import Reader
from saropt.streaming.windows import blocks, grow, round_up

log = logging.getLogger(__name__)

#: smoothing of the SAR log amplitude before corner detection [px] (speckle)
CORNER_SIGMA_PX = 1.5

BLOCK_PX = sizes.CORNER_BLOCK_PX  # saropt.streaming.sizes
#: reach of the steps after the smoothing blur [px]: corner blur (CORNER_SIGMA_PX 1.5 ->
#: OpenCV's 13-tap kernel, 6 px) + Sobel 1 + box filter 1 + dilation 1 = 9; kept with slack
HALO_PX = 16
#: window columns (and rows) start at multiples of this [px] (SIMD lanes of OpenCV's filters)
ALIGN_PX = 64
#: cv2.cornerMinEigenVal's neighbourhood (goodFeaturesToTrack's default blockSize) [px]
EIG_BLOCK_PX = 3


def gaussian_radius_px(sigma_px: float) -> int:
    """Reach [px] of ``cv2.GaussianBlur(float image, (0, 0), sigma_px)``: OpenCV's kernel
    has ``round(8 sigma + 1) | 1`` taps for float images (``createGaussianKernels``)."""
    if sigma_px <= 0:
        return 0
    return (math.floor(sigma_px * 8 + 1 + 0.5) | 1) // 2


def positive_floor(read: Reader, shape, block_px: int = BLOCK_PX) -> float:
    """The smallest positive pixel of the raster (1.0 when none): the floor
    :func:`saropt.adjustment.tiepoints.match.smooth_log_amplitude` puts under zero and NaN pixels."""
    floor = math.inf
    for r0, r1, c0, c1 in blocks(shape, block_px):
        a = np.asarray(read(r0, r1, c0, c1), np.float32)
        pos = a > 0
        if pos.any():
            floor = min(floor, float(a[pos].min()))
    return floor if math.isfinite(floor) else 1.0


def corner_response(raw, *, smoothing_px: float = 0.0, floor: float | None = None):
    """The min-eigenvalue map (float32, raw's shape) of :func:`saropt.adjustment.tiepoints.match.sar_corners`'
    input: ``smooth_log_amplitude(raw, smoothing_px, floor=floor)``, its log1p, the corner
    blur, ``cv2.cornerMinEigenVal`` (step 1 above)."""
    from saropt.adjustment.tiepoints.similarity import smooth_log_amplitude

    a = smooth_log_amplitude(np.ascontiguousarray(raw), smoothing_px, floor=floor)
    img = np.log1p(np.maximum(np.nan_to_num(np.asarray(a, np.float64)), 0.0))
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), CORNER_SIGMA_PX)
    return cv2.cornerMinEigenVal(img, EIG_BLOCK_PX, ksize=3)


def _blocks(read, shape, block_px, smoothing_px, floor):
    """(core box, response of the window, window origin) per block, from windows with the
    halo rounded up to :data:`ALIGN_PX` (cores start at multiples of ``block_px``)."""
    margin = round_up(HALO_PX + gaussian_radius_px(smoothing_px), ALIGN_PX)
    for core in blocks(shape, block_px):
        wr0, wr1, wc0, wc1 = grow(core, margin, shape)
        eig = corner_response(read(wr0, wr1, wc0, wc1), smoothing_px=smoothing_px, floor=floor)
        yield core, eig, (wr0, wc0)


def block_corners(read: Reader, shape, n: int, *, min_distance_px: float = 15.0, border_px: int = 0,
                  quality: float = 0.01, smoothing_px: float = 0.0,
                  block_px: int = BLOCK_PX):
    """:func:`saropt.adjustment.tiepoints.match.sar_corners` of ``smooth_log_amplitude(image, smoothing_px)``
    by blocks: (rows, cols) [px] of up to ``n`` corners, in goodFeaturesToTrack's order.

    Parameters
    ----------
    read : a :class:`saropt.streaming.readers.Reader` (``read(r0, r1, c0, c1)`` -> 2-D
        array) of the raw SAR amplitude, rows r0:r1 and columns c0:c1 (half-open, zero-based
        [px]).
    shape : (rows, cols) of the whole image [px].
    n : corners at most (<= 0: no limit, as OpenCV).
    min_distance_px, border_px, quality : as :func:`saropt.adjustment.tiepoints.match.sar_corners`.
    smoothing_px : the sigma of :func:`saropt.adjustment.tiepoints.match.smooth_log_amplitude` [px]
        (its floor, the image's smallest positive pixel, is found by a first pass).
    block_px : core edge of a block [px]; the result does not depend on it.
    """
    h, w = int(shape[0]), int(shape[1])
    block_px = max(int(block_px), ALIGN_PX) // ALIGN_PX * ALIGN_PX
    b = int(border_px)
    m0, m1, n0, n1 = b, h - b, b, w - b  # the mask: rows m0:m1, cols n0:n1
    if m1 <= m0 or n1 <= n0:
        return np.zeros(0), np.zeros(0)
    floor = positive_floor(read, shape, block_px) if smoothing_px > 0 else None
    # first pass: the maximum response over the mask
    max_val = 0.0
    for (r0, r1, c0, c1), eig, (wr0, wc0) in _blocks(read, shape, block_px, smoothing_px, floor):
        y0, y1, x0, x1 = max(r0, m0), min(r1, m1), max(c0, n0), min(c1, n1)
        if y1 > y0 and x1 > x0:
            max_val = max(max_val, float(eig[y0 - wr0:y1 - wr0, x0 - wc0:x1 - wc0].max()))
    # second pass: local maxima of the thresholded map inside the mask and the inner frame
    vals, flat = [], []
    for (r0, r1, c0, c1), eig, (wr0, wc0) in _blocks(read, shape, block_px, smoothing_px, floor):
        _, eig = cv2.threshold(eig, max_val * quality, 0, cv2.THRESH_TOZERO)
        dil = cv2.dilate(eig, None)  # type: ignore[call-overload]  # None: the 3 x 3 default kernel
        y0, y1 = max(r0, m0, 1), min(r1, m1, h - 1)
        x0, x1 = max(c0, n0, 1), min(c1, n1, w - 1)
        if y1 <= y0 or x1 <= x0:
            continue
        e = eig[y0 - wr0:y1 - wr0, x0 - wc0:x1 - wc0]
        ok = (e != 0) & (e == dil[y0 - wr0:y1 - wr0, x0 - wc0:x1 - wc0])
        yy, xx = np.nonzero(ok)
        vals.append(e[yy, xx])
        flat.append((yy + y0).astype(np.int64) * w + (xx + x0))
    if not vals:
        return np.zeros(0), np.zeros(0)
    vals, flat = np.concatenate(vals), np.concatenate(flat)
    # step 4: by response, ties by address (greaterThanPtr: the larger pointer first)
    order = np.lexsort((-flat, -vals))
    rows, cols = select_spaced(flat[order] // w, flat[order] % w, n, min_distance_px)
    log.debug("block corners: %d local maxima, %d corners, max response %.3g",
              vals.size, rows.size, max_val)
    return rows.astype(float), cols.astype(float)


def select_spaced(rows, cols, n: int, min_distance_px: float):
    """Step 5: greedy selection of sorted integer positions, each at least
    ``min_distance_px`` from all taken before it (squared distance < min_distance_px^2
    rejects, as OpenCV's grid test), until ``n`` are taken (<= 0: all)."""
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    limit = rows.size if n <= 0 else min(int(n), rows.size)
    if min_distance_px < 1:
        return rows[:limit], cols[:limit]
    cell = max(round(min_distance_px), 1)
    d2 = float(min_distance_px) ** 2
    grid: dict[tuple[int, int], list[tuple[int, int]]] = {}
    taken: list[int] = []
    for i in range(rows.size):
        y, x = int(rows[i]), int(cols[i])
        yc, xc = y // cell, x // cell
        good = True
        for yy in (yc - 1, yc, yc + 1):
            for xx in (xc - 1, xc, xc + 1):
                for ty, tx in grid.get((yy, xx), ()):
                    if (x - tx) ** 2 + (y - ty) ** 2 < d2:
                        good = False
                        break
                if not good:
                    break
            if not good:
                break
        if good:
            grid.setdefault((yc, xc), []).append((y, x))
            taken.append(i)
            if len(taken) == limit:
                break
    idx = np.asarray(taken, np.int64)
    return rows[idx], cols[idx]
