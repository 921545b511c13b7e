"""Numba kernels shared by the renderers: bilinear DSM sampling, line-of-sight occlusion,
first intersection of a ray with the DSM, and a deterministic hash for per-scatterer
randomness that does not depend on thread scheduling.

Grid coordinates are fractional (i, j) of DSM cell centres (i southwards, j eastwards);
heights in metres. A direction towards a sensor or the sun is given per half-cell step as
(di, dj) in cells and ``rise`` in metres.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: horizontal step of the line-of-sight marches [cells]
MARCH_STEP_CELLS = 0.5

# One explicit signature per kernel and array kind the renderers pass (issue 19): compiled
# once (at import, or loaded from the cache) instead of once per caller's argument types,
# integer literals included; grid coordinates and heights are float64 (an integer or
# float32 argument converts exactly), DSM and local-maximum maps float32 C-contiguous.
_DSM = "float32[:, ::1]"
_ZMAX = "float32[:, :, ::1]"
_GRID = "float32[:, ::1], int64, int64, int64, int64, float64, float64"
#: a float32 DSM block, or a float64 strided grid (the SAR's look-vector grid)
_BILINEAR_SIGS = [f"float64({a}, float64, float64)" for a in (_DSM, "float64[:, :]")]
_WBILINEAR_SIGS = [f"float64({a}, int64, int64, int64, int64, float64, float64)"
                   for a in (_DSM, "float64[:, :]")]
_MARCH = "float64, float64, float64, float64, float64, float64, float64, float64"
_RAY = "float64, float64, float64, float64, float64, float64"


#: radii of the two local-maximum maps that let marches skip empty space [cells]
SKIP_RADIUS_CELLS = 8
SKIP_RADIUS_FAR_CELLS = 40


def local_max_map(dsm: np.ndarray) -> np.ndarray:
    """(2, rows, cols) float32: max of the DSM within SKIP_RADIUS_CELLS + 2 and
    SKIP_RADIUS_FAR_CELLS + 2 cells of each cell (one cell for rounding to the nearest
    cell, one for the bilinear neighbours of a point a skip radius away)."""
    import cv2

    d = np.ascontiguousarray(dsm, np.float32)
    out = np.empty((2, *d.shape), np.float32)
    for n, r in enumerate((SKIP_RADIUS_CELLS, SKIP_RADIUS_FAR_CELLS)):
        k = 2 * (r + 2) + 1
        out[n] = cv2.dilate(d, np.ones((k, k), np.uint8))
    return out


# the kernels on a block of the grid (offset (oi, oj), full grid (rows, cols)): every
# coordinate in the full grid's frame, only the array reads offset; the whole-grid kernels
# are these at offset 0 (saropt.scene.raycast_window)
@njit(_WBILINEAR_SIGS, cache=True)
def wbilinear(a, oi, oj, rows, cols, i, j):
    """Bilinear sample at fractional (i, j) of a (rows, cols) grid, clamped at its border,
    read from the grid's block ``a`` at offset (oi, oj) (:mod:`saropt.scene.raycast_window`)."""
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


@njit(_BILINEAR_SIGS, cache=True)
def bilinear(a, i, j):
    """Bilinear sample of 2-D array a at fractional (i, j), clamped at the border."""
    return wbilinear(a, 0, 0, a.shape[0], a.shape[1], i, j)


@njit(f"float32({_GRID})", cache=True)
def wnear(a, oi, oj, rows, cols, i, j):
    ii = min(max(int(i + 0.5), 0), rows - 1)
    jj = min(max(int(j + 0.5), 0), cols - 1)
    return a[ii - oi, jj - oj]


@njit(f"boolean({_DSM}, {_ZMAX}, int64, int64, int64, int64, {_MARCH})", cache=True)
def woccluded(dsm, zmax_map, oi, oj, rows, cols, i, j, z, di, dj, rise, z_max, eps):
    """:func:`occluded` on a block at offset (oi, oj) of a (rows, cols) grid."""
    hor = np.sqrt(di * di + dj * dj)
    jump = int(SKIP_RADIUS_CELLS / hor) if hor > 0 else 1
    jump_far = int(SKIP_RADIUS_FAR_CELLS / hor) if hor > 0 else 1
    near_map = zmax_map[0]
    far_map = zmax_map[1]
    while True:
        if z > wnear(far_map, oi, oj, rows, cols, i, j) + eps and rise >= 0.0:
            i += jump_far * di
            j += jump_far * dj
            z += jump_far * rise
        elif z > wnear(near_map, oi, oj, rows, cols, i, j) + eps and rise >= 0.0:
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


@njit(f"Tuple((float64, float64, float64, boolean))({_DSM}, {_ZMAX}, int64, int64, int64, "
      f"int64, {_RAY})", cache=True)
