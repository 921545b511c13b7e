"""Census transform and Hamming-distance costs (Zabih & Woodfill 1994).

The census of a pixel is a bit string, one bit per neighbour of a ``rows x cols`` window
(centre excluded, row-major order), set where the neighbour is darker than the centre:
``bit = I(q) < I(p)``. Neighbours outside the image take the value of the nearest border
pixel (replicate). The matching cost of two pixels is the Hamming distance of their census
strings, at most ``rows * cols - 1`` (62 for the largest window, 9 wide x 7 high).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from saropt.errors import InputError

#: largest census window (rows, cols): 7 rows x 9 cols = 62 neighbour bits in a uint64
MAX_CENSUS_WINDOW = (7, 9)


@intrinsic
def popcount64(typingctx, x):
    """Number of set bits of a uint64 (LLVM ctpop; one instruction where the CPU has it)."""
    sig = types.uint64(types.uint64)

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return sig, codegen


def check_census_window(window) -> tuple[int, int]:
    """Validate a census window (rows, cols): odd, positive, at most 7 x 9 or 9 x 7."""
    try:
        rows, cols = (int(v) for v in window)
    except (TypeError, ValueError):
        raise InputError(f"census window must be (rows, cols), got {window!r}",
                         field="census_window") from None
    if rows < 1 or cols < 1 or rows % 2 == 0 or cols % 2 == 0 or rows * cols - 1 > 63 \
            or max(rows, cols) > 9:
        raise InputError(f"census window must be odd sizes with at most 63 cells and sides "
                         f"<= 9 (e.g. 7 x 9), got {rows} x {cols}", field="census_window")
    if rows * cols == 1:
        raise InputError("census window 1 x 1 has no neighbours", field="census_window")
    return rows, cols


@njit(parallel=True, cache=True)
def _census_kernel(img, rows, cols):
    h, w = img.shape
    out = np.zeros((h, w), np.uint64)
    hr = rows // 2
    hc = cols // 2
    for r in prange(h):
        inner_r = r - hr >= 0 and r + hr < h
        for c in range(w):
            centre = img[r, c]
            code = np.uint64(0)
            if inner_r and c - hc >= 0 and c + hc < w:     # no border: no clamping
                for i in range(-hr, hr + 1):
                    for j in range(-hc, hc + 1):
                        if i == 0 and j == 0:
                            continue
                        code = (code << np.uint64(1)) | np.uint64(img[r + i, c + j] < centre)
            else:
                for i in range(-hr, hr + 1):
                    rr = min(max(r + i, 0), h - 1)
                    for j in range(-hc, hc + 1):
                        if i == 0 and j == 0:
                            continue
                        cc = min(max(c + j, 0), w - 1)
                        code = (code << np.uint64(1)) | np.uint64(img[rr, cc] < centre)
            out[r, c] = code
    return out


def census_transform(image: np.ndarray, window=(5, 5)) -> np.ndarray:
    """Census transform of an image.

    Parameters
    ----------
    image : (H, W) array, any real dtype (8-bit, 16-bit, float); NaN compares as false.
    window : (rows, cols) of the census window, odd, at most 7 x 9.

    Returns
    -------
    (H, W) uint64 census codes, first neighbour (top-left) in the most significant used bit.
    """
    rows, cols = check_census_window(window)
    img = np.ascontiguousarray(image, dtype=np.float32)
    return _census_kernel(img, rows, cols)


def hamming_lut(nbits: int, scale: int) -> np.ndarray:
    """Hamming distance 0..nbits to normalised uint16 cost round(h / nbits * scale)."""
    return np.round(np.arange(nbits + 1) * (scale / nbits)).astype(np.uint16)


@njit(parallel=True, cache=True)
def census_cost_rectified(cl, cr, valid_l, valid_r, min_disp, ndisp, lut, invalid, out):
    """Fill ``out[r, c, k]`` with the Hamming cost of left (r, c) and right (r, c - d).

    Parameters
    ----------
    cl, cr : (H, W) uint64 census codes of left and right image.
    valid_l, valid_r : (H, W) bool, False on nodata.
    min_disp, ndisp : disparity of hypothesis k is ``min_disp + k``, k < ndisp.
    lut : (nbits + 1,) uint16 Hamming distance -> cost.
    invalid : uint16 cost where the right sample is outside the image or nodata.
    out : (H, W, ndisp) uint16 cost volume, written in place.
    Left pixels that are nodata get cost 0 on every hypothesis (they carry no information
    and must not bias their neighbours' paths); their result is masked afterwards.
    """
    h, w = cl.shape
    for r in prange(h):
        for c in range(w):
            # hypotheses whose right column c - min_disp - k lies inside [0, w)
            k0 = max(0, c - min_disp - (w - 1))
            k1 = min(ndisp, c - min_disp + 1)
            o = out[r, c]
            for k in range(0, min(k0, ndisp)):
                o[k] = invalid
            for k in range(max(k1, 0), ndisp):
                o[k] = invalid
            a = cl[r, c]
            base = c - min_disp
            for k in range(k0, k1):
                o[k] = lut[popcount64(a ^ cr[r, base - k])]
        for cc in range(w):
            if not valid_r[r, cc]:
                for k in range(ndisp):
                    c = cc + min_disp + k
                    if c >= 0 and c < w:
                        out[r, c, k] = invalid
        for c in range(w):
            if not valid_l[r, c]:
                for k in range(ndisp):
                    out[r, c, k] = 0


@njit(parallel=True, cache=True)
def census_cost_slice(cref, cwarp, valid_ref, valid_warp, k, lut, invalid, out):
    """Fill hypothesis slice ``out[:, :, k]`` from the reference census and the census of
    the other image warped into reference geometry at hypothesis k (generic geometry).

    cref, cwarp : (H, W) uint64; valid_ref, valid_warp : (H, W) bool.
    """
    h, w = cref.shape
    for r in prange(h):
        for c in range(w):
            if not valid_ref[r, c]:
                out[r, c, k] = 0
            elif valid_warp[r, c]:
                out[r, c, k] = lut[popcount64(cref[r, c] ^ cwarp[r, c])]
            else:
                out[r, c, k] = invalid
