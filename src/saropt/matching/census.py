"""Census transform and Hamming-distance costs (Zabih & Woodfill 1994).

The census of a pixel is a bit string, one bit per neighbour of a ``rows x cols`` window
(centre excluded, row-major order), set where the neighbour is darker than the centre:
``bit = I(q) < I(p)``. Neighbours outside the image take the value of the nearest border
pixel (replicate). The matching cost of two pixels is the Hamming distance of their census
strings, at most ``rows * cols - 1`` (62 for the largest window, 9 wide x 7 high).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from saropt.errors import InputError
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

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


@njit(inline="always")
def _census_clamped(img, r, c, hr, hc):
    h, w = img.shape
    centre = img[r, c]
    code = np.uint64(0)
    for i in range(-hr, hr + 1):
        rr = min(max(r + i, 0), h - 1)
        for j in range(-hc, hc + 1):
            if i == 0 and j == 0:
                continue
            cc = min(max(c + j, 0), w - 1)
            code = (code << np.uint64(1)) | np.uint64(img[rr, cc] < centre)
    return code


@njit(cache=True)
def _shift_in(code, other, centre):
    """code = 2 code + (other < centre), elementwise over 1-D slices (vectorises)."""
    for c in range(code.size):
        code[c] = (code[c] << np.uint64(1)) + (np.uint64(1) if other[c] < centre[c]
                                               else np.uint64(0))


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _census_rows(img, hr, hc, out, r0, r1):
    """Census codes of rows r0..r1 into out ((H, W) uint64 zeros); interior rows are built
    one window cell at a time over the whole row (the column loop innermost, so it
    vectorises), borders with clamped indices. Rows in parallel: :func:`census_transform`."""
    for r in range(r0, r1):
        _census_row(img, out[r], r, hr, hc)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _census_row(img, o, r, hr, hc):
    """Row r of the census codes into o."""
    h, w = img.shape
    if r - hr >= 0 and r + hr < h and w > 2 * hc:
        c0 = hc
        c1 = w - hc
        centre = img[r]
        for i in range(-hr, hr + 1):
            src = img[r + i]
            for j in range(-hc, hc + 1):
                if i == 0 and j == 0:
                    continue
                _shift_in(o[c0:c1], src[c0 + j:c1 + j], centre[c0:c1])
        for c in range(0, c0):
            o[c] = _census_clamped(img, r, c, hr, hc)
        for c in range(c1, w):
            o[c] = _census_clamped(img, r, c, hr, hc)
    else:
        for c in range(w):
            o[c] = _census_clamped(img, r, c, hr, hc)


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
    out = np.zeros(img.shape, np.uint64)
    run_chunks(_census_rows, img.shape[0], img, rows // 2, cols // 2, out)
    return out


def hamming_lut(nbits: int, scale: int) -> np.ndarray:
    """Hamming distance 0..nbits to normalised uint16 cost round(h / nbits * scale)."""
    return np.round(np.arange(nbits + 1) * (scale / nbits)).astype(np.uint16)
