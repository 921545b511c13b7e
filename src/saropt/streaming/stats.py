"""Exact chunked statistics: numpy's whole-array ``sum``, ``mean``, ``std``,
``sqrt(mean(v * v))``, ``quantile`` and ``percentile``, bit for bit, from values read or fed
in chunks, holding at most one chunk (plus, for tail percentiles, the tails).

* sums: numpy adds a contiguous float64 array pairwise (``pairwise_sum`` in
  ``numpy/_core/src/umath/loops_utils.h.src``: blocks of up to PAIRWISE_BLOCK values, a
  longer range split at n / 2 rounded down to a multiple of 8). :func:`pairwise_sum` walks
  the same tree and hands each subtree that fits in a chunk to ``np.add.reduce``, so its
  sum is numpy's, bit for bit (tested against numpy for several lengths and chunk sizes).
  Mean = sum / n; STD the two passes of ``np.var`` (mean, then the sum of squared
  deviations); RMSE = sqrt(sum(v * v) / n).
* quantiles: numpy's default ("linear", Hyndman-Fan 7) interpolates between the order
  statistics at floor((n - 1) q) and the next one (:func:`linear_ranks`, then numpy's
  ``_lerp``). The order statistics are found exactly in one of two ways, both used in
  production:

  - :func:`order_statistics` / :func:`quantiles`: any ranks of a re-readable
    :class:`~saropt.streaming.readers.ChunkedValues` source, by a radix selection on the
    float64 bit patterns (non-negative floats order like their bits as unsigned integers):
    four passes over the values, 16 bits each, with one 65536-bin histogram per sought
    rank (the evaluation's Table 6 quantiles, the height-error median of matching);
  - :class:`TailPercentiles`: percentiles near the ends of values fed once (a stream that
    cannot be re-read cheaply: the resampled SAR of the preprocessing), keeping only the
    smallest and largest values the ranks can reach.

So every figure is exact: the same float64 as the whole-array numpy call.
"""

from __future__ import annotations

import numpy as np

from saropt.errors import InputError
from saropt.streaming.readers import ChunkedValues
from saropt.streaming.sizes import CHUNK_VALUES

__all__ = ["CHUNK_VALUES", "PAIRWISE_BLOCK", "TailPercentiles", "linear_ranks", "mean",
           "order_statistics", "pairwise_sum", "quantiles", "rmse", "std"]

#: numpy's pairwise summation block (PW_BLOCKSIZE): ranges this short are summed unrolled
PAIRWISE_BLOCK = 128
#: bits per radix-selection pass, and passes to fix all 64 bits of a float64
RADIX_BITS = 16
RADIX_PASSES = 64 // RADIX_BITS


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


def quantiles(src: ChunkedValues, qs=(0.25, 0.50, 0.75), chunk: int = CHUNK_VALUES) -> list[float]:
    """``np.quantile(values, qs)`` (method "linear"), bit for bit, of non-negative values."""
    n = src.size
    if n == 0:
        raise InputError("no value: nothing to summarise", field="values")
    prev, nxt, gamma = linear_ranks(n, np.asarray(qs, dtype=np.float64))
    stats = order_statistics(src, np.concatenate([prev, nxt]), chunk)
    a = np.array([stats[int(i)] for i in prev])
    b = np.array([stats[int(i)] for i in nxt])
    return [float(x) for x in _lerp(a, b, gamma)]


def linear_ranks(n: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """numpy's "linear" quantile ranks of ``n`` sorted values at fractions ``q`` (in [0, 1]):
    (the order statistic below, the one above, the weight of the one above), as
    ``numpy.lib._function_base_impl._quantile`` computes them (indexes clipped to the data)."""
    vidx = (n - 1) * np.asarray(q, np.float64)
    prev = np.floor(vidx)
    prev = np.where(vidx >= n - 1, n - 1, np.where(vidx < 0, 0, prev)).astype(np.intp)
    nxt = np.minimum(prev + np.where(vidx >= n - 1, 0, 1), n - 1)
    gamma = np.asarray(vidx - np.floor(vidx), np.float64)
    return prev, nxt, gamma


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """numpy's quantile interpolation (``numpy.lib._function_base_impl._lerp``)."""
    diff_b_a = b - a
    out = np.add(a, diff_b_a * t)
    np.subtract(b, diff_b_a * (1 - t), out=out, where=t >= 0.5)
    return out



class TailPercentiles:
    """``np.percentile(values, percent)`` (method ``linear``) of values fed in chunks.

    Only percentiles near the ends are cheap: the object keeps the ``k + 2`` smallest and
    the ``n - k' + 1`` largest values, where k, k' are the order statistics interpolated.

    Parameters
    ----------
    n : total number of values that will be fed.
    percent : the percentiles [%], each in [0, 100].
    """

    def __init__(self, n: int, percent):
        self.n = int(n)
        if self.n < 1:
            raise ValueError("at least one value is needed")
        q = np.true_divide(np.asarray(percent, np.float64), 100)
        self._prev, self._next, self._gamma = linear_ranks(self.n, q)
        idx = np.concatenate([self._prev, self._next])
        mid = self.n / 2
        self.k_low = int(max([i + 1 for i in idx if i < mid], default=0))
        self.k_high = int(max([self.n - i for i in idx if i >= mid], default=0))
        self._low = np.empty(0, np.float64)
        self._high = np.empty(0, np.float64)
        self._count = 0

    def push(self, values) -> None:
        """Feed more values (any shape; float64)."""
        v = np.asarray(values, np.float64).ravel()
        self._count += v.size
        if self.k_low:
            self._low = self._keep(self._low, v, self.k_low, low=True)
        if self.k_high:
            self._high = self._keep(self._high, v, self.k_high, low=False)

    @staticmethod
    def _keep(pool: np.ndarray, v: np.ndarray, k: int, *, low: bool) -> np.ndarray:
        """The k smallest (``low``) or largest of ``pool`` and ``v``."""
        if pool.size == k:  # only values that can enter the pool are looked at
            v = v[v <= pool.max()] if low else v[v >= pool.min()]
        both = np.concatenate([pool, v])
        if both.size <= k:
            return both
        return np.partition(both, k - 1)[:k] if low else np.partition(both, both.size - k)[both.size - k:]

    def push_repeated(self, value: float, count: int) -> None:
        """Feed ``count`` copies of ``value`` (only as many as a tail can hold are kept)."""
        keep = min(int(count), max(self.k_low, self.k_high))
        self.push(np.full(keep, value, np.float64))
        self._count += int(count) - keep

    def _order_stat(self, i: int) -> float:
        if i < self.k_low:
            return float(np.sort(self._low)[i])
        j = self.n - 1 - i  # rank from the top
        return float(np.sort(self._high)[::-1][j])

    def result(self) -> np.ndarray:
        """The percentiles, as ``np.percentile`` returns them (float64 array)."""
        if self._count != self.n:
            raise ValueError(f"{self._count} values were fed, {self.n} announced")
        a = np.array([self._order_stat(int(i)) for i in self._prev])
        b = np.array([self._order_stat(int(i)) for i in self._next])
        return _lerp(a, b, self._gamma)