def wfirst_hit(dsm, zmax_map, oi, oj, rows, cols, i_top, j_top, z_top, i_bot, j_bot, z_bot):
    """:func:`first_hit` on a block at offset (oi, oj) of a (rows, cols) grid."""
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
        room = z - wnear(zmax_map[0], oi, oj, rows, cols, i, j)
        step = 1
        if room > 0.0:
            step = min(max(int(room / dz_step), 1), max_jump // 2)
        room_far = z - wnear(zmax_map[1], oi, oj, rows, cols, i, j)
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


@njit(f"boolean({_DSM}, {_ZMAX}, {_MARCH})", cache=True)
def occluded(dsm, zmax_map, i, j, z, di, dj, rise, z_max, eps):
    """True if the line from (i, j, z) towards a distant source hits the DSM.

    Marches in steps (di, dj) [cells] rising ``rise`` [m] per step until the ray is above
    ``z_max`` or leaves the grid; a DSM sample more than ``eps`` [m] above the ray occludes.
    Where the ray is above ``zmax_map`` (:func:`local_max_map`) it jumps
    SKIP_RADIUS_CELLS at once: nothing that close can be higher.
    """
    return woccluded(dsm, zmax_map, 0, 0, dsm.shape[0], dsm.shape[1], i, j, z, di, dj, rise,
                     z_max, eps)


@njit(f"Tuple((float64, float64, float64, boolean))({_DSM}, {_ZMAX}, {_RAY})", cache=True)
def first_hit(dsm, zmax_map, i_top, j_top, z_top, i_bot, j_bot, z_bot):
    """First intersection of the straight ray (top -> bottom) with the DSM surface.

    Returns (i, j, z, ok); ok is False when the ray leaves the grid or never hits.
    """
    return wfirst_hit(dsm, zmax_map, 0, 0, dsm.shape[0], dsm.shape[1], i_top, j_top, z_top,
                      i_bot, j_bot, z_bot)


@njit("float64(int64, int64, int64)", cache=True)
def hash_uniform(a, b, c):
    """Deterministic uniform [0, 1) number from three integers (splitmix64-style)."""
    x = np.uint64(a) * np.uint64(0x9E3779B97F4A7C15)
    x ^= np.uint64(b) * np.uint64(0xBF58476D1CE4E5B9)
    x ^= np.uint64(c) * np.uint64(0x94D049BB133111EB)
    x ^= x >> np.uint64(31)
    x *= np.uint64(0xBF58476D1CE4E5B9)
    x ^= x >> np.uint64(27)
    x *= np.uint64(0x94D049BB133111EB)
    x ^= x >> np.uint64(31)
    return (x >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def march_direction(enu_to_source, posting_m: float):
    """(di, dj, rise) per half-cell step towards a source with unit ENU vector (e, n, u)."""
    e, n, u = (float(x) for x in enu_to_source)
    hor = float(np.hypot(e, n))
    if hor < 1e-9:
        return 0.0, 0.0, 1e9
    di = -n / hor * MARCH_STEP_CELLS
    dj = e / hor * MARCH_STEP_CELLS
    rise = u / hor * MARCH_STEP_CELLS * posting_m
    return di, dj, rise


# ----------------------------------------------------------------------------- references
def bilinear_numpy(a, i, j):
    """Plain numpy version of :func:`bilinear` (vectorised), for tests."""
    rows, cols = a.shape
    i = np.clip(np.asarray(i, float), 0.0, rows - 1.0)
    j = np.clip(np.asarray(j, float), 0.0, cols - 1.0)
    i0 = np.minimum(i.astype(int), rows - 2)
    j0 = np.minimum(j.astype(int), cols - 2)
    fi, fj = i - i0, j - j0
    return ((1 - fi) * ((1 - fj) * a[i0, j0] + fj * a[i0, j0 + 1])
            + fi * ((1 - fj) * a[i0 + 1, j0] + fj * a[i0 + 1, j0 + 1]))


def first_hit_numpy(dsm, top, bottom):
    """Reference for :func:`first_hit`: the same half-cell samples without any skipping,
    then bisection of the bracketing interval. Features thinner than a sample step that
    the ray only grazes are missed by both alike."""
    rows, cols = dsm.shape
    top, bottom = np.asarray(top, float), np.asarray(bottom, float)
    n = int(max(abs(bottom[0] - top[0]), abs(bottom[1] - top[1])) / MARCH_STEP_CELLS) + 2
    f = np.arange(n + 1) / n

    def point(x):
        return top + np.asarray(x, float)[..., None] * (bottom - top)

    p = point(f)
    out = (p[:, 0] < 0) | (p[:, 1] < 0) | (p[:, 0] > rows - 1) | (p[:, 1] > cols - 1)
    d = p[:, 2] - bilinear_numpy(dsm, p[:, 0], p[:, 1])
    below = np.flatnonzero((d <= 0) | out)
    if below.size == 0 or out[below[0]]:
        return tuple(p[below[0]] if below.size else p[-1]), False
    fa, fb = f[below[0] - 1], f[below[0]]
    for _ in range(60):
        fm = 0.5 * (fa + fb)
        pm = point(fm)
        if pm[2] - bilinear_numpy(dsm, pm[0], pm[1]) > 0:
            fa = fm
        else:
            fb = fm
    return tuple(point(fb)), True


def occluded_numpy(dsm, i, j, z, di, dj, rise, z_max, eps):
    """Reference for :func:`occluded`: every half-cell step, no skipping."""
    rows, cols = dsm.shape
    n = int(max((z_max - z) / rise, 0)) + 2 if rise > 0 else 4 * max(rows, cols)
    k = np.arange(1, n + 1)
    ii, jj, zz = i + k * di, j + k * dj, z + k * rise
    ok = (ii >= 0) & (jj >= 0) & (ii <= rows - 1) & (jj <= cols - 1) & (zz <= z_max)
    first_out = np.flatnonzero(~ok)
    if first_out.size:
        ii, jj, zz = ii[:first_out[0]], jj[:first_out[0]], zz[:first_out[0]]
    return bool(np.any(bilinear_numpy(dsm, ii, jj) > zz + eps))
