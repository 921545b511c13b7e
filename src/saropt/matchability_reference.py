"""Plain numpy versions of :mod:`saropt.matchability`'s kernels: the tests' oracles."""

from __future__ import annotations

import numpy as np

from saropt.matchability import (
    CENSUS_WINDOW,
    MI_BIN_WIDTH,
    MI_BINS,
    PROTOCOL,
    MatchabilityParams,
    check_corners,
)

POPCOUNT8 = np.array([bin(v).count("1") for v in range(256)], np.int64)


def census_reference(img8: np.ndarray) -> np.ndarray:
    """Plain numpy 7 x 7 census (edge-replicated, ``neighbour < centre``), (H, W) uint64."""
    hr, hc = CENSUS_WINDOW[0] // 2, CENSUS_WINDOW[1] // 2
    h, w = img8.shape
    pad = np.pad(img8, ((hr, hr), (hc, hc)), mode="edge")
    code = np.zeros((h, w), np.uint64)
    for i in range(-hr, hr + 1):
        for j in range(-hc, hc + 1):
            if i or j:
                bit = pad[hr + i:hr + i + h, hc + j:hc + j + w] < img8
                code = (code << np.uint64(1)) | bit.astype(np.uint64)
    return code


def window_costs_reference(sar8, opt8, mask, corner, params: MatchabilityParams = PROTOCOL):
    """Plain numpy census and MI of one window at every offset (the kernel's test oracle).

    Same inputs as :func:`cost_volumes` for one ``corner`` (row, col); returns two (S, S)
    float64 arrays: mean Hamming distance [bits] and MI [bits] by its definition
    sum p_ab log2(p_ab / (p_a p_b)).
    """
    win, s = int(params.window_px), int(params.search_px)
    r0, c0 = (int(v) for v in corner)
    check_corners(np.array([[r0, c0]]), sar8.shape, win, s)
    sc, oc = census_reference(sar8), census_reference(opt8)
    m = mask[r0:r0 + win, c0:c0 + win]
    a_code = sc[r0:r0 + win, c0:c0 + win][m]
    a_bin = (sar8[r0:r0 + win, c0:c0 + win][m] // MI_BIN_WIDTH).astype(np.int64)
    side = 2 * s + 1
    census, mi = np.empty((side, side)), np.empty((side, side))
    for a, dr in enumerate(range(-s, s + 1)):
        for b, dc in enumerate(range(-s, s + 1)):
            sl = (slice(r0 + dr, r0 + dr + win), slice(c0 + dc, c0 + dc + win))
            x = a_code ^ oc[sl][m]
            census[a, b] = POPCOUNT8[x.view(np.uint8)].sum() / a_code.size
            b_bin = (opt8[sl][m] // MI_BIN_WIDTH).astype(np.int64)
            p = np.bincount(a_bin * MI_BINS + b_bin, minlength=MI_BINS * MI_BINS).reshape(
                MI_BINS, MI_BINS) / a_bin.size
            pab = p.sum(1, keepdims=True) * p.sum(0, keepdims=True)
            nz = p > 0
            mi[a, b] = np.sum(p[nz] * np.log2(p[nz] / pab[nz]))
    return census, mi


def structural_costs_reference(dsar, dopt, mask, corner, params: MatchabilityParams = PROTOCOL):
    """Plain numpy structural cost of one window at every offset (the kernel's oracle):
    (S, S) float64 mean of (1 - r) / 2 over the window's masked pixels."""
    win, s = int(params.window_px), int(params.search_px)
    r0, c0 = (int(v) for v in corner)
    check_corners(np.array([[r0, c0]]), dsar.shape[:2], win, s)
    m = mask[r0:r0 + win, c0:c0 + win]
    a = dsar[r0:r0 + win, c0:c0 + win][m].astype(np.float64)
    side = 2 * s + 1
    out = np.empty((side, side))
    for i, dr in enumerate(range(-s, s + 1)):
        for j, dc in enumerate(range(-s, s + 1)):
            b = dopt[r0 + dr:r0 + dr + win, c0 + dc:c0 + dc + win][m].astype(np.float64)
            out[i, j] = np.mean(0.5 * (1.0 - np.sum(a * b, axis=1)))
    return out


# ------------------------------------------------------------------------- results
