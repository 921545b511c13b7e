"""Figures of a matched height map against a truth surface (the matching tables).

The figures (valid share, median |height error|, shares within 1 / 2 / 5 m) do not depend on
the order of the pixels, so a height map can be summarised whole
(:func:`height_map_summary`) or band by band (:class:`HeightErrorAccumulator`: the errors go
to a file and the median comes from exact order statistics), with the same result to the
last bit (tests/tiling/test_chunked_merges.py).
"""

from __future__ import annotations

import inspect
import itertools
import math

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.sensors.base import SensorModel

SUMMARY_CHUNK_PX = sizes.SUMMARY_CHUNK_PX  # saropt.streaming.sizes
#: tolerances of the "within" shares [m]
WITHIN_M = (1, 2, 5)


def height_errors(model: SensorModel, height: np.ndarray, valid: np.ndarray, truth_height_at,
                  *, row0: int = 0, chunk_px: int = SUMMARY_CHUNK_PX):
    """|matched - true height| [m] of the valid pixels with a truth, one array per block.

    height, valid : (rows, cols) of a band of the SAR image whose first row is ``row0``;
    ``valid`` already excludes non-finite heights. Each valid pixel is localized at its
    matched height with ``model`` and compared with ``truth_height_at(lon, lat)`` (NaN
    outside: dropped). Square blocks of about ``chunk_px`` pixels are done one at a time
    (a compact footprint, so the truth may read its surface by windows).
    """
    if not chunk_px >= 1:
        raise InputError(f"chunk_px must be >= 1, got {chunk_px}", field="chunk_px")
    kw = {"check_validity": False} if "check_validity" in \
        inspect.signature(model.localize).parameters else {}
    side = max(1, math.isqrt(int(chunk_px)))
    for r0, c0 in itertools.product(range(0, valid.shape[0], side), range(0, valid.shape[1], side)):
        rr, cc = np.nonzero(valid[r0:r0 + side, c0:c0 + side])
        if not rr.size:
            continue
        rr += r0
        cc += c0
        h = height[rr, cc].astype(np.float64)
        lon, lat = model.localize((rr + row0).astype(float), cc.astype(float), h, **kw)
        e = np.abs(h - np.asarray(truth_height_at(lon, lat), float))
        yield e[np.isfinite(e)]


def height_map_summary(model: SensorModel, height: np.ndarray, valid: np.ndarray,
                       truth_height_at=None, *, chunk_px: int = SUMMARY_CHUNK_PX) -> dict:
    """Figures of a height map: share of valid pixels and, with a truth surface, the error
    of every valid pixel against it.

    truth_height_at : optional function (lon, lat) -> true surface height [m, same datum],
        NaN outside; each valid pixel is localized at its matched height with ``model``.
    chunk_px : pixels per block of :func:`height_errors`; only the errors (float64, one
        per valid pixel) are kept, and the figures do not depend on ``chunk_px``.
    Returns a JSON-ready dict: valid_fraction, valid_pixels, and with truth
    median_abs_height_error_m, within_1m / within_2m / within_5m (shares of the valid
    pixels with truth) and truth_pixels.
    """
    valid = np.asarray(valid, bool) & np.isfinite(height)
    n_valid = int(np.count_nonzero(valid))
    out = {"valid_fraction": float(valid.mean()), "valid_pixels": n_valid}
    if truth_height_at is None or not n_valid:
        return out
    parts = list(height_errors(model, height, valid, truth_height_at, chunk_px=chunk_px))
    err = np.concatenate(parts) if parts else np.zeros(0)
    del parts
    out["truth_pixels"] = int(err.size)
    if err.size:
        within = {tol: float((err <= tol).mean()) for tol in WITHIN_M}
        out["median_abs_height_error_m"] = float(np.median(err, overwrite_input=True))
        for tol in WITHIN_M:
            out[f"within_{tol}m"] = within[tol]
    return out


class HeightErrorAccumulator:
    """:func:`height_map_summary` of a height map given band by band, in bounded memory.

    ``add(height_band, valid_band, row0)`` for consecutive or any bands; the errors go to
    ``errors`` (an append-only float64 file, :class:`saropt.io.point_bins.RawColumn`), and
    :meth:`summary` gives the same dict as :func:`height_map_summary` of the whole map: the
    median from the two exact middle order statistics (as numpy's median averages them),
    the shares from counts.
    """

    def __init__(self, model: SensorModel, truth_height_at, errors, *,
                 chunk_px: int = SUMMARY_CHUNK_PX):
        self.model, self.truth, self.errors = model, truth_height_at, errors
        self.chunk_px = chunk_px
        self.n_pixels = 0
        self.n_valid = 0
        self.n_within = dict.fromkeys(WITHIN_M, 0)

    def add(self, height: np.ndarray, valid: np.ndarray, row0: int) -> None:
        valid = np.asarray(valid, bool) & np.isfinite(height)
        self.n_pixels += valid.size
        self.n_valid += int(np.count_nonzero(valid))
        if self.truth is None:
            return
        for e in height_errors(self.model, height, valid, self.truth, row0=row0,
                               chunk_px=self.chunk_px):
            for tol in WITHIN_M:
                self.n_within[tol] += int(np.count_nonzero(e <= tol))
            self.errors.append(e)

    def summary(self) -> dict:
        from saropt.streaming.stats import order_statistics

        n = self.n_pixels
        out = {"valid_fraction": float(np.float64(self.n_valid) / n) if n else float("nan"),
               "valid_pixels": self.n_valid}
        if self.truth is None or not self.n_valid:
            return out
        m = self.errors.size
        out["truth_pixels"] = int(m)
        if m:
            ranks = (m // 2,) if m % 2 else (m // 2 - 1, m // 2)
            st = order_statistics(self.errors, ranks)
            out["median_abs_height_error_m"] = float(np.mean([st[r] for r in ranks]))
            for tol in WITHIN_M:
                out[f"within_{tol}m"] = float(np.float64(self.n_within[tol]) / m)
        return out
