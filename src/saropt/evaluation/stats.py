"""Tables 5 and 6 figures from values read in chunks, equal bit for bit to numpy's whole-array
``mean``, ``std``, ``sqrt(mean(v * v))`` and ``quantile``.

The evaluation's per-point results stay on disk; its figures are computed here from a
:class:`ChunkedValues` source (``size`` values, ``read(start, stop)``) holding at most one
chunk in memory:

* sums: numpy adds a contiguous float64 array pairwise (``pairwise_sum`` in
  ``numpy/_core/src/umath/loops_utils.h.src``: blocks of up to PAIRWISE_BLOCK values, a
  longer range split at n / 2 rounded down to a multiple of 8). :func:`pairwise_sum` walks
  the same tree and hands each subtree that fits in a chunk to ``np.add.reduce``, so its
  sum is numpy's, bit for bit (tested against numpy for several lengths and chunk sizes).
  Mean = sum / n; STD the two passes of ``np.var`` (mean, then the sum of squared
  deviations); RMSE = sqrt(sum(v * v) / n).
* quantiles: numpy's default ("linear", Hyndman-Fan 7) interpolates between the order
  statistics at floor((n - 1) q) and the next one. :func:`order_statistics` finds them
  exactly by a radix selection on the float64 bit patterns (non-negative floats order like
  their bits as unsigned integers): four passes over the values, 16 bits each, with one
  65536-bin histogram per sought rank. Then numpy's interpolation (``_lerp``).

So every figure is exact: the same float64 as the whole-array numpy call.
"""

from __future__ import annotations

import numpy as np

from saropt.errors import InputError
from saropt.streaming.readers import ArrayValues as ArrayValues  # re-exported (tests)
from saropt.streaming.readers import ChunkedValues

#: numpy's pairwise summation block (PW_BLOCKSIZE): ranges this short are summed unrolled
PAIRWISE_BLOCK = 128
#: values read and reduced at once [-] (8 MB of float64)
CHUNK_VALUES = 1 << 20
#: bits per radix-selection pass, and passes to fix all 64 bits of a float64
RADIX_BITS = 16
RADIX_PASSES = 64 // RADIX_BITS
#: quantiles of |d| in Table 6 [-] (saropt.evaluation.api.QUANTILES)
QUANTILES = (0.25, 0.50, 0.75)


def pairwise_sum(src: ChunkedValues, transform=None, chunk: int = CHUNK_VALUES) -> float:
    """``np.add.reduce(transform(all values))``, bit for bit, reading ``chunk`` values at most.

    ``transform`` (elementwise, e.g. ``lambda v: v * v``) is applied to each chunk read.
    """
    if src.size == 0:
        return 0.0
    limit = max(int(chunk), PAIRWISE_BLOCK)

    def node(start: int, n: int) -> np.float64:
        if n <= limit:
            v = src.read(start, start + n)
            return np.add.reduce(v if transform is None else transform(v))
        half = n // 2
        half -= half % 8
        return node(start, half) + node(start + half, n - half)

    return node(0, src.size)


def mean(src: ChunkedValues, chunk: int = CHUNK_VALUES) -> float:
    """``values.mean()``, bit for bit."""
    return _mean_f8(src, chunk)


def _mean_f8(src: ChunkedValues, chunk: int) -> np.float64:
    return np.float64(pairwise_sum(src, chunk=chunk)) / src.size


def std(src: ChunkedValues, chunk: int = CHUNK_VALUES) -> float:
    """``values.std()`` (ddof 0), bit for bit: numpy's two passes (``_var``)."""
    m = np.array([_mean_f8(src, chunk)])

    def squared_deviation(v: np.ndarray) -> np.ndarray:
        x = v - m
        return np.multiply(x, x, out=x)

    return np.sqrt(np.float64(pairwise_sum(src, squared_deviation, chunk)) / src.size)


def rmse(src: ChunkedValues, chunk: int = CHUNK_VALUES) -> float:
    """``np.sqrt(np.mean(values * values))``, bit for bit."""
    return np.sqrt(np.float64(pairwise_sum(src, lambda v: v * v, chunk)) / src.size)


