"""Slow, plain-numpy reference versions of the matching kernels, for tests on tiny arrays.

Each follows the formula of its fast counterpart literally (loops over pixels, vectors over
hypotheses) so that the numba kernels can be checked against them.
"""

from __future__ import annotations

import numpy as np


def census_transform_ref(image: np.ndarray, window=(5, 5)) -> np.ndarray:
    """Census codes (H, W) uint64, same bit order and replicate border as the kernel."""
    rows, cols = window
    img = np.asarray(image, np.float32)
    h, w = img.shape
    pad = np.pad(img, ((rows // 2, rows // 2), (cols // 2, cols // 2)), mode="edge")
    out = np.zeros((h, w), np.uint64)
    for i in range(rows):
        for j in range(cols):
            if i == rows // 2 and j == cols // 2:
                continue
            bit = (pad[i:i + h, j:j + w] < img).astype(np.uint64)
            out = (out << np.uint64(1)) | bit
    return out


def hamming_ref(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Bit count of a ^ b, elementwise, for uint64 arrays."""
    x = np.bitwise_xor(a, b)
    return np.array([bin(int(v)).count("1") for v in x.ravel()], np.int64).reshape(x.shape)


def census_cost_ref(cl: np.ndarray, cr: np.ndarray, min_disp: int, ndisp: int,
                    invalid: int) -> np.ndarray:
    """(H, W, D) Hamming distances of left (r, c) and right (r, c - min_disp - k);
    ``invalid`` where the right column is outside the image."""
    h, w = cl.shape
    out = np.full((h, w, ndisp), invalid, np.int64)
    for k in range(ndisp):
        d = min_disp + k
        for c in range(w):
            if 0 <= c - d < w:
                out[:, c, k] = hamming_ref(cl[:, c], cr[:, c - d])
    return out


def aggregate_path_ref(cost: np.ndarray, direction, p1: float, p2: float,
                       p2_of=None) -> np.ndarray:
    """L_r of one path direction (dy, dx) (Hirschmueller 2008, Eq. 13), float64 (H, W, D).

    p2_of : optional function (r, c, rp, cp) -> P2 used for the step (rp, cp) -> (r, c).
    """
    dy, dx = direction
    cost = np.asarray(cost, np.float64)
    h, w, nd = cost.shape
    out = np.zeros_like(cost)
    rows = range(h) if dy >= 0 else range(h - 1, -1, -1)
    cols = range(w) if dx >= 0 else range(w - 1, -1, -1)
    for r in rows:
        for c in cols:
            rp, cp = r - dy, c - dx
            if not (0 <= rp < h and 0 <= cp < w):
                out[r, c] = cost[r, c]
                continue
            prev = out[rp, cp]
            pen = p2 if p2_of is None else p2_of(r, c, rp, cp)
            lo = np.concatenate(([np.inf], prev[:-1])) + p1
            hi = np.concatenate((prev[1:], [np.inf])) + p1
            best = np.minimum.reduce([prev, lo, hi, np.full(nd, prev.min() + pen)])
            out[r, c] = cost[r, c] + best - prev.min()
    return out


def aggregate_ref(cost, p1, p2, directions, p2_of=None) -> np.ndarray:
    """S = sum over directions of L_r (Eq. 14), float64."""
    return sum(aggregate_path_ref(cost, d, p1, p2, p2_of) for d in directions)  # type: ignore[return-value]  # arrays: 0 + array is one


def wta_ref(total: np.ndarray) -> np.ndarray:
    """Index of the lowest summed cost per pixel (first on ties)."""
    return np.argmin(total, axis=2)


def subpixel_ref(total: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Parabola vertex through (k-1, k, k+1), offset clipped to +-0.5, 0 at range ends."""
    h, w, nd = total.shape
    out = idx.astype(np.float64).copy()
    for r in range(h):
        for c in range(w):
            k = idx[r, c]
            if 0 < k < nd - 1:
                a, b, d = (float(v) for v in total[r, c, k - 1:k + 2])
                den = a - 2 * b + d
                if den > 0:
                    out[r, c] += np.clip((a - d) / (2 * den), -0.5, 0.5)
    return out


def right_wta_ref(total: np.ndarray, min_disp: int) -> np.ndarray:
    """D_r(r, x) = min_disp + argmin_k S(r, x + min_disp + k, k), NaN if none inside."""
    h, w, nd = total.shape
    out = np.full((h, w), np.nan)
    for r in range(h):
        for x in range(w):
            best = None
            for k in range(nd):
                c = x + min_disp + k
                if 0 <= c < w and (best is None or total[r, c, k] < best[0]):
                    best = (total[r, c, k], k)
            if best is not None:
                out[r, x] = min_disp + best[1]
    return out


def lr_check_ref(disp_left, disp_right, threshold) -> np.ndarray:
    """|D_l(x) - D_r(round(x - D_l(x)))| <= threshold."""
    h, w = disp_left.shape
    ok = np.zeros((h, w), bool)
    for r in range(h):
        for c in range(w):
            d = disp_left[r, c]
            if np.isnan(d):
                continue
            x = int(np.floor(c - d + 0.5))
            if 0 <= x < w and not np.isnan(disp_right[r, x]):
                ok[r, c] = abs(d - disp_right[r, x]) <= threshold
    return ok


def mi_cost_table_ref(hist: np.ndarray) -> np.ndarray:
    """-log(P(i,k) / (P_1(i) P_2(k))) without Parzen smoothing (sigma = 0)."""
    p = hist / hist.sum()
    p1 = p.sum(axis=1, keepdims=True)
    p2 = p.sum(axis=0, keepdims=True)
    with np.errstate(divide="ignore"):
        return -(np.log(p) - np.log(p1) - np.log(p2))
