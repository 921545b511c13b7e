"""The preprocessing (paper 3.1) by strips of output rows: memory set by a strip, not the area.

:mod:`saropt.preprocess.resample` resamples, filters and measures whole images. Here the same
arithmetic runs on strips of whole output rows, and every output pixel comes out bit for bit
as the whole-image path computes it:

* resampling (:func:`resample_rows`): the bilinear samples of output rows ``k0:k1`` read old
  rows between the smallest and largest mapped row (+ :data:`BILINEAR_HALO_PX`); the Gaussian
  anti-aliasing before them needs its reach (:data:`GAUSS_REACH_SIGMA` sigmas) more. Both
  OpenCV kernels compute a pixel from its neighbourhood only, so a window of whole rows
  that holds the neighbourhood gives the same float32 values (measured; the window edges are
  the image edges where the image ends, so the borders are the same too);
* the non-local means (:func:`filter_sar_strips`) reads up to
  :func:`~saropt.preprocess.resample.nlmeans_reach_px` rows away and works in integers: a strip
  with that halo is exact. Its 8-bit range comes from the 0.1 / 99.9 % percentiles of the
  whole image's log amplitude, found in a first pass with
  :class:`~saropt.streaming.stats.TailPercentiles`; the speckle coefficients of variation
  before and after come from :class:`~saropt.preprocess.strip_stats.SpeckleCV`.

The SAR is therefore resampled twice (pass 1: statistics; pass 2: filter and write), which
costs one more resampling instead of holding the image. Reading and writing go through
callables (``read_rows(r0, r1)``, ``write_rows(r0, rows)``; :mod:`saropt.io.raster_strips`
in the workflow), so these functions touch no file.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from saropt.streaming import sizes
from saropt.preprocess import resample as P
from saropt.preprocess.strip_stats import SpeckleCV
from saropt.streaming import windows
from saropt.streaming.stats import TailPercentiles

log = logging.getLogger(__name__)

STRIP_BUDGET_PX = sizes.PREPROCESS_STRIP_BUDGET_PX  # saropt.streaming.sizes
STRIP_MIN_ROWS = sizes.PREPROCESS_STRIP_MIN_ROWS  # saropt.streaming.sizes
#: old rows read beyond the bilinear footprint (row and row + 1 of the mapped position) [px]
BILINEAR_HALO_PX = 2
#: reach of OpenCV's Gaussian for float images: ksize = round(8 sigma + 1) | 1 [sigma]
GAUSS_REACH_SIGMA = 4.0


def strip_rows(cols: int, *, budget_px: int | None = None, min_rows: int | None = None) -> int:
    """Rows per strip [px]: about ``budget_px`` (default :data:`STRIP_BUDGET_PX`) pixels of
    ``cols`` columns, at least ``min_rows`` (default :data:`STRIP_MIN_ROWS`)."""
    budget = STRIP_BUDGET_PX if budget_px is None else int(budget_px)
    least = STRIP_MIN_ROWS if min_rows is None else int(min_rows)
    return max(least, budget // max(int(cols), 1))


def strips(n_rows: int, rows_per_strip: int) -> list[tuple[int, int]]:
    """Half-open row ranges ``(k0, k1)`` covering ``0 .. n_rows`` in order
    (:func:`saropt.streaming.windows.strips`)."""
    return windows.strips(n_rows, rows_per_strip)


def source_rows(grid: P.ResampleGrid, k0: int, k1: int, old_rows: int) -> tuple[int, int]:
    """Old rows ``(lo, hi)`` (half-open, inside the old image, at least one) that the bilinear
    samples of new rows ``k0:k1`` can read."""
    rr = grid.to_old(np.array([k0, k1 - 1], np.float64), np.zeros(2))[0].astype(np.float32)
    lo = math.floor(float(rr.min())) - BILINEAR_HALO_PX
    hi = math.floor(float(rr.max())) + 1 + BILINEAR_HALO_PX
    lo, hi = max(lo, 0), min(hi, int(old_rows))
    if hi <= lo:  # the rows map outside the image: any one row gives the fill value there
        lo, hi = (0, 1) if lo <= 0 else (int(old_rows) - 1, int(old_rows))
    return lo, hi


def resample_rows(read_rows, old_shape, grid: P.ResampleGrid, k0: int, k1: int, *,
                  fill: float = 0.0, prepare=None) -> np.ndarray:
    """Rows ``k0:k1`` of :func:`saropt.preprocess.resample.resample` (float32, (k1 - k0, cols)).

    Parameters
    ----------
    read_rows : callable ``(r0, r1) -> ndarray (r1 - r0, old_cols)``, rows of the old image.
    old_shape : (rows, cols) of the old image [px].
    grid : the resampling grid (new -> old pixel).
    k0, k1 : new rows, half-open.
    fill : value outside the old image.
    prepare : optional callable applied to the rows read (e.g. SAR intensity) before the
        float32 conversion; it must work pixel by pixel.
    """
    old_rows = int(old_shape[0])
    sigmas = P.antialias_sigmas(grid)
    lo, hi = source_rows(grid, k0, k1, old_rows)
    reach = math.ceil(GAUSS_REACH_SIGMA * max(sigmas[0], 1e-3)) + 1
    w0, w1 = max(lo - reach, 0), min(hi + reach, old_rows)
    window = read_rows(w0, w1)
    if prepare is not None:
        window = prepare(window)
    img = P.antialias(window, sigmas)[lo - w0:hi - w0]
    del window
    return P.sample_rows(np.ascontiguousarray(img), grid, k0, k1, lo, fill=fill)


def sar_intensity(rows: np.ndarray) -> np.ndarray:
    """|s|^2 of SAR pixels (complex or amplitude), float64 [DN^2].

    (The whole-image script before the strips took ``abs(s.astype(float64))``, which drops
    the imaginary part of a complex image; amplitude images are unchanged.)
    """
    a = np.abs(rows.astype(np.complex128)) if rows.dtype.kind == "c" else rows.astype(np.float64)
    return a * a


def sar_amplitude_rows(read_rows, old_shape, grid: P.ResampleGrid, k0: int, k1: int) -> np.ndarray:
    """Rows ``k0:k1`` of the SAR amplitude resampled in intensity (float32) [DN]."""
    return resample_rows(read_rows, old_shape, grid, k0, k1, prepare=sar_intensity) ** 0.5


def resample_strips(read_rows, old_shape, grid: P.ResampleGrid, write_rows, *, dtype,
                    rows_per_strip: int) -> None:
    """Resample a whole image strip by strip into ``write_rows(k0, rows)``; integer ``dtype``
    rounds (as the whole-image path writes the optical image)."""
    integer = np.dtype(dtype).kind in "ui"
    for k0, k1 in strips(grid.shape[0], rows_per_strip):
        rows = resample_rows(read_rows, old_shape, grid, k0, k1)
        write_rows(k0, rows.round() if integer else rows)


def filter_sar_strips(amplitude_rows, shape, write_rows, *, speckle_filter: str, h: float,
                      patch_px: int, search_px: int, rows_per_strip: int) -> tuple[float, float]:
    """Speckle-filter the resampled SAR amplitude strip by strip and write it.

    Parameters
    ----------
    amplitude_rows : callable ``(k0, k1) -> float32 (k1 - k0, cols)``, rows of the resampled
        amplitude (computed again for each pass and halo; it must be deterministic).
    shape : (rows, cols) of the resampled image [px].
    write_rows : callable ``(k0, rows)`` receiving the output rows in order.
    speckle_filter : ``"nlmeans"`` or ``"none"``.
    h, patch_px, search_px : :func:`saropt.preprocess.resample.nlmeans_log_amplitude`'s.
    rows_per_strip : strip height [px].

    Returns
    -------
    (cv_before, cv_after) : :func:`saropt.preprocess.resample.speckle_cv` of the amplitude
        before and after the filter [-].
    """
    rows, cols = int(shape[0]), int(shape[1])
    nlm = speckle_filter == "nlmeans"
    cv_before = SpeckleCV((rows, cols))
    tails = TailPercentiles(rows * cols, P.NLM_RANGE_PERCENT)
    min_pos, non_pos = np.inf, 0
    for k0, k1 in strips(rows, rows_per_strip):
        a = amplitude_rows(k0, k1)
        cv_before.push(a)
        if not nlm:
            write_rows(k0, a)
            continue
        a64 = np.asarray(a, np.float64)
        pos = a64 > 0
        non_pos += int(pos.size - np.count_nonzero(pos))
        if pos.any():
            min_pos = min(min_pos, float(a64[pos].min()))
            tails.push(np.log(a64[pos]))
    cv0 = cv_before.result()
    if not nlm:
        return cv0, cv0
    if non_pos == rows * cols:  # nothing positive: the whole-image filter returns the input
        for k0, k1 in strips(rows, rows_per_strip):
            write_rows(k0, amplitude_rows(k0, k1))
        return cv0, cv0
    tails.push_repeated(float(P.log_amplitude(np.array([min_pos]), min_pos)[0]), non_pos)
    lo, hi = tails.result()
    span = max(hi - lo, 1e-6)
    reach = P.nlmeans_reach_px(patch_px, search_px)
    cv_after = SpeckleCV((rows, cols))
    for k0, k1 in strips(rows, rows_per_strip):
        e0, e1 = max(k0 - reach, 0), min(k1 + reach, rows)
        la = P.log_amplitude(amplitude_rows(e0, e1), min_pos)
        out = P.nlmeans_on_log(la, lo, span, h=h, patch_px=patch_px, search_px=search_px)
        del la
        out = np.ascontiguousarray(out[k0 - e0:k1 - e0])
        write_rows(k0, out)
        cv_after.push(out)
    log.debug("speckle filter by %d-row strips: log-amplitude range %.4f .. %.4f", rows_per_strip,
              lo, hi)
    return cv0, cv_after.result()