def order_statistics(src: ChunkedValues, ranks, chunk: int = CHUNK_VALUES) -> dict[int, float]:
    """{rank: the rank-th smallest value (0-based)} of non-negative float64 values, exactly.

    Radix selection on the bit patterns: each pass histograms the next RADIX_BITS bits of
    the values that share the rank's prefix so far, and keeps the bin the rank falls in.
    """
    n = src.size
    todo = sorted({int(r) for r in ranks})
    if todo and not 0 <= todo[0] <= todo[-1] < n:
        raise InputError(f"ranks must lie in [0, {n}), got {todo}", field="ranks")
    prefix = {r: 0 for r in todo}   # bits fixed so far (as the high bits of the value)
    below = {r: 0 for r in todo}    # values whose prefix is smaller than the rank's
    for p in range(RADIX_PASSES):
        shift = 64 - RADIX_BITS * (p + 1)
        groups = sorted(set(prefix.values()))
        hist = {g: np.zeros(1 << RADIX_BITS, np.int64) for g in groups}
        for s in range(0, n, chunk):
            u = _bits(src.read(s, min(s + chunk, n)))
            high = u >> np.uint64(shift + RADIX_BITS) if p else None
            digit = ((u >> np.uint64(shift)) & np.uint64((1 << RADIX_BITS) - 1)).astype(np.int64)
            for g in groups:
                d = digit if p == 0 else digit[high == np.uint64(g)]
                hist[g] += np.bincount(d, minlength=1 << RADIX_BITS)
        for r in todo:
            cum = np.cumsum(hist[prefix[r]])
            d = int(np.searchsorted(cum, r - below[r], side="right"))
            below[r] += int(cum[d - 1]) if d else 0
            prefix[r] = (prefix[r] << RADIX_BITS) | d
    return {r: float(np.array(prefix[r], np.uint64).view(np.float64)) for r in todo}


def _bits(v: np.ndarray) -> np.ndarray:
    v = np.ascontiguousarray(v, dtype=np.float64)
    if np.any(v < 0) or not np.all(np.isfinite(v)):
        raise InputError("order statistics need finite non-negative values", field="values")
    return (v + 0.0).view(np.uint64)  # + 0.0: -0.0 -> +0.0, which orders first


def quantiles(src: ChunkedValues, qs=QUANTILES, chunk: int = CHUNK_VALUES) -> list[float]:
    """``np.quantile(values, qs)`` (method "linear"), bit for bit, of non-negative values."""
    n = src.size
    if n == 0:
        raise InputError("no value: nothing to summarise", field="values")
    q = np.asarray(qs, dtype=np.float64)
    virtual = (n - 1) * q
    prev = np.floor(virtual).astype(np.intp)
    nxt = np.minimum(prev + 1, n - 1)
    stats = order_statistics(src, np.concatenate([prev, nxt]), chunk)
    a = np.array([stats[int(i)] for i in prev])
    b = np.array([stats[int(i)] for i in nxt])
    gamma = np.asanyarray(virtual - prev, dtype=virtual.dtype)
    return [float(x) for x in _lerp(a, b, gamma)]


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """numpy's quantile interpolation (``numpy.lib._function_base_impl._lerp``)."""
    diff_b_a = b - a
    out = np.add(a, diff_b_a * t)
    np.subtract(b, diff_b_a * (1 - t), out=out, where=t >= 0.5)
    return out


def distance_figures(abs_distance: ChunkedValues, chunk: int = CHUNK_VALUES) -> dict:
    """:func:`saropt.evaluation.api.distance_quantiles` of finite |d| values [m], bit for bit."""
    if abs_distance.size == 0:
        raise InputError("no finite distance: nothing to summarise", field="distance")
    q25, q50, q75 = quantiles(abs_distance, QUANTILES, chunk)
    return {"q25": q25, "q50": q50, "q75": q75, "mean": float(mean(abs_distance, chunk)),
            "points": int(abs_distance.size)}


def axis_figures(components: tuple[ChunkedValues, ChunkedValues, ChunkedValues],
                 chunk: int = CHUNK_VALUES) -> dict[str, dict[str, float]]:
    """:func:`saropt.evaluation.api.axis_statistics` of the X, Y, Z components [m], bit for bit."""
    if len(components) != 3 or components[0].size == 0:
        raise InputError("expected non-empty X, Y and Z components", field="components")
    return {axis: {"mean": float(mean(c, chunk)), "std": float(std(c, chunk)),
                   "rmse": float(rmse(c, chunk))} for axis, c in zip("xyz", components)}
