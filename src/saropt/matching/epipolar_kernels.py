"""Numba kernels of the epipolar-curve matcher (`saropt.matching.epipolar_volume`).

Positions in the other image are polynomials in the normalised height t per reference
pixel (coefficients from `saropt.matching.projection_grid`), evaluated by Horner's rule.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.matching.census import popcount64
from saropt.matching.costs import COST_SCALE
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks


@njit(inline="always")
def _position(coef, r, c, t):
    m = coef.shape[2]
    pr = coef[r, c, m - 1, 0]
    pc = coef[r, c, m - 1, 1]
    for a in range(m - 2, -1, -1):
        pr = pr * t + coef[r, c, a, 0]
        pc = pc * t + coef[r, c, a, 1]
    return pr, pc


def warp_slice(coef, h0, k, step, h_mid, h_half, other, other_valid, out, out_valid):
    """The other image sampled (bilinear) at every reference pixel's position for
    hypothesis k (height h0 + k * step); out_valid False outside the image or where any of
    the four samples is nodata or the position is unknown (NaN). Rows in parallel: the
    parallel loops of this module are Python threads over serial kernels
    (:mod:`saropt.parallel`, issue 19)."""
    run_chunks(_warp_rows, h0.shape[0], coef, h0, float(k), float(step), float(h_mid),
               float(h_half), other, other_valid, out, out_valid)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _warp_rows(coef, h0, k, step, h_mid, h_half, other, other_valid, out, out_valid, r0, r1):
    for r in range(r0, r1):
        _warp_row(coef, h0, k, step, h_mid, h_half, other, other_valid, out, out_valid, r)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _warp_row(coef, h0, k, step, h_mid, h_half, other, other_valid, out, out_valid, r):
    """Row r of :func:`warp_slice`."""
    w = h0.shape[1]
    ho, wo = other.shape
    for c in range(w):
        t = (h0[r, c] + k * step - h_mid) / h_half
        y, x = _position(coef, r, c, t)
        out[r, c] = 0.0
        out_valid[r, c] = False
        if not (y >= 0.0 and x >= 0.0 and y <= ho - 1.0 and x <= wo - 1.0):
            continue
        y0 = min(int(y), ho - 2) if ho > 1 else 0
        x0 = min(int(x), wo - 2) if wo > 1 else 0
        y1 = min(y0 + 1, ho - 1)
        x1 = min(x0 + 1, wo - 1)
        if not (other_valid[y0, x0] and other_valid[y0, x1] and other_valid[y1, x0]
                and other_valid[y1, x1]):
            continue
        fy = y - y0
        fx = x - x0
        out[r, c] = ((1 - fy) * ((1 - fx) * other[y0, x0] + fx * other[y0, x1])
                     + fy * ((1 - fx) * other[y1, x0] + fx * other[y1, x1]))
        out_valid[r, c] = True


@njit(cache=True)
def _warp_serial(coef, h0, k, step, h_mid, h_half, other, other_valid, out, out_valid):
    h, w = h0.shape
    ho, wo = other.shape
    for r in range(h):
        for c in range(w):
            t = (h0[r, c] + k * step - h_mid) / h_half
            y, x = _position(coef, r, c, t)
            out[r, c] = 0.0
            out_valid[r, c] = False
            if not (y >= 0.0 and x >= 0.0 and y <= ho - 1.0 and x <= wo - 1.0):
                continue
            y0 = min(int(y), ho - 2)
            x0 = min(int(x), wo - 2)
            if not (other_valid[y0, x0] and other_valid[y0, x0 + 1]
                    and other_valid[y0 + 1, x0] and other_valid[y0 + 1, x0 + 1]):
                continue
            fy = y - y0
            fx = x - x0
            out[r, c] = ((1 - fy) * ((1 - fx) * other[y0, x0] + fx * other[y0, x0 + 1])
                         + fy * ((1 - fx) * other[y0 + 1, x0] + fx * other[y0 + 1, x0 + 1]))
            out_valid[r, c] = True


def epipolar_cost_volume(coef, h0, step, h_mid, h_half, other, other_valid, cref, bref,
                         ref_valid, win_rows, win_cols, lut, table, w_mi, w_census,
                         q_offset, q_scale, nbins, out):
    """The whole (H, W, D) cost volume, parallel over hypotheses: for each k the other
    image is warped into reference geometry at height h0 + k * step, its census (window
    win_rows x win_cols, replicate border) compared with the reference census ``cref``
    and its MI bin looked up with the reference bin ``bref`` in ``table`` (Eq. 43 mix
    with weights w_mi, w_census)."""
    run_chunks(_cost_slices, out.shape[2], coef, h0, float(step), float(h_mid), float(h_half),
               other, other_valid, cref, bref, ref_valid, int(win_rows), int(win_cols), lut,
               table, float(w_mi), float(w_census), float(q_offset), float(q_scale),
               int(nbins), out)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _cost_slices(coef, h0, step, h_mid, h_half, other, other_valid, cref, bref, ref_valid,
                 win_rows, win_cols, lut, table, w_mi, w_census, q_offset, q_scale, nbins, out,
                 k0, k1):
    for k in range(k0, k1):
        _cost_slice(coef, h0, step, h_mid, h_half, other, other_valid, cref, bref, ref_valid,
                    win_rows, win_cols, lut, table, w_mi, w_census, q_offset, q_scale, nbins,
                    out, k)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _cost_slice(coef, h0, step, h_mid, h_half, other, other_valid, cref, bref, ref_valid,
                win_rows, win_cols, lut, table, w_mi, w_census, q_offset, q_scale, nbins, out,
                k):
    """Hypothesis k of :func:`epipolar_cost_volume`: out[:, :, k]."""
    h, w = h0.shape
    hr = win_rows // 2
    hc = win_cols // 2
    img = np.empty((h, w), np.float32)
    ok = np.empty((h, w), np.bool_)
    _warp_serial(coef, h0, float(k), step, h_mid, h_half, other, other_valid, img, ok)
    for r in range(h):
        for c in range(w):
            if not ref_valid[r, c]:
                out[r, c, k] = 0
                continue
            if not ok[r, c]:
                out[r, c, k] = COST_SCALE
                continue
            v = 0.0
            centre = img[r, c]
            if w_census > 0.0:
                code = np.uint64(0)
                for i in range(-hr, hr + 1):
                    rr = min(max(r + i, 0), h - 1)
                    for j in range(-hc, hc + 1):
                        if i == 0 and j == 0:
                            continue
                        cc = min(max(c + j, 0), w - 1)
                        code = code << np.uint64(1)
                        if img[rr, cc] < centre:
                            code = code | np.uint64(1)
                v += w_census * lut[popcount64(code ^ cref[r, c])]
            if w_mi > 0.0:
                b = np.rint((centre - q_offset) * q_scale)
                b = min(max(b, 0.0), nbins - 1.0)
                v += w_mi * table[bref[r, c], int(b)]
            out[r, c, k] = np.uint16(v + 0.5)


@njit(cache=True)
def other_view_heights(total, coef, h0, step, h_mid, h_half, ho, wo):
    """For every other-image pixel, the height of the (p, k) with the lowest S landing on
    it (nearest pixel); NaN where none lands."""
    h, w, nd = total.shape
    best = np.full((ho, wo), 1 << 30, np.int64)
    height = np.full((ho, wo), np.nan)
    for r in range(h):
        for c in range(w):
            for k in range(nd):
                hk = h0[r, c] + k * step
                y, x = _position(coef, r, c, (hk - h_mid) / h_half)
                if not (y > -0.5 and x > -0.5 and y < ho - 0.5 and x < wo - 0.5):
                    continue
                yi = int(y + 0.5)
                xi = int(x + 0.5)
                s = np.int64(total[r, c, k])
                if s < best[yi, xi]:
                    best[yi, xi] = s
                    height[yi, xi] = hk
    return height


def consistent_heights(index, coef, h0, step, h_mid, h_half, other_height, threshold):
    """(H, W) bool: the pixels whose height (fractional hypothesis ``index``, NaN where
    none) agrees within ``threshold`` hypothesis steps with the height the other view's
    matching gave the pixel it lands on (nearest pixel of ``other_height``)."""
    dist = left_right_distance(index, coef, h0, step, h_mid, h_half, other_height)
    with np.errstate(invalid="ignore"):
        return dist <= threshold


def left_right_distance(index, coef, h0, step, h_mid, h_half, other_height):
    """(H, W) float32: |height of the pixel (fractional hypothesis ``index``) - the height
    the other view's matching gave the pixel it lands on| in hypothesis steps; NaN where
    ``index`` is NaN, the pixel lands outside the other image or no other-view height
    exists there."""
    dist = np.full(index.shape, np.nan, np.float32)  # here, not in the kernel: one parallel loop less
    run_chunks(_distance_rows, index.shape[0], index, coef, h0, float(step), float(h_mid),
               float(h_half), other_height, dist)
    return dist


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _distance_rows(index, coef, h0, step, h_mid, h_half, other_height, dist, r0, r1):
    for r in range(r0, r1):
        _distance_row(index, coef, h0, step, h_mid, h_half, other_height, dist, r)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _distance_row(index, coef, h0, step, h_mid, h_half, other_height, dist, r):
    w = index.shape[1]
    ho, wo = other_height.shape
    for c in range(w):
        i = index[r, c]
        if np.isnan(i):
            continue
        hk = h0[r, c] + np.floor(i + 0.5) * step
        y, x = _position(coef, r, c, (hk - h_mid) / h_half)
        if not (y > -0.5 and x > -0.5 and y < ho - 0.5 and x < wo - 0.5):
            continue
        e = other_height[int(y + 0.5), int(x + 0.5)]
        if not np.isnan(e):
            dist[r, c] = abs(e - (h0[r, c] + i * step)) / step
