"""The SAR renderer's per-cell scattering maps, drawn from its own random stream.

:func:`scatterer_maps` gives what :func:`~saropt.scene.sar_render.render_sar`'s kernel
reads besides the city: the sigma0 texture of every DSM cell (an SAR-only fine texture
mixed with the city's shared fine latent, a per-building factor, a ground-cover field on
the ground), the facade factor of each building, and the point scatterers of the city's
clutter objects. The random fields are drawn whole and in a fixed order; the element-wise
formulas run by row strips (issue 8: the temporaries are a strip's), and the objects are
kept as sparse rows, so a caller can make these maps and then drop the city's latents.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saropt.scene.latent import empty_latents, mix, object_noise
from saropt.scene.radiometry import Radiometry
from saropt.scene.terrain import multiscale_noise

#: shared clutter objects (city latents): mean RCS of the object's point scatterer [m^2] and
#: std of its log RCS [-]
OBJECT_POINT_RCS = 5.0
OBJECT_LOG_STD = 0.8
#: correlation of the SAR's log sigma0 factors with the shared latents [-]: fine texture,
#: per building, ground cover, clutter object brightness
RHO_FINE = 0.6
RHO_BUILDING = 0.85
RHO_COVER = 0.85
RHO_OBJECT = 0.5
#: std of the log sigma0 factor of the shared fine field (city latents) per material code:
#: roof structure, paving and lawn patterns the optical image shows too; water stays
#: homogeneous [-]
SHARED_FINE_LOG_STD = np.array([1.2, 1.2, 1.4, 1.4, 0.8, 0.8, 0.5, 0.0], np.float32)
#: std of the SAR-only fine log texture per material code (roofs rough and cluttered,
#: lawns and water homogeneous) [-]
SAR_TEXTURE_STD = np.array([0.25, 0.3, 0.6, 0.6, 0.6, 0.1, 0.4, 0.05], np.float32)
#: std of the log sigma0 factor of each building (roof materials, structures) and of the
#: coarse ground field [-]: what makes the same material look different from roof to roof
BUILDING_LOG_STD = 1.0
GROUND_LOG_STD = 0.7

#: DSM rows per strip when the per-cell scattering maps are formed [cells]
STRIP_ROWS = 512


def _strips(rows: int, strip_rows: int = STRIP_ROWS):
    for a in range(0, rows, max(int(strip_rows), 1)):
        yield slice(a, min(a + int(strip_rows), rows))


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


def scatterer_maps(city, *, seed: int, radiometry: Radiometry = Radiometry(),
                   strip_rows: int = STRIP_ROWS) -> Scatterers:
    """The SAR's texture, facade and clutter-object maps (see :func:`render_sar`).

    The random fields are drawn whole and in the same order as ever (fine texture, per
    building, ground cover, facades); the element-wise formulas run by strips of
    ``strip_rows`` DSM rows, so the temporaries are a strip's; object RCS only at the
    objects' centre cells (the only ones read).
    """
    rng = np.random.default_rng([seed, 21])
    p = city.grid.posting_m
    nb = len(city.buildings) + 1
    lat = city.latents
    share = 1.0 if lat is not None else 0.0
    if lat is None:
        lat = empty_latents(city.dsm.shape, len(city.buildings))
    rows = city.dsm.shape[0]
    fine_own = multiscale_noise(rng, city.dsm.shape, [2.0 / p, 8.0 / p, 30.0 / p], [0.5, 0.7, 0.5])
    coarse = share * radiometry.shared_coarse
    per_building = np.exp(BUILDING_LOG_STD * mix(coarse * RHO_BUILDING, lat.per_building,
                                                 rng.standard_normal(nb)))
    per_building[0] = 1.0
    texture = np.empty(city.dsm.shape, np.float32)
    for sl in _strips(rows, strip_rows):
        mat = city.material[sl]
        fine = mix(share * RHO_FINE, lat.fine[sl], fine_own[sl])
        t = np.exp(SAR_TEXTURE_STD[mat] * fine
                   + share * radiometry.shared_texture * SHARED_FINE_LOG_STD[mat]
                   * lat.fine[sl]).astype(np.float32)
        t *= per_building[city.building[sl]].astype(np.float32)
        texture[sl] = t
    del fine_own
    cover_own = multiscale_noise(rng, city.dsm.shape, [25.0 / p, 60.0 / p], [1.0, 0.7])
    for sl in _strips(rows, strip_rows):
        ground = city.building[sl] == 0
        cover = mix(coarse * RHO_COVER, lat.cover[sl], cover_own[sl])
        texture[sl][ground] *= np.exp(GROUND_LOG_STD * cover[ground]).astype(np.float32)
    del cover_own
    centre = np.flatnonzero(lat.clutter_centre)  # row-major: by row, then column
    value = lat.clutter_value.ravel()[centre]
    obj = mix(share * RHO_OBJECT, np.sqrt(3.0) * value, object_noise(value, 2))
    obj_rcs = (OBJECT_POINT_RCS * np.exp(OBJECT_LOG_STD * obj - 0.5 * OBJECT_LOG_STD ** 2)
               ).astype(np.float32)
    obj_row, obj_col = np.divmod(centre, city.dsm.shape[1])
    obj_ptr = np.searchsorted(obj_row, np.arange(rows + 1)).astype(np.int64)
    wall_tex = np.exp(0.5 * rng.standard_normal(len(city.buildings) + 1))
    return Scatterers(texture, wall_tex, obj_ptr, obj_col.astype(np.int64), obj_rcs, rng)
