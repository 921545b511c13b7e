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

As in Hirschmueller's and OpenCV's implementations, the paths are computed in two raster
scans: a forward scan (top to bottom, left to right) carries all paths whose predecessor
it has already visited (4 of 8, 8 of 16), a backward scan the opposite ones. Each scan
keeps a ring of the last |dy| + 1 rows of L per path (no volume per path) and writes the
sum of its paths once per pixel. The two scans run on two threads at once, first into the two
halves of one output volume, then each continues into the other half adding to it
(`_two_passes`): one barrier in all, where a row-parallel sweep would need one per row,
which collapses when the cores are shared by other jobs. The second thread only pays where a
core is idle: on the 2-core development machine at a load of ~3 even a trivially parallel
numba loop ran no faster on two threads than on one, so the single-thread cost per volume
element is what the speed depends on (0-based 1-D slices in the inner loops, see
`_path_step`, keep numba's negative-index wrap-around out of them so they vectorise).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.errors import InputError
from saropt.matching.scale import UINT16_MAX
from saropt.parallel import run_tasks

PATHS_8 = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))
PATHS_16 = PATHS_8 + ((1, 2), (1, -2), (-1, 2), (-1, -2), (2, 1), (2, -1), (-2, 1), (-2, -1))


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
def _path_step(prev, cur, cst, acc, q1, jump, pmin):
    """One step of Eq. 13 for all hypotheses: cur[d + 1] = L_r(p, d) from prev (the
    predecessor's padded row), added to acc; returns min_d L_r(p, d). 1-D arrays indexed
    from a loop counter, so no negative-index wrap-around blocks vectorisation."""
    nd = cst.size
    a = prev[0:nd]
    b = prev[1:nd + 1]
    e = prev[2:nd + 2]
    o = cur[1:nd + 1]
    m = np.uint16(65535)
    for d in range(nd):
        t = np.uint16(min(a[d], e[d]) + q1)
        v = min(min(b[d], t), jump)
        v = np.uint16(cst[d] + v - pmin)
        o[d] = v
        acc[d] = np.uint16(acc[d] + v)
        m = min(m, v)
    return m


@njit(cache=True, nogil=True)
def _raster_rows(cost, out, dirs, forward, p1, p2, adaptive, guide, ring, mins, step0, step1,
                 add, cmax):
    """Scan steps step0..step1-1 of a raster pass over all paths of ``dirs`` (one thread).

    forward : scan rows top to bottom and columns left to right (dirs with dy > 0, or
        dy = 0 and dx > 0), else bottom to top, right to left (the opposite dirs); every
        predecessor is then visited before its successor. Step s is row s (forward) or
        row h - 1 - s.
    ring, mins : the pass's state, the last |dy| + 1 rows of L and of min_d L per
        direction, kept between calls. The hypothesis axis of ``ring`` is padded with a
        sentinel at both ends (65535 - P1, never a minimum) so that the d - 1 and d + 1
        neighbours need no special case and the loop vectorises in 16-bit lanes.
    add : add the sum of the paths to ``out`` (else overwrite).
    cmax : (1,) uint16, raised to the largest cost seen when ``forward`` (the forward
        scan visits every pixel once over its steps: the overflow check needs no extra
        sweep over the volume).
    """
    h, w, nd = cost.shape
    ndir = dirs.shape[0]
    nslot = ring.shape[1]
    q1 = np.uint16(p1)
    acc = np.empty(nd, np.uint16)
    for step in range(step0, step1):
        r = step if forward else h - 1 - step
        slot = step % nslot
        for cstep in range(w):
            c = cstep if forward else w - 1 - cstep
            for d in range(nd):
                acc[d] = 0
            if forward:
                cm = cmax[0]
                for d in range(nd):
                    cm = max(cm, cost[r, c, d])
                cmax[0] = cm
            for j in range(ndir):
                dy = dirs[j, 0]
                dx = dirs[j, 1]
                rp = r - dy
                cp = c - dx
                if rp < 0 or rp >= h or cp < 0 or cp >= w:
                    m = np.uint16(65535)
                    for d in range(nd):
                        v = cost[r, c, d]
                        ring[j, slot, c, d + 1] = v
                        acc[d] = np.uint16(acc[d] + v)
                        m = min(m, v)
                else:
                    pslot = slot - abs(dy)        # (step - |dy|) mod nslot, no division
                    if pslot < 0:
                        pslot += nslot
                    pmin = mins[j, pslot, cp]
                    pe = _p2_eff(p1, p2, adaptive, guide, r, c, rp, cp)
                    m = _path_step(ring[j, pslot, cp], ring[j, slot, c], cost[r, c], acc,
                                   q1, np.uint16(pmin + pe), np.uint16(pmin))
                mins[j, slot, c] = m
            if add:
                for d in range(nd):
                    out[r, c, d] += acc[d]
            else:
                for d in range(nd):
                    out[r, c, d] = acc[d]


def _ring(dirs, w, nd, p1):
    maxdy = max([1] + [abs(int(d[0])) for d in dirs])
    ring = np.full((max(len(dirs), 1), maxdy + 1, w, nd + 2), 65535 - p1, np.uint16)
    mins = np.zeros((max(len(dirs), 1), maxdy + 1, w), np.uint16)
    return ring, mins


def _two_passes(cost, out, dirs_f, dirs_b, p1, p2, adaptive, guide, ring_f, mins_f, ring_b,
                mins_b, cmax):
    """Forward and backward raster passes on two threads into ONE output volume.

    Phase 1: the forward pass writes the top half, the backward pass the bottom half;
    phase 2 (after both finished): each continues into the other half and adds to what the
    other pass wrote there. No pixel is touched by both threads at once, and no second
    volume is needed. The threads are Python threads over the GIL-free scan kernel
    (:mod:`saropt.parallel`: no numba parallel loop to compile, issue 19).
    """
    half = cost.shape[0] // 2
    args = (cost, out, dirs_f, dirs_b, p1, p2, adaptive, guide, ring_f, mins_f, ring_b, mins_b,
            cmax)
    for second in (False, True):
        run_tasks(_pass_part, [(*args, True, second, half), (*args, False, second, half)])


