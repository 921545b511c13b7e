"""The ray kernels of :mod:`saropt.scene.raycast` on a window of the DSM.

A caller that holds only the block ``full[oi:oi + h, oj:oj + w]`` of a (rows, cols) DSM (and
of its :func:`~saropt.scene.raycast.local_max_map`) passes the block, its offset (oi, oj) and
the full grid's (rows, cols). Every coordinate stays in the full grid's frame and every
floating-point operation is the one of the whole-grid kernel; only the array reads subtract
the offset. So, as long as a ray reads nothing outside the block (the caller sizes the
block for that, :func:`march_reach_cells`), the results are those of the whole-grid kernels
bit for bit (tests/test_30_truth_blocks.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.scene.raycast import (
    MARCH_STEP_CELLS,
    SKIP_RADIUS_CELLS,
    SKIP_RADIUS_FAR_CELLS,
)

#: cells a local-maximum map must extend beyond the cells read, for its values there to be
#: those of the whole grid's map (its dilation radius, :func:`~saropt.scene.raycast.local_max_map`)
ZMAX_MARGIN_CELLS = SKIP_RADIUS_FAR_CELLS + 2


@njit(cache=True, inline="always")
def wbilinear(a, oi, oj, rows, cols, i, j):
    """:func:`~saropt.scene.raycast.bilinear` of the full grid, read from its block ``a``."""
    if i < 0.0:
        i = 0.0
    if j < 0.0:
        j = 0.0
    if i > rows - 1.0:
        i = rows - 1.0
    if j > cols - 1.0:
        j = cols - 1.0
    i0 = int(i)
    j0 = int(j)
    if i0 > rows - 2:
        i0 = rows - 2
    if j0 > cols - 2:
        j0 = cols - 2
    fi = i - i0
    fj = j - j0
    i0 -= oi
    j0 -= oj
    return ((1 - fi) * ((1 - fj) * a[i0, j0] + fj * a[i0, j0 + 1])
            + fi * ((1 - fj) * a[i0 + 1, j0] + fj * a[i0 + 1, j0 + 1]))


@njit(cache=True, inline="always")
def _wnear(a, oi, oj, rows, cols, i, j):
    ii = min(max(int(i + 0.5), 0), rows - 1)
    jj = min(max(int(j + 0.5), 0), cols - 1)
    return a[ii - oi, jj - oj]


@njit(cache=True)
def woccluded(dsm, zmax_map, oi, oj, rows, cols, i, j, z, di, dj, rise, z_max, eps):
    """:func:`~saropt.scene.raycast.occluded` on a block (see the module docstring)."""
    hor = np.sqrt(di * di + dj * dj)
    jump = int(SKIP_RADIUS_CELLS / hor) if hor > 0 else 1
    jump_far = int(SKIP_RADIUS_FAR_CELLS / hor) if hor > 0 else 1
    near_map = zmax_map[0]
    far_map = zmax_map[1]
    while True:
        if z > _wnear(far_map, oi, oj, rows, cols, i, j) + eps and rise >= 0.0:
            i += jump_far * di
            j += jump_far * dj
            z += jump_far * rise
        elif z > _wnear(near_map, oi, oj, rows, cols, i, j) + eps and rise >= 0.0:
            i += jump * di
            j += jump * dj
            z += jump * rise
        else:
            i += di
            j += dj
            z += rise
        if z > z_max:
            return False
        if i < 0.0 or j < 0.0 or i > rows - 1.0 or j > cols - 1.0:
            return False
        if wbilinear(dsm, oi, oj, rows, cols, i, j) > z + eps:
            return True


@njit(cache=True)
def wfirst_hit(dsm, zmax_map, oi, oj, rows, cols, i_top, j_top, z_top, i_bot, j_bot, z_bot):
    """:func:`~saropt.scene.raycast.first_hit` on a block (see the module docstring)."""
    n = int(max(abs(i_bot - i_top), abs(j_bot - j_top)) / MARCH_STEP_CELLS) + 2
    dz_step = (z_top - z_bot) / n
    max_jump = int(2 * SKIP_RADIUS_CELLS / MARCH_STEP_CELLS)
    prev_d = z_top - wbilinear(dsm, oi, oj, rows, cols, i_top, j_top)
    prev_f = 0.0
    k = 0
    while k < n:
        i = i_top + prev_f * (i_bot - i_top)
        j = j_top + prev_f * (j_bot - j_top)
        z = z_top + prev_f * (z_bot - z_top)
        room = z - _wnear(zmax_map[0], oi, oj, rows, cols, i, j)
        step = 1
        if room > 0.0:
            step = min(max(int(room / dz_step), 1), max_jump // 2)
        room_far = z - _wnear(zmax_map[1], oi, oj, rows, cols, i, j)
        if room_far > 0.0:
            step = max(step, min(max(int(room_far / dz_step), 1),
                                 int(2 * SKIP_RADIUS_FAR_CELLS / MARCH_STEP_CELLS) // 2))
        k = min(k + step, n)
        f = k / n
        i = i_top + f * (i_bot - i_top)
        j = j_top + f * (j_bot - j_top)
        z = z_top + f * (z_bot - z_top)
        if i < 0.0 or j < 0.0 or i > rows - 1.0 or j > cols - 1.0:
            return i, j, z, False
        d = z - wbilinear(dsm, oi, oj, rows, cols, i, j)
        if d <= 0.0:
            fa, da, fb, db = prev_f, prev_d, f, d
            for _ in range(12):
                fm = 0.5 * (fa + fb) if step > 1 else fa + (fb - fa) * da / (da - db)
                im = i_top + fm * (i_bot - i_top)
                jm = j_top + fm * (j_bot - j_top)
                zm = z_top + fm * (z_bot - z_top)
                dm = zm - wbilinear(dsm, oi, oj, rows, cols, im, jm)
                if dm > 0.0:
                    fa, da = fm, dm
                else:
                    fb, db = fm, dm
                if fb - fa < 1e-7:
                    break
            fm = fa + (fb - fa) * da / (da - db) if da != db else fb
            return (i_top + fm * (i_bot - i_top), j_top + fm * (j_bot - j_top),
                    z_top + fm * (z_bot - z_top), True)
        prev_d = d
        prev_f = f
    return i_bot, j_bot, z_bot, False


def march_reach_cells(march, z_span_m: float) -> float:
    """Horizontal reach [cells] of an :func:`~saropt.scene.raycast.occluded` march that
    starts at most ``z_span_m`` below the top of the scene: every position it reads lies
    within this distance of its start (it stops once above the top).

    march : (di, dj, rise) per step (:func:`~saropt.scene.raycast.march_direction`).
    Returns inf for a march that does not rise.
    """
    di, dj, rise = (float(x) for x in march)
    if not rise > 0.0:
        return float("inf")
    return float(np.hypot(di, dj) * (z_span_m / rise + 1.0))
