"""Semi-global aggregation of a cost volume (Hirschmueller 2008, Eq. 12-14).

Along each path direction r the aggregated cost of pixel p and hypothesis d is

    L_r(p, d) = C(p, d) + min(L_r(p-r, d),
                              L_r(p-r, d-1) + P1, L_r(p-r, d+1) + P1,
                              min_i L_r(p-r, i) + P2) - min_k L_r(p-r, k)

and the summed cost is S(p, d) = sum_r L_r(p, d). A path starts at the image border with
L_r = C. Subtracting the previous minimum bounds L_r by C_max + P2, so S fits in uint16
for 16 paths when C_max + P2 <= 4095 (checked).

A direction (dy, dx) means the path travels by +dy rows and +dx columns per step: the
predecessor of (r, c) is (r - dy, c - dx). Eight paths use the horizontal, vertical and
diagonal steps, sixteen add the knight steps (1, 2), (2, 1), ...

With ``adaptive_p2`` the penalty for a jump becomes P2 / |I(p) - I(p-r)| (Hirschmueller
2008, Eq. 13), bounded below by P1 and above by P2: the intensity difference is taken
from a guide image in 8-bit grey-level units (`guide_image`).

The kernels process the volume in three passes: the two horizontal paths, parallel over
rows; then all paths going down, then all going up, row by row and parallel over columns,
keeping ring buffers of the last rows of each path instead of a volume per path.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from saropt.errors import InputError

PATHS_8 = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))
PATHS_16 = PATHS_8 + ((1, 2), (1, -2), (-1, 2), (-1, -2), (2, 1), (2, -1), (-2, 1), (-2, -1))
#: largest aggregated value that fits the uint16 sum
UINT16_MAX = 65535


def path_directions(paths: int) -> tuple[tuple[int, int], ...]:
    """The (dy, dx) path directions for 8 or 16 paths."""
    if paths == 8:
        return PATHS_8
    if paths == 16:
        return PATHS_16
    raise InputError(f"paths must be 8 or 16, got {paths!r}", field="paths")


@njit(inline="always")
def _p2_eff(p1, p2, adaptive, guide, r, c, rp, cp):
    if not adaptive:
        return p2
    diff = abs(guide[r, c] - guide[rp, cp])
    if diff <= 1.0:
        return p2
    v = np.int32(p2 / diff)
    return max(v, p1)


@njit(inline="always")
def _step(cst, prev, pmin, p1, p2, out):
    """One SGM recursion step over all hypotheses; returns min_d of the new L."""
    nd = cst.shape[0]
    jump = pmin + p2
    newmin = np.int32(1 << 30)
    if nd == 1:
        v = np.int32(cst[0]) + np.int32(prev[0]) - pmin
        out[0] = v
        return v
    # d = 0
    v = np.int32(prev[0])
    t = np.int32(prev[1]) + p1
    if t < v:
        v = t
    if jump < v:
        v = jump
    v = np.int32(cst[0]) + v - pmin
    out[0] = v
    newmin = min(newmin, v)
    for d in range(1, nd - 1):
        v = np.int32(prev[d])
        t = min(np.int32(prev[d - 1]), np.int32(prev[d + 1])) + p1
        v = min(v, t)
        v = min(v, jump)
        v = np.int32(cst[d]) + v - pmin
        out[d] = v
        newmin = min(newmin, v)
    d = nd - 1
    v = np.int32(prev[d])
    t = np.int32(prev[d - 1]) + p1
    if t < v:
        v = t
    if jump < v:
        v = jump
    v = np.int32(cst[d]) + v - pmin
    out[d] = v
    newmin = min(newmin, v)
    return newmin


@njit(parallel=True, cache=True)
def _horizontal_pass(cost, total, p1, p2, adaptive, guide, forward, init):
    """Path (0, +1) (``forward``) or (0, -1), parallel over rows; ``init`` overwrites
    ``total`` instead of adding to it."""
    h, w, nd = cost.shape
    for r in prange(h):
        a = np.empty(nd, np.uint16)
        b = np.empty(nd, np.uint16)
        c0 = 0 if forward else w - 1
        step = 1 if forward else -1
        m = np.int32(1 << 30)
        for d in range(nd):
            a[d] = cost[r, c0, d]
            m = min(m, np.int32(a[d]))
        if init:
            for d in range(nd):
                total[r, c0, d] = a[d]
        else:
            for d in range(nd):
                total[r, c0, d] += a[d]
        for i in range(1, w):
            c = c0 + i * step
            pe = _p2_eff(p1, p2, adaptive, guide, r, c, r, c - step)
            m = _step(cost[r, c], a, m, p1, pe, b)
            if init:
                for d in range(nd):
                    total[r, c, d] = b[d]
            else:
                for d in range(nd):
                    total[r, c, d] += b[d]
            a, b = b, a


@njit(parallel=True, cache=True)
def _vertical_pass(cost, total, dirs, p1, p2, adaptive, guide, downward):
    """All paths with dy > 0 (``downward``) or dy < 0, row by row, parallel over columns.

    dirs : (n, 2) int64 (dy, dx) with |dy| >= 1 all of the sign given by ``downward``.
    """
    h, w, nd = cost.shape
    ndir = dirs.shape[0]
    maxdy = 1
    for j in range(ndir):
        maxdy = max(maxdy, abs(dirs[j, 0]))
    nslot = maxdy + 1
    ring = np.empty((ndir, nslot, w, nd), np.uint16)
    mins = np.empty((ndir, nslot, w), np.int32)
    for step in range(h):
        r = step if downward else h - 1 - step
        slot = step % nslot
        for c in prange(w):
            for j in range(ndir):
                dy = dirs[j, 0]
                dx = dirs[j, 1]
                rp = r - dy
                cp = c - dx
                out = ring[j, slot, c]
                if rp < 0 or rp >= h or cp < 0 or cp >= w:
                    m = np.int32(1 << 30)
                    for d in range(nd):
                        out[d] = cost[r, c, d]
                        m = min(m, np.int32(out[d]))
                else:
                    pslot = (step - abs(dy)) % nslot
                    pe = _p2_eff(p1, p2, adaptive, guide, r, c, rp, cp)
                    m = _step(cost[r, c], ring[j, pslot, cp], mins[j, pslot, cp], p1, pe, out)
                mins[j, slot, c] = m
                for d in range(nd):
                    total[r, c, d] += out[d]


def guide_image(image: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Image scaled to 8-bit grey levels (its 1st-99th percentile to 0-255), float32,
    for the adaptive P2 of any input depth."""
    img = np.asarray(image, np.float64)
    sel = np.isfinite(img) if valid is None else (valid & np.isfinite(img))
    if not sel.any():
        return np.zeros(img.shape, np.float32)
    lo, hi = np.percentile(img[sel], [1.0, 99.0])
    scale = 255.0 / (hi - lo) if hi > lo else 1.0
    return np.nan_to_num((img - lo) * scale).astype(np.float32)


