"""Cost-volume filtering: a box mean of every cost slice before aggregation.

On SAR-optical pairs a single pixel's census or MI cost barely prefers the true height
(docs/studies/matching-error-budget.md: the raw cost's winner is within one step of the
truth for 5 % of the pixels, chance 3.6 %). Averaging each hypothesis' cost over a square
window pools the speckle-limited support of its neighbours before SGM propagates it along
the paths, as cost-volume filtering does (Hosni, Rhemann, Bleyer, Rother, Gelautz, TPAMI
2013, with a box in place of their guided filter: the SAR is a poor guide and the optical
image is in the other geometry). The window side was chosen on the parameter area
(config/areas/param.yaml).

The filter is separable: a running sum along the columns of each row, then along the rows
with a ring of the window's original rows, so the volume is filtered in place with
O(window x W x D) extra memory. The mean divides by the number of the window's pixels inside
the image (no padding). Integer arithmetic throughout (uint32 sums, rounded division), so
the result is the same for any thread count and equal to :func:`box_filter_reference`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.errors import InputError
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks


def box_filter_costs(cost: np.ndarray, size_px: int) -> np.ndarray:
    """Box-mean every slice of an (H, W, D) uint16 cost volume over ``size_px`` x
    ``size_px`` pixels, in place; returns ``cost``. ``size_px`` 0 or 1 leaves it as it is."""
    n = int(size_px)
    if n in (0, 1):
        return cost
    if n < 0 or n % 2 == 0:
        raise InputError(f"cost filter window must be 0 (off) or an odd number of pixels, "
                         f"got {size_px!r}", field="cost_filter_px")
    if cost.dtype != np.uint16 or cost.ndim != 3:
        raise InputError(f"cost volume must be (H, W, D) uint16, got {cost.shape} {cost.dtype}",
                         field="cost")
    h, w, _ = cost.shape
    half = n // 2
    run_chunks(_rows_pass, h, cost, half)
    run_chunks(_cols_pass, w, cost, half)
    return cost


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _rows_pass(cost, half, r0, r1):
    """Running mean along the columns of rows r0..r1-1 (in place, one row buffer)."""
    h, w, nd = cost.shape
    row = np.empty((w, nd), np.uint16)
    acc = np.zeros(nd, np.uint32)
    for r in range(r0, r1):
        for c in range(w):
            for d in range(nd):
                row[c, d] = cost[r, c, d]
        acc[:] = 0
        for c in range(min(half, w)):
            for d in range(nd):
                acc[d] += row[c, d]
        for c in range(w):
            a = c + half
            if a < w:
                for d in range(nd):
                    acc[d] += row[a, d]
            b = c - half - 1
            if b >= 0:
                for d in range(nd):
                    acc[d] -= row[b, d]
            cnt = np.uint32(min(c + half, w - 1) - max(c - half, 0) + 1)
            for d in range(nd):
                cost[r, c, d] = np.uint16((acc[d] + cnt // 2) // cnt)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _cols_pass(cost, half, c0, c1):
    """Running mean along the rows of columns c0..c1-1 (in place, a ring of the window's
    original rows)."""
    h, w, nd = cost.shape
    nc = c1 - c0
    n = 2 * half + 1
    ring = np.empty((n, nc, nd), np.uint16)
    acc = np.zeros((nc, nd), np.uint32)
    for r in range(min(half, h)):
        for c in range(nc):
            for d in range(nd):
                v = cost[r, c0 + c, d]
                ring[r % n, c, d] = v
                acc[c, d] += v
    for r in range(h):
        b = r - half - 1     # leaves the window first: row a takes its ring slot
        if b >= 0:
            for c in range(nc):
                for d in range(nd):
                    acc[c, d] -= ring[b % n, c, d]
        a = r + half
        if a < h:
            for c in range(nc):
                for d in range(nd):
                    v = cost[a, c0 + c, d]
                    ring[a % n, c, d] = v
                    acc[c, d] += v
        cnt = np.uint32(min(r + half, h - 1) - max(r - half, 0) + 1)
        for c in range(nc):
            for d in range(nd):
                cost[r, c0 + c, d] = np.uint16((acc[c, d] + cnt // 2) // cnt)


def box_filter_reference(cost: np.ndarray, size_px: int) -> np.ndarray:
    """Plain numpy :func:`box_filter_costs` (a new array) for tests: the two passes with
    integer sums and the same rounding."""
    n = int(size_px)
    c = np.asarray(cost).astype(np.int64)
    if n in (0, 1):
        return np.asarray(cost).copy()
    half = n // 2

    def mean_along(a, axis):
        m = a.shape[axis]
        out = np.empty_like(a)
        for i in range(m):
            lo, hi = max(i - half, 0), min(i + half, m - 1)
            s = np.take(a, np.arange(lo, hi + 1), axis=axis).sum(axis=axis)
            cnt = hi - lo + 1
            idx = [slice(None)] * a.ndim
            idx[axis] = i
            out[tuple(idx)] = (s + cnt // 2) // cnt
        return out

    return mean_along(mean_along(c, 1), 0).astype(np.uint16)