@njit(cache=True, nogil=True)
def _pass_part(cost, out, dirs_f, dirs_b, p1, p2, adaptive, guide, ring_f, mins_f, ring_b,
               mins_b, cmax, forward, second, half):
    """One thread's share of a phase of :func:`_two_passes`. The flags are runtime values,
    not literals: ``_raster_rows`` compiles once, not once per (forward, phase) (issue 19)."""
    h = cost.shape[0]
    if forward:
        step0, step1 = (half, h) if second else (0, half)
        _raster_rows(cost, out, dirs_f, forward, p1, p2, adaptive, guide, ring_f, mins_f,
                     step0, step1, second, cmax)
    else:
        step0, step1 = (h - half, h) if second else (0, h - half)
        _raster_rows(cost, out, dirs_b, forward, p1, p2, adaptive, guide, ring_b, mins_b,
                     step0, step1, second, cmax)


def split_directions(dirs):
    """(forward, backward) (n, 2) int64 arrays: forward dirs have dy > 0 or dy = 0 < dx."""
    fwd = [d for d in dirs if d[0] > 0 or (d[0] == 0 and d[1] > 0)]
    bwd = [d for d in dirs if d not in fwd]
    as_arr = lambda x: np.array(x, np.int64).reshape(-1, 2)  # noqa: E731
    return as_arr(fwd), as_arr(bwd)


class Workspace:
    """Reusable arrays for repeated matching of same-sized inputs.

    A fresh 200 MB volume costs its page faults on first touch (0.1 to over 1 s of system
    time on a loaded virtual machine); keeping the cost and summed-cost volumes between
    calls, as OpenCV's StereoSGBM object keeps its buffer, avoids that. Not thread-safe:
    one workspace per concurrent matcher.
    """

    def __init__(self):
        self._arrays: dict = {}

    def array(self, name: str, shape, dtype) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype``, reused across calls."""
        key = (name, tuple(int(v) for v in shape), np.dtype(dtype).str)
        arr = self._arrays.get(key)
        if arr is None:
            arr = self._arrays[key] = np.empty(key[1], dtype)
        return arr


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
                    guide: np.ndarray | None = None,
                    out: np.ndarray | None = None) -> np.ndarray:
    """Sum of SGM path costs over 8 or 16 directions (Hirschmueller 2008, Eq. 13-14).

    Parameters
    ----------
    cost : (H, W, D) uint16 cost volume (D = hypothesis index).
    p1, p2 : penalties for a change of 1 and of more than 1 hypothesis, in cost units.
    paths : 8 or 16.
    guide : optional (H, W) float32 guide image in 8-bit grey levels; when given, P2 is
        adapted to the intensity step along the path (P2 / |dI|, at least P1).
    out : optional (H, W, D) uint16 array to write S into (e.g. from a `Workspace`).

    Returns
    -------
    (H, W, D) uint16 summed cost S.

    Memory: the cost volume plus one uint16 volume of its size, and rings of
    (|dy| + 1) x (W x (D + 2)) per path.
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
    adaptive = guide is not None
    g = np.zeros((1, 1), np.float32) if guide is None else np.ascontiguousarray(guide, np.float32)
    if adaptive and g.shape != cost.shape[:2]:
        raise InputError(f"guide image shape {g.shape} != cost volume {cost.shape[:2]}",
                         field="guide")
    if out is not None and (out.shape != cost.shape or out.dtype != np.uint16
                            or not out.flags.c_contiguous):
        raise InputError(f"out must be a C-contiguous uint16 array of shape {cost.shape}",
                         field="out")
    cmax = np.zeros(1, np.uint16)
    total = _run_directions(cost, dirs, p1, p2, adaptive, g, out, cmax)
    # checked after the scans, which find the largest cost on the way (the sums of an
    # overflowing volume are wrong and are not returned)
    if paths * (int(cmax[0]) + p2) > UINT16_MAX:
        raise InputError(f"{paths} paths x (max cost {int(cmax[0])} + P2 {p2}) overflows "
                         f"uint16; lower P2 or the cost scale", field="P2")
    return total


def _run_directions(cost, dirs, p1, p2, adaptive, g, out=None, cmax=None) -> np.ndarray:
    fwd, bwd = split_directions(list(dirs))
    h, w, nd = cost.shape
    total = np.empty(cost.shape, np.uint16) if out is None else out
    ring_f, mins_f = _ring(fwd, w, nd, p1)
    ring_b, mins_b = _ring(bwd, w, nd, p1)
    if cmax is None:
        cmax = np.zeros(1, np.uint16)
    _two_passes(cost, total, fwd, bwd, np.int32(p1), np.int32(p2), adaptive, g, ring_f,
                mins_f, ring_b, mins_b, cmax)
    return total


def aggregate_direction(cost: np.ndarray, direction, p1: int, p2: int,
                        guide: np.ndarray | None = None) -> np.ndarray:
    """L_r of one path direction (dy, dx) with the fast kernels, uint16 (H, W, D); for
    tests and figures."""
    cost = np.ascontiguousarray(cost, np.uint16)
    g = np.zeros((1, 1), np.float32) if guide is None else np.ascontiguousarray(guide, np.float32)
    return _run_directions(cost, [tuple(int(v) for v in direction)], p1, p2,
                           guide is not None, g)