def aggregate_paths(cost: np.ndarray, p1: int, p2: int, *, paths: int = 8,
                    guide: np.ndarray | None = None) -> np.ndarray:
    """Sum of SGM path costs over 8 or 16 directions (Hirschmueller 2008, Eq. 13-14).

    Parameters
    ----------
    cost : (H, W, D) uint16 cost volume (D = hypothesis index).
    p1, p2 : penalties for a change of 1 and of more than 1 hypothesis, in cost units.
    paths : 8 or 16.
    guide : optional (H, W) float32 guide image in 8-bit grey levels; when given, P2 is
        adapted to the intensity step along the path (P2 / |dI|, at least P1).

    Returns
    -------
    (H, W, D) uint16 summed cost S.
    """
    cost = np.ascontiguousarray(cost)
    if cost.ndim != 3 or cost.dtype != np.uint16:
        raise InputError(f"cost volume must be (H, W, D) uint16, got {cost.shape} {cost.dtype}",
                         field="cost")
    dirs = path_directions(paths)
    p1, p2 = int(p1), int(p2)
    if p1 < 0 or p2 < p1:
        raise InputError(f"penalties must satisfy 0 <= P1 <= P2, got P1={p1}, P2={p2}",
                         field="P2")
    cmax = int(cost.max()) if cost.size else 0
    if paths * (cmax + p2) > UINT16_MAX:
        raise InputError(f"{paths} paths x (max cost {cmax} + P2 {p2}) overflows uint16; "
                         f"lower P2 or the cost scale", field="P2")
    adaptive = guide is not None
    g = np.zeros((1, 1), np.float32) if guide is None else np.ascontiguousarray(guide, np.float32)
    if adaptive and g.shape != cost.shape[:2]:
        raise InputError(f"guide image shape {g.shape} != cost volume {cost.shape[:2]}",
                         field="guide")
    total = np.empty(cost.shape, np.uint16)
    _run_directions(cost, total, dirs, p1, p2, adaptive, g)
    return total


def _run_directions(cost, total, dirs, p1, p2, adaptive, g) -> None:
    p1, p2 = np.int32(p1), np.int32(p2)
    init = True
    for dx in (1, -1):
        if (0, dx) in dirs:
            _horizontal_pass(cost, total, p1, p2, adaptive, g, dx > 0, init)
            init = False
    if init:
        total[...] = 0
    down = np.array([d for d in dirs if d[0] > 0], np.int64).reshape(-1, 2)
    up = np.array([d for d in dirs if d[0] < 0], np.int64).reshape(-1, 2)
    if len(down):
        _vertical_pass(cost, total, down, p1, p2, adaptive, g, True)
    if len(up):
        _vertical_pass(cost, total, up, p1, p2, adaptive, g, False)


def aggregate_direction(cost: np.ndarray, direction, p1: int, p2: int,
                        guide: np.ndarray | None = None) -> np.ndarray:
    """L_r of one path direction (dy, dx) with the fast kernels, uint16 (H, W, D); for
    tests and figures."""
    cost = np.ascontiguousarray(cost, np.uint16)
    g = np.zeros((1, 1), np.float32) if guide is None else np.ascontiguousarray(guide, np.float32)
    total = np.empty(cost.shape, np.uint16)
    _run_directions(cost, total, [tuple(int(v) for v in direction)], p1, p2,
                    guide is not None, g)
    return total
