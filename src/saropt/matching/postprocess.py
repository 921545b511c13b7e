"""From the summed cost S to a disparity: winner-takes-all, quadratic subpixel refinement,
left-right consistency check (Hirschmueller 2008, section 3.4 / 4.1) and an optional
minimum-region-size (speckle) filter, off by default as in the paper.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit, prange
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

#: left-right check threshold [px] (Hirschmueller 2008 uses 1)
LR_THRESHOLD_PX = 1.0
#: disparities are scaled by this factor to int16 for OpenCV's speckle filter
SPECKLE_SCALE = 16


def wta(total):
    """Winner-takes-all: (H, W) int32 index of the lowest S per pixel (first on ties),
    and (H, W) int32 that lowest S. Rows in parallel (:func:`saropt.parallel.run_chunks`)."""
    h, w, nd = total.shape
    idx = np.empty((h, w), np.int32)
    best = np.empty((h, w), np.int32)
    run_chunks(_wta_rows, h, total, idx, best)
    return idx, best


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _wta_rows(total, idx, best, r0, r1):
    h, w, nd = total.shape
    for r in range(r0, r1):
        for c in range(w):
            b = np.int32(total[r, c, 0])
            bi = 0
            for k in range(1, nd):
                v = np.int32(total[r, c, k])
                if v < b:
                    b = v
                    bi = k
            idx[r, c] = bi
            best[r, c] = b


def subpixel_quadratic(total, idx):
    """Quadratic (parabola) refinement of a WTA index.

    For S_-, S_0, S_+ at idx-1, idx, idx+1 the vertex is at
    idx + (S_- - S_+) / (2 (S_- - 2 S_0 + S_+)); the offset is clipped to [-0.5, 0.5] and
    left 0 at the ends of the range or where the curvature is not positive.
    Returns (H, W) float32 refined index.
    """
    h, w, nd = total.shape
    out = np.empty((h, w), np.float32)
    run_chunks(_subpixel_rows, h, total, idx, out)
    return out


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _subpixel_rows(total, idx, out, r0, r1):
    h, w, nd = total.shape
    for r in range(r0, r1):
        for c in range(w):
            k = idx[r, c]
            off = 0.0
            if k > 0 and k < nd - 1:
                a = float(total[r, c, k - 1])
                b = float(total[r, c, k])
                d = float(total[r, c, k + 1])
                den = a - 2.0 * b + d
                if den > 0.0:
                    off = (a - d) / (2.0 * den)
                    off = min(max(off, -0.5), 0.5)
            out[r, c] = k + off


@njit(parallel=True, cache=True)
def right_wta(total, min_disp):
    """Disparity of the right view from the left volume (Hirschmueller 2008, 3.4):
    for right pixel (r, x) the hypotheses are left pixels x + d, i.e.
    D_r(r, x) = argmin_k S(r, x + min_disp + k, k). Returns (H, W) float32, NaN where no
    hypothesis lies inside the left image."""
    h, w, nd = total.shape
    out = np.empty((h, w), np.float32)
    for r in prange(h):
        for x in range(w):
            b = np.int32(1 << 30)
            bi = -1
            for k in range(nd):
                c = x + min_disp + k
                if c >= 0 and c < w:
                    v = np.int32(total[r, c, k])
                    if v < b:
                        b = v
                        bi = k
            out[r, x] = np.nan if bi < 0 else np.float32(min_disp + bi)
    return out


@njit(parallel=True, cache=True)
def lr_consistent(disp_left, disp_right, threshold):
    """True where |D_l(x) - D_r(x - D_l(x))| <= threshold (right column rounded).

    disp_left, disp_right : (H, W) float32 disparities, NaN invalid. Returns (H, W) bool.
    """
    h, w = disp_left.shape
    ok = np.zeros((h, w), np.bool_)
    for r in prange(h):
        for c in range(w):
            d = disp_left[r, c]
            if np.isnan(d):
                continue
            x = int(np.floor(c - d + 0.5))
            if x < 0 or x >= w:
                continue
            e = disp_right[r, x]
            if not np.isnan(e) and abs(d - e) <= threshold:
                ok[r, c] = True
    return ok


def min_region_filter(disp: np.ndarray, min_size: int, max_diff: float = 1.0) -> np.ndarray:
    """Invalidate connected regions (4-neighbours differing <= max_diff) smaller than
    min_size pixels (OpenCV filterSpeckles on disparity x 16). NaN stays NaN; returns a
    new float32 array."""
    d = np.asarray(disp, np.float32)
    bad = ~np.isfinite(d)
    lo = float(np.nanmin(d)) if (~bad).any() else 0.0
    scaled = np.rint((np.where(bad, lo, d) - lo + 1.0) * SPECKLE_SCALE)
    if scaled.max(initial=0) > 32000:
        raise ValueError("disparity range too wide for the int16 speckle filter")
    img = scaled.astype(np.int16)
    img[bad] = 0
    if min_size > 1:   # OpenCV removes regions of at most maxSpeckleSize pixels
        cv2.filterSpeckles(img, 0, int(min_size) - 1, int(round(max_diff * SPECKLE_SCALE)))
    out = d.copy()
    out[(img == 0) | bad] = np.nan
    return out


#: packed right-view state where no hypothesis has been seen (value 65535, index 65535)
_NO_PACK = 0xFFFFFFFF


@njit(inline="always")
def _argmin_first(s, nd):
    """(min, first index of the min) of s[0:nd], both loops vectorisable."""
    m = s[0]
    for k in range(1, nd):
        m = min(m, s[k])
    bi = nd
    for k in range(nd):
        bi = min(bi, k if s[k] == m else nd)
    return m, bi


@njit(inline="always")
def _right_update(s, rb, j0, k0, k1):
    """rb[j0 + k] = min(rb[j0 + k], S_k << 16 | k) for k0 <= k < k1.

    The packed minimum keeps the lowest cost and, on ties, the lowest k. Slices indexed
    from 0 let the compiler drop the negative-index wrap-around and vectorise.
    """
    dst = rb[j0 + k0:j0 + k1]
    src = s[k0:k1]
    kb = np.uint32(k0)
    for i in range(k1 - k0):
        dst[i] = min(dst[i], (np.uint32(src[i]) << np.uint32(16)) | (kb + np.uint32(i)))


@njit(inline="always")
def _subpixel_offset(s, m, bi, nd):
    off = 0.0
    if bi > 0 and bi < nd - 1:
        a = float(s[bi - 1])
        e = float(s[bi + 1])
        den = a - 2.0 * float(m) + e
        if den > 0.0:
            off = min(max((a - e) / (2.0 * den), -0.5), 0.5)
    return off


@njit(inline="always")
def _lr_row(out_row, sub, idx, cost_row, valid_row, rb, min_disp, lr_check, threshold,
            invalid):
    """Finish one row: validity, own-match cost and the left-right check against the
    packed right view ``rb`` (index w - 1 - x for right pixel x)."""
    w = out_row.size
    for c in range(w):
        ok = valid_row[c] and cost_row[c, idx[c]] < invalid
        if ok and lr_check:
            x = int(np.floor(c - (min_disp + sub[c]) + 0.5))
            if x >= 0 and x < w:
                p = rb[w - 1 - x]
                ok = p != np.uint32(_NO_PACK) and \
                    abs(sub[c] - np.float32(p & np.uint32(0xFFFF))) <= threshold
            else:
                ok = False
        out_row[c] = sub[c] if ok else np.nan


@njit(parallel=True, cache=True)
def rectified_finish(total, cost, valid_l, min_disp, subpixel, lr_check, threshold, invalid):
    """WTA, quadratic subpixel, right-view WTA and left-right check of a rectified pair in
    one pass over S, row by row (what `wta`, `subpixel_quadratic`, `right_wta` and
    `lr_consistent` do one after the other).

    The right view keeps, per right pixel, min over k of (S << 16 | k) in a uint32: the
    lowest cost, the lowest hypothesis on ties, as `right_wta`.

    Returns (H, W) float32 hypothesis index (disparity - min_disp), NaN where the left
    pixel is nodata, its winner's own cost is ``invalid`` (no match inside the other
    image) or the check fails.
    """
    h, w, nd = total.shape
    out = np.empty((h, w), np.float32)
    for r in prange(h):
        idx = np.empty(w, np.int64)
        sub = np.empty(w, np.float32)
        rb = np.full(w, np.uint32(_NO_PACK), np.uint32)
        for c in range(w):
            s = total[r, c]
            m, bi = _argmin_first(s, nd)
            idx[c] = bi
            sub[c] = bi + (_subpixel_offset(s, m, bi, nd) if subpixel else 0.0)
            if lr_check:
                # right pixel x = c - min_disp - k sees this left pixel at hypothesis k
                base = c - min_disp
                k0 = max(0, base - (w - 1))
                k1 = min(nd, base + 1)
                if k1 > k0:
                    _right_update(s, rb, w - 1 - base, k0, k1)
        _lr_row(out[r], sub, idx, cost[r], valid_l[r], rb, min_disp, lr_check, threshold,
                invalid)
    return out
