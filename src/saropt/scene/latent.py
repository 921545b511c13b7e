"""Shared scene latents: what the SAR and the optical renderer both see (issue 4).

Real SAR-optical pairs of a city share objects, not radiometry: the same chimneys, vents,
dormers, skylights, parked cars and street furniture, the same roofs being brighter or
darker than their neighbours, the same worn lawns and repaired asphalt. This module draws
those latents once, in the city, so that both renderers use them:

- small **clutter objects** (roof objects, cars on asphalt, street furniture on pavement)
  painted into the DSM as boxes (so the SAR sees their walls, local incidence and double
  bounce, the optical their shading and cast shadow) with a per-object brightness latent;
- a **fine field** (1.5-8 m) and a **coarse ground-cover field** (25-60 m), zero mean and
  unit std, and a per-building latent.

Each renderer mixes a latent ``x`` with its own independent draw ``n`` as
``rho * x + sqrt(1 - rho ** 2) * n`` (:func:`mix`), with its own radiometric law, so the
pair shares structure pixel by pixel while the global intensity relation stays weak and
non-monotonic (as on real urban pairs: correlation 0.09-0.25, MI 0.05-0.16 bits).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.scene.terrain import multiscale_noise

log = logging.getLogger(__name__)

#: clutter object kinds in :attr:`SharedLatents.clutter`
NO_OBJECT, ROOF_OBJECT, CAR, FURNITURE = range(4)
#: roof objects (chimneys, vents, dormers, skylights) per square metre of roof [1/m^2]
ROOF_OBJECT_DENSITY = 1.0 / 35.0
#: half size [m] and height above the roof [m] of raised roof objects (min, max)
ROOF_OBJECT_HALF_M = (0.4, 1.0)
ROOF_OBJECT_HEIGHT_M = (0.6, 2.0)
#: share of roof objects that are flush (skylights, roof windows) and their height [m]
FLUSH_FRACTION = 0.35
FLUSH_HEIGHT_M = 0.15
#: parked cars per square metre of asphalt [1/m^2], half sizes [m] and height [m]
CAR_DENSITY = 1.0 / 250.0
CAR_HALF_M = (1.0, 2.2)
CAR_HEIGHT_M = (1.4, 1.7)
#: street furniture (poles, bins, kiosks) per square metre of pavement [1/m^2]
FURNITURE_DENSITY = 1.0 / 400.0
FURNITURE_HALF_M = (0.25, 0.75)
FURNITURE_HEIGHT_M = (0.8, 3.0)
#: wavelengths of the shared fine field and of the coarse ground-cover field [m]
FINE_WAVELENGTHS_M = (3.0, 6.0, 10.0)
FINE_WEIGHTS = (0.8, 0.8, 0.5)
COVER_WAVELENGTHS_M = (25.0, 60.0)
COVER_WEIGHTS = (1.0, 0.7)


@dataclass
class SharedLatents:
    """Latents on the DSM grid shared by both renderers.

    Attributes
    ----------
    fine : (rows, cols) float32 zero-mean unit-std field, 3-10 m features.
    cover : (rows, cols) float32 zero-mean unit-std field, 25-60 m features.
    per_building : (n_buildings + 1,) float64 standard normal latent (index 0 unused).
    clutter : (rows, cols) uint8 object kind (:data:`NO_OBJECT` ...).
    clutter_value : (rows, cols) float32 the object's brightness latent in [-1, 1].
    clutter_centre : (rows, cols) bool, one cell per object (its point scatterer).
    """

    fine: np.ndarray
    cover: np.ndarray
    per_building: np.ndarray
    clutter: np.ndarray
    clutter_value: np.ndarray
    clutter_centre: np.ndarray


def mix(rho: float, shared, independent):
    """rho * shared + sqrt(1 - rho^2) * independent: unit std if both are."""
    return rho * shared + np.sqrt(max(1.0 - rho * rho, 0.0)) * independent


def object_noise(value, stream: int):
    """A unit-std uniform draw per object, independent of its latent ``value`` (a hash of it).

    Constant over each object's cells (they share ``value``); ``stream`` picks the renderer.
    """
    h = np.modf(np.abs(np.asarray(value, np.float64)) * (9973.0 + 7919.0 * stream))[0]
    return np.sqrt(3.0) * (2.0 * h - 1.0)


def empty_latents(shape, n_buildings: int) -> SharedLatents:
    """All-zero latents (a city built without :func:`draw_latents`, e.g. in tests)."""
    z = np.zeros(shape, np.float32)
    return SharedLatents(z, z, np.zeros(n_buildings + 1), np.zeros(shape, np.uint8), z,
                         np.zeros(shape, bool))


def _place(rng, cells, density, area_cell, shape, half_m, height_m, posting):
    """Random boxes on a subset of cells: (i0, i1, j0, j1, height, value) per object."""
    n = int(cells.size * area_cell * density)
    if n == 0:
        return []
    pick = rng.choice(cells, n, replace=False)
    ci, cj = np.unravel_index(pick, shape)
    hu = rng.uniform(*half_m, n) / posting
    hv = rng.uniform(half_m[0], max(half_m[0], 0.6 * half_m[1]), n) / posting
    swap = rng.random(n) < 0.5
    hi_, hj_ = np.where(swap, hv, hu), np.where(swap, hu, hv)
    hh = rng.uniform(*height_m, n)
    val = rng.uniform(-1, 1, n)
    out = []
    for k in range(n):
        a, b = max(int(round(hi_[k])), 0), max(int(round(hj_[k])), 0)
        out.append((max(ci[k] - a, 0), min(ci[k] + a + 1, shape[0]), max(cj[k] - b, 0),
                    min(cj[k] + b + 1, shape[1]), hh[k], val[k], ci[k], cj[k]))
    return out


def draw_latents(rng, dsm, material, building, n_buildings: int, posting_m: float, codes):
    """Draw the shared latents and paint the clutter objects into ``dsm`` (in place).

    codes : dict with the material codes "asphalt", "pavement" of :mod:`saropt.scene.city`.
    Objects are painted on buildings (roof objects: the roof's highest cell in the box plus
    the object height; flush ones barely above it) and on the ground (cars on asphalt,
    furniture on pavement: above the cell's surface); they keep the material and building
    id of the cell underneath.
    """
    shape = dsm.shape
    p = posting_m
    fine = multiscale_noise(rng, shape, [w / p for w in FINE_WAVELENGTHS_M], FINE_WEIGHTS)
    cover = multiscale_noise(rng, shape, [w / p for w in COVER_WAVELENGTHS_M], COVER_WEIGHTS)
    per_building = rng.standard_normal(n_buildings + 1)
    clutter = np.zeros(shape, np.uint8)
    value = np.zeros(shape, np.float32)
    centre = np.zeros(shape, bool)
    flat_b, flat_m = building.ravel(), material.ravel()
    groups = [
        (ROOF_OBJECT, np.flatnonzero(flat_b > 0), ROOF_OBJECT_DENSITY, ROOF_OBJECT_HALF_M,
         ROOF_OBJECT_HEIGHT_M),
        (CAR, np.flatnonzero((flat_b == 0) & (flat_m == codes["asphalt"])), CAR_DENSITY,
         CAR_HALF_M, CAR_HEIGHT_M),
        (FURNITURE, np.flatnonzero((flat_b == 0) & (flat_m == codes["pavement"])),
         FURNITURE_DENSITY, FURNITURE_HALF_M, FURNITURE_HEIGHT_M),
    ]
    count = {}
    for kind, cells, dens, half, height in groups:
        objs = _place(rng, cells, dens, p * p, shape, half, height, p)
        count[kind] = len(objs)
        for i0, i1, j0, j1, hh, val, ci, cj in objs:
            win = dsm[i0:i1, j0:j1]
            if kind == ROOF_OBJECT:
                own = building[i0:i1, j0:j1] == building[ci, cj]
                if rng.random() < FLUSH_FRACTION:
                    hh = FLUSH_HEIGHT_M
            else:
                own = building[i0:i1, j0:j1] == 0
            # the surface under the object: objects do not stack on earlier ones
            free = own & (clutter[i0:i1, j0:j1] == NO_OBJECT)
            if not free.any():
                continue
            top = float(win[free].max()) + hh
            upd = free & (win < top)
            win[upd] = np.float32(top)
            clutter[i0:i1, j0:j1][upd] = kind
            value[i0:i1, j0:j1][upd] = np.float32(val)
            centre[ci, cj] = True
    log.info("shared latents: %d roof objects, %d cars, %d furniture", count[ROOF_OBJECT],
             count[CAR], count[FURNITURE])
    # copy=False: the fields are float32 already (a copy would double them for a moment)
    return SharedLatents(fine.astype(np.float32, copy=False), cover.astype(np.float32, copy=False),
                         per_building, clutter, value, centre)
