"""The SAR renderer's per-cell scattering maps, drawn from its own random stream.

:func:`scatterer_maps` gives what :func:`~saropt.scene.sar_render.render_sar`'s kernel
reads besides the city: the sigma0 texture of every DSM cell (an SAR-only fine texture per
material, a per-building factor, a ground-cover field on the ground), the facade factor of
each building, and the point scatterers of the clutter objects of the city at the SAR's date
(:mod:`saropt.scene.epochs`). Nothing here is shared with the optical renderer:
the two images have the scene's geometry, materials and objects in common, never a texture
or a brightness draw. The random fields are drawn whole and in a fixed order; the
element-wise formulas run by row strips (the temporaries are a strip's), and the objects
are kept as sparse rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saropt.streaming import sizes
from saropt.scene.epochs import object_noise
from saropt.scene.terrain import multiscale_noise
from saropt.streaming.windows import strips

#: clutter objects: mean RCS of the object's point scatterer [m^2] and std of its log RCS [-]
#: (the own part of the former 0.8 at rho 0.5)
OBJECT_POINT_RCS = 5.0
OBJECT_LOG_STD = 0.69
#: std of the SAR's own fine log texture per material code [-] (asphalt, pavement, roof
#: tile, gravel roof, metal roof, grass, tree, water, bitumen roof, green roof, soil): roofs
#: rough and cluttered at X band, lawns and water homogeneous. No factor is shared
#: with the optical image: each keeps the SAR's own part of the former shared model (the former std times sqrt(1 - rho^2) of its former correlation rho): the variation
#: the two sensors had in common is now carried by explicit materials (flat-roof finishes,
#: soil), not by a common random field
SAR_TEXTURE_STD = np.array([0.2, 0.24, 0.48, 0.48, 0.48, 0.08, 0.32, 0.04, 0.24, 0.24, 0.32],
                           np.float32)
#: wavelengths [m] and weights of the SAR's own fine texture field
TEXTURE_WAVELENGTHS_M = (2.0, 8.0, 30.0)
TEXTURE_WEIGHTS = (0.5, 0.7, 0.5)
#: std of the log sigma0 factor of each building (roof materials, structures) and of the
#: coarse ground field [-]: what makes the same material look different from roof to roof
#: (the own parts of the former 1.0 and 0.7 at rho 0.85)
BUILDING_LOG_STD = 0.53
GROUND_LOG_STD = 0.37
#: wavelengths of the coarse ground-cover field [m] and weights
COVER_WAVELENGTHS_M = (25.0, 60.0)
COVER_WEIGHTS = (1.0, 0.7)
#: std of the log facade factor of each building [-]
FACADE_LOG_STD = 0.5
#: renderer stream of :func:`~saropt.scene.epochs.object_noise`
OBJECT_STREAM = 2

STRIP_ROWS = sizes.SCATTER_STRIP_ROWS  # saropt.streaming.sizes


def _strips(rows: int, strip_rows: int = STRIP_ROWS):
    for a, b in strips(rows, strip_rows):
        yield slice(a, b)


@dataclass
class Scatterers:
    """Per-cell inputs of the SAR kernel drawn from the SAR's own stream.

    Attributes
    ----------
    texture : (rows, cols) float32 sigma0 factor of each DSM cell [-].
    wall_tex : (n_buildings + 1,) float64 facade factor of each building [-].
    obj_ptr, obj_col, obj_rcs : the clutter objects' point scatterers by DSM row (compressed
        sparse rows): the objects of row i are obj_ptr[i]:obj_ptr[i + 1], at columns
        obj_col (ascending), with float32 RCS obj_rcs [m^2] (a dense map would be 4 bytes
        a cell for a few objects); :meth:`dense_obj_rcs` gives the map.
    rng : the SAR's generator after these draws (speckle and noise come next).
    """

    texture: np.ndarray
    wall_tex: np.ndarray
    obj_ptr: np.ndarray
    obj_col: np.ndarray
    obj_rcs: np.ndarray
    rng: np.random.Generator

    def dense_obj_rcs(self, shape) -> np.ndarray:
        """The object RCS as a (rows, cols) float32 map (0 off the objects' centres)."""
        out = np.zeros(shape, np.float32)
        rows = np.repeat(np.arange(len(self.obj_ptr) - 1), np.diff(self.obj_ptr))
        out[rows, self.obj_col] = self.obj_rcs
        return out


def scatterer_maps(city, *, seed: int, strip_rows: int = STRIP_ROWS) -> Scatterers:
    """The SAR's texture, facade and clutter-object maps (see :func:`render_sar`).

    The random fields are drawn whole and in a fixed order (fine texture, per building,
    ground cover, facades); the element-wise formulas run by strips of ``strip_rows`` DSM
    rows; object RCS only at the objects' centre cells (the only ones read). ``city`` is
    the city at the SAR's date (its ``clutter`` may be None: no objects).
    """
    rng = np.random.default_rng([seed, 21])
    p = city.grid.posting_m
    nb = len(city.buildings) + 1
    rows, cols = city.dsm.shape
    fine = multiscale_noise(rng, city.dsm.shape, [w / p for w in TEXTURE_WAVELENGTHS_M],
                            TEXTURE_WEIGHTS)
    per_building = np.exp(BUILDING_LOG_STD * rng.standard_normal(nb))
    per_building[0] = 1.0
    texture = np.empty(city.dsm.shape, np.float32)
    for sl in _strips(rows, strip_rows):
        t = np.exp(SAR_TEXTURE_STD[city.material[sl]] * fine[sl]).astype(np.float32)
        t *= per_building[city.building[sl]].astype(np.float32)
        texture[sl] = t
    del fine
    cover = multiscale_noise(rng, city.dsm.shape, [w / p for w in COVER_WAVELENGTHS_M],
                             COVER_WEIGHTS)
    for sl in _strips(rows, strip_rows):
        ground = city.building[sl] == 0
        texture[sl][ground] *= np.exp(GROUND_LOG_STD * cover[sl][ground]).astype(np.float32)
    del cover
    if city.clutter is not None:
        centre = np.flatnonzero(city.clutter.centre)  # row-major: by row, then column
        key = city.clutter.key.ravel()[centre]
    else:
        centre, key = np.zeros(0, np.int64), np.zeros(0, np.float32)
    obj = object_noise(key, OBJECT_STREAM)
    obj_rcs = (OBJECT_POINT_RCS * np.exp(OBJECT_LOG_STD * obj - 0.5 * OBJECT_LOG_STD ** 2)
               ).astype(np.float32)
    obj_row, obj_col = np.divmod(centre, cols)
    obj_ptr = np.searchsorted(obj_row, np.arange(rows + 1)).astype(np.int64)
    wall_tex = np.exp(FACADE_LOG_STD * rng.standard_normal(nb))
    return Scatterers(texture, wall_tex, obj_ptr, obj_col.astype(np.int64), obj_rcs, rng)
