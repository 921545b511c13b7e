"""WorldView-2-like panchromatic rendering of the city through the pushbroom model.

For every image pixel the viewing ray (through :class:`~saropt.scene.geometry.
LocalPolynomial` fits of the rigorous pushbroom localization at the top and bottom of the
scene's height range) is marched through the DSM to its first hit (z-buffer-exact
occlusion, relief displacement of walls and roofs). At the hit: material reflectance with
texture (roof tiles, gravel, grass, trees, cars on the streets that the SAR does not see,
facades with window rows), Lambertian sun shading with the surface normal, cast shadows
(a second march towards the sun, for the acquisition date and time), sky light. Then the
camera: Gaussian blur (MTF), shot and read noise, 11-bit quantisation.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np
from numba import njit
from scipy.special import erf

from saropt.streaming import sizes
from saropt.scene import city as C
from saropt.scene.geometry import poly_eval
from saropt.scene.epochs import CAR, FURNITURE, ROOF_OBJECT, object_noise
from saropt.scene.raycast import bilinear, first_hit, hash_uniform, local_max_map, occluded
from saropt.scene.terrain import multiscale_noise
from saropt.streaming.windows import strips
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

log = logging.getLogger(__name__)

#: pan reflectance of each material code (mean, spread between objects)
REFLECTANCE = {C.ASPHALT: (0.09, 0.02), C.PAVEMENT: (0.22, 0.04), C.ROOF_TILE: (0.17, 0.07),
               C.ROOF_FLAT: (0.26, 0.12), C.ROOF_METAL: (0.32, 0.03), C.GRASS: (0.12, 0.02),
               C.TREE: (0.07, 0.015), C.WATER: (0.04, 0.005), C.ROOF_BITUMEN: (0.08, 0.02),
               C.ROOF_GREEN: (0.10, 0.02), C.SOIL: (0.20, 0.04)}
#: relative texture strength of each material [-]
TEXTURE = {C.ASPHALT: 0.12, C.PAVEMENT: 0.10, C.ROOF_TILE: 0.12, C.ROOF_FLAT: 0.15,
           C.ROOF_METAL: 0.05, C.GRASS: 0.25, C.TREE: 0.35, C.WATER: 0.05,
           C.ROOF_BITUMEN: 0.10, C.ROOF_GREEN: 0.30, C.SOIL: 0.25}
#: facade reflectance range and window reflectance [-]
FACADE_RANGE = (0.15, 0.45)
WINDOW_REFLECTANCE = 0.06
#: storey height of facades [m] and window pitch along facades [m]
FLOOR_HEIGHT_M = 3.2
WINDOW_PITCH_M = 2.8
#: diffuse sky irradiance relative to the direct sun [-]
SKY_FRACTION = 0.22
#: std of the log reflectance of ground patches [-]
GROUND_PATCH_LOG_STD = 0.16
#: reflectance range of the shared clutter objects (roof objects, cars, furniture) [-]
OBJECT_REFLECTANCE = {ROOF_OBJECT: (0.03, 0.6), CAR: (0.03, 0.6), FURNITURE: (0.05, 0.4)}
#: reflectance (mean, spread) and texture strength of bare crowns (leaf-off: branches over
#: the ground below, brighter and more mottled than a crown in leaf) [-]
BARE_TREE_REFLECTANCE = (0.11, 0.02)
BARE_TREE_TEXTURE = 0.45
#: no factor is shared with the SAR: each keeps the optical's own part of the former
#: shared model (its former std times sqrt(1 - rho^2) of its former
#: correlation rho): the own part of the fine texture (rho 0.6), of the per-building
#: spread and of the ground patches (rho 0.85) [-]
OWN_FINE_SHARE = 0.8
OWN_BUILDING_SHARE = 0.53
#: wavelengths [m] and weights of the optical's own fine texture field
OWN_FINE_WAVELENGTHS_M = (0.75, 4.0, 20.0)
OWN_FINE_WEIGHTS = (0.6, 0.8, 0.5)
#: wavelengths [m] and weights of the ground patches (lawn wear, asphalt repairs, wet areas)
PATCH_WAVELENGTHS_M = (25.0, 60.0)
PATCH_WEIGHTS = (1.0, 0.7)
#: renderer stream of :func:`~saropt.scene.epochs.object_noise`
OBJECT_STREAM = 1
#: a normal with vertical component below this is a facade [-]
WALL_NZ = 0.35
#: tolerance of the sun-shadow test above the surface [m]
SHADOW_EPS_M = 0.25
STRIP_ROWS = sizes.REFLECTANCE_STRIP_ROWS  # saropt.streaming.sizes


def reflectance_map(city, seed: int, *, strip_rows: int = STRIP_ROWS
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell pan reflectance (float32, DSM shape) and per-building facade reflectance of
    ``city`` at the optical's date (:func:`saropt.scene.epochs.city_at`).

    Every draw is the optical's own: material means with a per-building spread,
    the material texture, ground patches, object brightness from the
    object's identity key; leaf-off crowns (``city.epoch``) get :data:`BARE_TREE_REFLECTANCE`.
    The random fields are drawn whole, in their order; the element-wise formulas run by
    strips of ``strip_rows`` DSM rows (the same numbers for any strip height)."""
    rng = np.random.default_rng([seed, 11])
    mat = city.material
    nb = len(city.buildings) + 1
    # per-building factor in (-1, 1): the own part of a Gaussian latent through its CDF
    per_building = erf(OWN_BUILDING_SHARE * rng.standard_normal(nb) / np.sqrt(2.0)
                       ).astype(np.float32)
    leaf = city.epoch is None or city.epoch.leaf_on
    table = dict(REFLECTANCE)
    texture = dict(TEXTURE)
    if not leaf:
        table[C.TREE], texture[C.TREE] = BARE_TREE_REFLECTANCE, BARE_TREE_TEXTURE
    refl = np.zeros(mat.shape, np.float32)
    p = city.grid.posting_m
    rows = mat.shape[0]
    fine = multiscale_noise(rng, mat.shape, [w / p for w in OWN_FINE_WAVELENGTHS_M],
                            OWN_FINE_WEIGHTS)
    for a, e in strips(rows, strip_rows):
        sl = slice(a, e)
        m, b, r, f = mat[sl], city.building[sl], refl[sl], fine[sl]
        for code, (mean, spread) in table.items():
            sel = m == code
            if not sel.any():
                continue
            base = mean + spread * np.where(b[sel] > 0, per_building[b[sel]], 0.0)
            r[sel] = base * (1.0 + OWN_FINE_SHARE * texture[code] * f[sel])
    del fine
    patches = multiscale_noise(rng, mat.shape, [w / p for w in PATCH_WAVELENGTHS_M],
                               PATCH_WEIGHTS)
    for a, e in strips(rows, strip_rows):
        sl = slice(a, e)
        ground = city.building[sl] == 0
        refl[sl][ground] *= np.exp(GROUND_PATCH_LOG_STD * patches[sl][ground])
    del patches
    # the clutter objects of this date (their relief is in the DSM: shading, cast shadows)
    if city.clutter is not None:
        obj = city.clutter.kind > 0
        if obj.any():
            z = object_noise(city.clutter.key[obj], OBJECT_STREAM) / np.sqrt(3.0)  # U(-1, 1)
            u = 0.5 * (1.0 + z)
            lo = np.array([OBJECT_REFLECTANCE.get(k, (0, 0))[0] for k in range(4)], np.float32)
            hi = np.array([OBJECT_REFLECTANCE.get(k, (0, 0))[1] for k in range(4)], np.float32)
            kind = city.clutter.kind[obj]
            refl[obj] = lo[kind] + (hi[kind] - lo[kind]) * u
    facade = rng.uniform(*FACADE_RANGE, nb).astype(np.float32)
    return np.clip(refl, 0.005, 0.95, out=refl), facade


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _render_rows(dsm, zmax_map, ground, refl, building, facade, inv_c, inv_off, inv_sc, z_top,
                 z_bot, cols, row0, col0, sun_di, sun_dj, sun_rise, sun_e, sun_n, sun_u,
                 posting, sky, z_max, out, hit, store_hit, r_first, r_end):
    """Rows r_first..r_end of the rendered window ``out`` (and of ``hit`` when store_hit);
    every pixel on its own (:func:`render_optical` runs ranges in parallel)."""
    for r in range(r_first, r_end):
        _render_row(dsm, zmax_map, ground, refl, building, facade, inv_c, inv_off, inv_sc,
                    z_top, z_bot, r, cols, row0, col0, sun_di, sun_dj, sun_rise, sun_e, sun_n,
                    sun_u, posting, sky, z_max, out, hit, store_hit)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _render_row(dsm, zmax_map, ground, refl, building, facade, inv_c, inv_off, inv_sc, z_top,
                z_bot, r, cols, row0, col0, sun_di, sun_dj, sun_rise, sun_e, sun_n, sun_u,
                posting, sky, z_max, out, hit, store_hit):
    """Image row r of the window."""
    nrows, ncols = dsm.shape
    for c in range(cols):
        rr = r + row0
        cc = c + col0
        it = poly_eval(inv_c[0], inv_off, inv_sc, rr, cc, z_top)
        jt = poly_eval(inv_c[1], inv_off, inv_sc, rr, cc, z_top)
        ib = poly_eval(inv_c[0], inv_off, inv_sc, rr, cc, z_bot)
        jb = poly_eval(inv_c[1], inv_off, inv_sc, rr, cc, z_bot)
        i, j, z, ok = first_hit(dsm, zmax_map, it, jt, z_top, ib, jb, z_bot)
        if store_hit:
            hit[r, c, 0] = i
            hit[r, c, 1] = j
            hit[r, c, 2] = z
        if not ok:
            out[r, c] = 0.1
            continue
        gx = (bilinear(dsm, i, j + 0.5) - bilinear(dsm, i, j - 0.5)) / posting
        gy = (bilinear(dsm, i - 0.5, j) - bilinear(dsm, i + 0.5, j)) / posting
        nn = np.sqrt(gx * gx + gy * gy + 1.0)
        ne, nno, nu = -gx / nn, -gy / nn, 1.0 / nn
        ii = min(max(int(i + 0.5), 0), nrows - 1)
        jj = min(max(int(j + 0.5), 0), ncols - 1)
        if nu < WALL_NZ:
            # facade: the building of the highest neighbouring cell, window rows
            best = -1e9
            bid = 0
            for a in range(-1, 2):
                for b in range(-1, 2):
                    ia = min(max(ii + a, 0), nrows - 1)
                    jb2 = min(max(jj + b, 0), ncols - 1)
                    if dsm[ia, jb2] > best:
                        best = dsm[ia, jb2]
                        bid = building[ia, jb2]
            rho = facade[bid]
            hh = z - bilinear(ground, i, j)
            fl = (hh % FLOOR_HEIGHT_M) / FLOOR_HEIGHT_M
            along = ((i * ne - j * nno) * posting) % WINDOW_PITCH_M
            if fl > 0.35 and fl < 0.8 and along < 0.55 * WINDOW_PITCH_M and hh > 1.0:
                rho = WINDOW_REFLECTANCE + 0.04 * hash_uniform(bid, int(hh / FLOOR_HEIGHT_M),
                                                                int(along))
        else:
            rho = refl[ii, jj]
        cos_s = ne * sun_e + nno * sun_n + nu * sun_u
        direct = 0.0
        if cos_s > 0.0:
            if not occluded(dsm, zmax_map, i, j, z + 0.05, sun_di, sun_dj, sun_rise, z_max,
                            SHADOW_EPS_M):
                direct = cos_s
        out[r, c] = rho * (direct + sky * (0.6 + 0.4 * nu))


