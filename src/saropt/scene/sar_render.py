"""TerraSAR-X-like single-look SAR rendering of the city in slant-range / azimuth geometry.

Every DSM cell is projected through a :class:`~saropt.scene.geometry.LocalPolynomial` fit of
the rigorous range-Doppler model, (i, j, h) -> (row, col), and its backscattered power
(material sigma0 times local-incidence law times true surface area, times an SAR-only
texture) is added bilinearly into the image, so scatterers at equal range and azimuth add
up (layover, foreshortening). Occlusion along the line of sight to the sensor (a march
towards it) removes what lies in radar shadow. Walls that face the sensor are sampled
vertically (they lay over towards near range), with bright facade point scatterers at
window rows; each visible wall-ground corner facing the sensor adds a double-bounce return
at the range of its foot, strongest where the wall runs parallel to the flight track;
trees are volume scatterers spread over their crown depth. Then: complex circular Gaussian
speckle (single look), coherent point scatterers, thermal noise, a sinc-like impulse
response, and the amplitude image. On homogeneous areas the amplitude's coefficient of
variation is that of a Rayleigh law, sqrt(4 / pi - 1) = 0.523. The per-cell texture and
the clutter objects' point scatterers come from :mod:`saropt.scene.sar_scatter`.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

from saropt.scene import city as C
from saropt.scene.geometry import poly_eval
from saropt.scene.raycast import (
    MARCH_STEP_CELLS,
    bilinear,
    hash_uniform,
    local_max_map,
    occluded,
)
from saropt.scene.sar_scatter import Scatterers, scatterer_maps
from saropt.parallel import PARALLEL_BODY_ERRORS, run_tasks, threads_now
from saropt.streaming import sizes

log = logging.getLogger(__name__)

#: sigma0 law per material: sigma0 = K * cos(local incidence) ** P  (linear, not dB)
#: (asphalt, pavement, roof tile, gravel roof, metal roof, grass, tree, water, bitumen roof,
#: green roof, soil): gravel about -14 dB at X band, a bitumen membrane smooth and dark,
#: a green roof a low volume like grass, metal roofs specular (dark but at normal incidence:
#: P = 6); vegetation bright, asphalt and water dark (reversed in the optical)
SIGMA0_K = np.array([0.012, 0.05, 0.25, 0.04, 0.02, 0.08, 0.18, 0.002, 0.012, 0.1, 0.06],
                    np.float64)
SIGMA0_P = np.array([3.0, 2.0, 1.5, 2.0, 6.0, 1.2, 0.5, 4.0, 3.0, 1.2, 2.0], np.float64)
#: facade sigma0 law (K, P)
WALL_K, WALL_P = 0.25, 1.0
#: vertical sampling of walls [m]; a step below WALL_MIN_M is not a wall
WALL_DZ_M = 0.3
WALL_MIN_M = 1.0
#: storey height [m] and probability of a facade point scatterer per window row and cell
FLOOR_HEIGHT_M = 3.2
FACADE_POINT_PROB = 0.06
#: facade point scatterer power relative to a square metre of sigma0 = 1 [m^2]
FACADE_POINT_RCS = 6.0
#: double bounce: power per metre of wall height and cell edge [m^2 / m^2], angular width
DOUBLE_BOUNCE_K = 2.5
DOUBLE_BOUNCE_WIDTH = 0.02
#: probability per metal-roof cell of a roof-structure point scatterer, its RCS [m^2]
METAL_POINT_PROB = 0.01
METAL_POINT_RCS = 4.0
#: probability per roof / ground cell of an SAR-only point scatterer (what the optical image
#: does not show: cables, antennas, gutters), and its mean RCS [m^2]
ROOF_POINT_PROB = 0.002
GROUND_POINT_PROB = 0.0005
CLUTTER_POINT_RCS = 3.0
#: samples across the crown depth of trees [-]
TREE_LAYERS = 4
#: crowns in leaf: volume power factor and the share of the crown top's height above the
#: ground over which it spreads; bare crowns (leaf-off) return less and X band reaches
#: through them to the ground below [-]
LEAF_ON_CROWN = (1.0, 0.5)
LEAF_OFF_CROWN = (0.35, 1.0)
#: occlusion tolerance of the radar line of sight [m]
SHADOW_EPS_M = 0.3
#: window [px] and largest relative intensity variation of a "homogeneous" window, over
#: which the single-look amplitude CV is measured [-]
HOMOGENEOUS_WINDOW_PX = 9
HOMOGENEOUS_MAX_VARIATION = 0.1
#: impulse response: resolution / pixel spacing, taps either side [-]
PSF_OVERSAMPLING = 1.2
PSF_HALF_TAPS = 4
#: noise-equivalent sigma0 (-19 dB) [-]
NESZ = 10 ** (-19 / 10)
ACCUMULATOR_CHUNKS = sizes.SAR_RENDER_CHUNKS  # saropt.streaming.sizes


@njit(cache=True)
def _splat(acc, r, c, v):
    rows, cols = acc.shape
    if r < 0.0 or c < 0.0 or r > rows - 1.0 or c > cols - 1.0:
        return
    r0 = int(r)
    c0 = int(c)
    if r0 > rows - 2:
        r0 = rows - 2
    if c0 > cols - 2:
        c0 = cols - 2
    fr = r - r0
    fc = c - c0
    acc[r0, c0] += (1 - fr) * (1 - fc) * v
    acc[r0, c0 + 1] += (1 - fr) * fc * v
    acc[r0 + 1, c0] += fr * (1 - fc) * v
    acc[r0 + 1, c0 + 1] += fr * fc * v


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _render_rows(dsm, zmax_map, ground, material, building, texture, wall_tex, obj_ptr,
                 obj_col, obj_val, fc, foff, fsc, look, sig_k, sig_p, posting, z_max, i0, i1,
                 acc, are, aim, visible, crown_power, crown_depth):
    """DSM rows i0..i1 into one chunk's accumulators (acc, are, aim: (rows, cols) float32
    of the SAR image) and their cells of ``visible``; z_max is the DSM's top + 1 m. One
    chunk of ACCUMULATOR_CHUNKS (:func:`render_sar`), summed in chunk order: the same image
    for any thread count and schedule."""
    rows, cols = dsm.shape
    ni, nj = look.shape[0], look.shape[1]
    for i in range(i0, i1):
        cur = obj_ptr[i]
        end = obj_ptr[i + 1]
        for j in range(cols):
            # the clutter object centred on this cell, if any (row-sorted lists)
            orcs = 0.0
            if cur < end and obj_col[cur] == j:
                orcs = obj_val[cur]
                cur += 1
            # line of sight to the sensor (bilinear on the coarse look grid)
            gi = i / (rows - 1.0) * (ni - 1.0)
            gj = j / (cols - 1.0) * (nj - 1.0)
            le = bilinear(look[:, :, 0], gi, gj)
            ln = bilinear(look[:, :, 1], gi, gj)
            lu = bilinear(look[:, :, 2], gi, gj)
            hor = np.sqrt(le * le + ln * ln)
            di = -ln / hor * MARCH_STEP_CELLS
            dj = le / hor * MARCH_STEP_CELLS
            rise = lu / hor * MARCH_STEP_CELLS * posting
            z = dsm[i, j]
            vis = not occluded(dsm, zmax_map, i, j, z + 0.05, di, dj, rise, z_max,
                               SHADOW_EPS_M)
            visible[i, j] = vis
            mat = material[i, j]
            if vis:
                ip = min(i + 1, rows - 1)
                im = max(i - 1, 0)
                jp = min(j + 1, cols - 1)
                jm = max(j - 1, 0)
                gx = (dsm[i, jp] - dsm[i, jm]) / ((jp - jm) * posting)
                gy = (dsm[im, j] - dsm[ip, j]) / ((ip - im) * posting)
                nn = np.sqrt(gx * gx + gy * gy + 1.0)
                cos_l = (-gx * le - gy * ln + lu) / nn
                if cos_l > 0.0:
                    s = sig_k[mat] * cos_l ** sig_p[mat] * texture[i, j] * posting * posting * nn
                    if mat == C.TREE:
                        s *= crown_power
                        depth = crown_depth * (z - ground[i, j])
                        for t in range(TREE_LAYERS):
                            zt = z - depth * t / TREE_LAYERS
                            r = poly_eval(fc[0], foff, fsc, i, j, zt)
                            c = poly_eval(fc[1], foff, fsc, i, j, zt)
                            _splat(acc, r, c, s / TREE_LAYERS)
                    else:
                        r = poly_eval(fc[0], foff, fsc, i, j, z)
                        c = poly_eval(fc[1], foff, fsc, i, j, z)
                        _splat(acc, r, c, s)
                        prob = METAL_POINT_PROB if mat == C.ROOF_METAL else (
                            ROOF_POINT_PROB if building[i, j] > 0 else GROUND_POINT_PROB)
                        a = 0.0
                        if hash_uniform(i, j, 7) < prob:
                            a = np.sqrt(CLUTTER_POINT_RCS * (0.1 - np.log(
                                1e-6 + hash_uniform(i, j, 9))))
                        if orcs > 0.0:
                            a = np.sqrt(a * a + orcs)
                        if a > 0.0:
                            ph = 2 * np.pi * hash_uniform(i, j, 8)
                            _splat(are, r, c, a * np.cos(ph))
                            _splat(aim, r, c, a * np.sin(ph))
            # walls facing the sensor, towards each lower 4-neighbour
            for q in range(4):
                oi = (0, 0, 1, -1)[q]
                oj = (1, -1, 0, 0)[q]
                ii = i + oi
                jj = j + oj
                if ii < 0 or jj < 0 or ii >= rows or jj >= cols:
                    continue
                z_low = dsm[ii, jj]
                if z - z_low < WALL_MIN_M:
                    continue
                we = float(oj)
                wn = float(-oi)
                cos_w = we * le + wn * ln
                if cos_w <= 0.0:
                    continue
                ie = i + 0.5 * oi
                je = j + 0.5 * oj
                bid = building[i, j]
                base = ground[ii, jj]
                nk = int((z - z_low) / WALL_DZ_M) + 1
                dz = (z - z_low) / nk
                sw = WALL_K * cos_w ** WALL_P * wall_tex[bid] * posting * dz
                for t in range(nk):
                    zk = z_low + (t + 0.5) * dz
                    if occluded(dsm, zmax_map, ie, je, zk, di, dj, rise, z_max,
                                SHADOW_EPS_M):
                        continue
                    r = poly_eval(fc[0], foff, fsc, ie, je, zk)
                    c = poly_eval(fc[1], foff, fsc, ie, je, zk)
                    _splat(acc, r, c, sw)
                    if ((zk - base) % FLOOR_HEIGHT_M) < dz and zk - base > 2.0:
                        if hash_uniform(i * 4 + q, j, t) < FACADE_POINT_PROB:
                            a = np.sqrt(FACADE_POINT_RCS * (0.2 + 2 * hash_uniform(i, j, t + 99)))
                            ph = 2 * np.pi * hash_uniform(j, i * 4 + q, t)
                            _splat(are, r, c, a * np.cos(ph))
                            _splat(aim, r, c, a * np.sin(ph))
                # double bounce at the wall foot (ground in front must be visible)
                zf = z_low + 0.05
                if not occluded(dsm, zmax_map, ie, je, zf, di, dj, rise, z_max,
                                SHADOW_EPS_M):
                    align = cos_w / hor
                    gain = np.exp(-(1.0 - align) / DOUBLE_BOUNCE_WIDTH)
                    p_db = DOUBLE_BOUNCE_K * (z - z_low) * posting * gain
                    if p_db > 1e-6:
                        r = poly_eval(fc[0], foff, fsc, ie, je, z_low)
                        c = poly_eval(fc[1], foff, fsc, ie, je, z_low)
                        a = np.sqrt(p_db)
                        ph = 2 * np.pi * hash_uniform(i * 4 + q, j, 12345)
                        _splat(are, r, c, a * np.cos(ph))
                        _splat(aim, r, c, a * np.sin(ph))


def _psf_kernel() -> np.ndarray:
    x = np.arange(-PSF_HALF_TAPS, PSF_HALF_TAPS + 1, dtype=np.float64)
    k = np.sinc(x / PSF_OVERSAMPLING) * np.hamming(2 * PSF_HALF_TAPS + 3)[1:-1]
    return k / np.sqrt(np.sum(k * k))


def render_sar(city, fwd_poly, look_grid, shape, *, seed: int, calibration: float = 100.0,
               scatterers: Scatterers | None = None, zmax_map=None):
    """Single-look amplitude image (float32, ``shape``) and the radar visibility map.

    Parameters
    ----------
    city : :class:`~saropt.scene.city.City` at the SAR's date
        (:func:`saropt.scene.epochs.city_at`; its ``epoch`` sets leaf-on or -off crowns).
    fwd_poly : LocalPolynomial DSM (i, j, h) -> SAR (row, col).
    look_grid : (n, m, 3) unit ENU vectors ground -> sensor on a regular grid spanning the
        DSM (corners included).
    shape : (rows, cols) of the SAR image.
    seed : speckle / texture seed.
    calibration : amplitude of a unit sigma0 over one square metre [DN].
    scatterers : :func:`~saropt.scene.sar_scatter.scatterer_maps` of the same city, seed
        when the caller made them first; made here otherwise. Its generator goes on to draw the speckle.
    zmax_map : :func:`~saropt.scene.raycast.local_max_map` of ``city.dsm`` when the caller
        already has it.

    Returns
    -------
    amplitude : (rows, cols) float32; visible : DSM-shaped bool, cells not in radar shadow;
    stats : dict with ``homogeneous_cv`` (median amplitude CV over windows whose mean
    intensity varies by less than HOMOGENEOUS_MAX_VARIATION and hold no point scatterer)
    and ``homogeneous_windows``.
    """
    if scatterers is None:
        scatterers = scatterer_maps(city, seed=seed)
    p = city.grid.posting_m
    leaf = city.epoch is None or city.epoch.leaf_on
    crown_power, crown_depth = LEAF_ON_CROWN if leaf else LEAF_OFF_CROWN
    n_chunks = ACCUMULATOR_CHUNKS
    dist = np.zeros((n_chunks, *shape), np.float32)
    pre = np.zeros((n_chunks, *shape), np.float32)
    pim = np.zeros((n_chunks, *shape), np.float32)
    visible = np.zeros(city.dsm.shape, np.bool_)
    rows = city.dsm.shape[0]
    chunk = (rows + n_chunks - 1) // n_chunks
    common = (city.dsm, local_max_map(city.dsm) if zmax_map is None else zmax_map, city.ground,
              city.material, city.building, scatterers.texture, scatterers.wall_tex,
              scatterers.obj_ptr, scatterers.obj_col, scatterers.obj_rcs, fwd_poly.coeffs,
              fwd_poly.offset, fwd_poly.scale, np.ascontiguousarray(look_grid, np.float64),
              SIGMA0_K, SIGMA0_P, p, float(city.dsm.max()) + 1.0)
    run_tasks(_render_rows, [(*common, k * chunk, min((k + 1) * chunk, rows), dist[k], pre[k],
                              pim[k], visible, crown_power, crown_depth)
                             for k in range(n_chunks)], min(threads_now(), n_chunks))
    intensity = dist.sum(0)
    points = pre.sum(0) + 1j * pim.sum(0)
    del dist, pre, pim
    log.info("SAR scatterers summed into the image grid")
    amp = form_image(intensity, points, scatterers.rng, calibration=calibration)
    return amp, visible, homogeneous_cv(amp, intensity, points)


def homogeneous_cv(amp, intensity, points, window: int = HOMOGENEOUS_WINDOW_PX) -> dict:
    """Median single-look amplitude CV over homogeneous, point-free windows."""
    import cv2

    k = (window, window)
    m = cv2.blur(intensity.astype(np.float64), k)
    v = cv2.blur(intensity.astype(np.float64) ** 2, k) - m * m
    pts = cv2.dilate((np.abs(points) > 0).astype(np.uint8), np.ones(k, np.uint8))
    floor = 10 * NESZ * 0.3
    ok = (np.sqrt(np.maximum(v, 0)) < HOMOGENEOUS_MAX_VARIATION * m) & (m > floor) & (pts == 0)
    a = amp.astype(np.float64)
    am = cv2.blur(a, k)
    av = cv2.blur(a * a, k) - am * am
    cv = np.sqrt(np.maximum(av, 0)) / np.maximum(am, 1e-12)
    h = window // 2
    sel = ok[h:-h:window, h:-h:window]
    vals = cv[h:-h:window, h:-h:window][sel]
    return {"homogeneous_cv": float(np.median(vals)) if vals.size else None,
            "homogeneous_windows": int(vals.size)}


def form_image(intensity, points, rng, *, calibration: float = 100.0, nesz_area: float = 0.3):
    """Speckle, points, thermal noise and impulse response: intensity -> amplitude.

    intensity : mean diffuse power per pixel [m^2]; points : complex point amplitudes;
    nesz_area : ground area of one pixel used for the noise floor [m^2].
    """
    shape = intensity.shape
    g = (rng.standard_normal(shape, np.float32) + 1j * rng.standard_normal(shape, np.float32))
    field = (np.sqrt(np.maximum(intensity, 0)) + 0j) * g * np.float32(np.sqrt(0.5))
    field += points
    noise = (rng.standard_normal(shape, np.float32) + 1j * rng.standard_normal(shape, np.float32))
    field += noise * np.float32(np.sqrt(0.5 * NESZ * nesz_area))
    import cv2

    k = _psf_kernel().astype(np.float32)
    re = cv2.sepFilter2D(np.ascontiguousarray(field.real, np.float32), -1, k, k,
                         borderType=cv2.BORDER_REFLECT)
    im = cv2.sepFilter2D(np.ascontiguousarray(field.imag, np.float32), -1, k, k,
                         borderType=cv2.BORDER_REFLECT)
    return (np.hypot(re, im) * np.float32(calibration)).astype(np.float32)