def render_optical(city, reflect, facade, inv_poly, shape, sun_enu, sun_march, *,
                   blur_sigma_px: float, gain_dn: float, read_noise_dn: float, seed: int,
                   bits: int = 11, block=None, zmax_map=None, hit_map: bool = True):
    """Render the pan image (uint16 DN, ``shape``) and the hit map (rows, cols, 3).

    Parameters
    ----------
    city : :class:`~saropt.scene.city.City`.
    reflect, facade : from :func:`reflectance_map`.
    inv_poly : LocalPolynomial (row, col, h) -> DSM (i, j) of the pushbroom model.
    shape : (rows, cols) of the image.
    sun_enu : unit vector towards the sun (east, north, up); sun_march its
        :func:`~saropt.scene.raycast.march_direction`.
    blur_sigma_px, gain_dn, read_noise_dn : camera: MTF blur, DN for unit radiance, read
        noise [DN]; shot noise has variance = DN / 4 (a gain of 4 electrons per DN).
    block : optional (row0, col0, rows, cols) to render a window only (tests).
    zmax_map : :func:`~saropt.scene.raycast.local_max_map` of ``city.dsm`` when the caller
        already has it (computed here otherwise).
    hit_map : False to skip the hit map (None is returned; it is 24 bytes per pixel).
    """
    z_top = float(city.dsm.max()) + 1.0
    z_bot = float(city.dsm.min()) - 1.0
    r0, c0, rows, cols = (0, 0, *shape) if block is None else block
    out = np.zeros((rows, cols), np.float32)
    hit = np.zeros((rows, cols, 3) if hit_map else (1, 1, 3), np.float64)
    if zmax_map is None:
        zmax_map = local_max_map(city.dsm)
    run_chunks(_render_rows, rows, city.dsm, zmax_map, city.ground, reflect, city.building,
               facade, inv_poly.coeffs, inv_poly.offset, inv_poly.scale, z_top, z_bot, cols, r0,
               c0, *sun_march, *(float(x) for x in sun_enu), city.grid.posting_m, SKY_FRACTION,
               z_top, out, hit, hit_map)
    rng = np.random.default_rng([seed, 12])
    img = out
    img *= np.float32(gain_dn)
    if blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma_px)
    del out
    return camera_noise(img, rng, read_noise_dn=read_noise_dn, bits=bits), (hit if hit_map else None)


NOISE_STRIP_ROWS = sizes.NOISE_STRIP_ROWS  # saropt.streaming.sizes


def camera_noise(img, rng, *, read_noise_dn: float, bits: int = 11,
                 strip_rows: int = NOISE_STRIP_ROWS) -> np.ndarray:
    """Shot and read noise, rounding and clipping to ``bits``: radiance [DN] -> uint16 DN.

    The noise is one standard normal per pixel in row-major order from ``rng``, drawn strip
    by strip (the same numbers as one draw over the image: a normal draw keeps no state
    between calls), so the temporaries are a strip's.
    """
    rows = img.shape[0]
    dn = np.empty(img.shape, np.uint16)
    for a, b in strips(rows, strip_rows):
        s = img[a:b]
        noise = rng.standard_normal(s.shape).astype(np.float32)
        v = s + noise * np.sqrt(read_noise_dn ** 2 + np.maximum(s, 0) / 4.0)
        dn[a:b] = np.clip(np.round(v), 1, 2 ** bits - 1).astype(np.uint16)
    return dn
