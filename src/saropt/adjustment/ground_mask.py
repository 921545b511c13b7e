"""SAR pixels where the surface model describes what both sensors see: the pixels the
automatic registration (issue 27) sums over, predicted from the LiDAR.

The optical image resampled into the SAR geometry through a surface model
(:mod:`saropt.adjustment.optical_in_sar`) is right only where a SAR pixel shows one surface
point, seen by both sensors. A SAR pixel p on the surface at ground point X (height h)
fails that when

- **unsettled**: its height found no fixed point on the surface (a facade: the surface
  rises along the pixel's ray faster than the ray);
- **layover**: a higher surface point lies on p's iso-range circle: X + t v_range at height
  h + t for some t >= MIN_RISE_M, with v_range the horizontal displacement of p's ground point per
  metre of height (the SAR model localized at two heights);
- **SAR shadow**: the SAR's line of sight from X meets the surface: X + t v_los at h + t,
  v_los = v_range / |v_range|^2 (the line of sight rises 1 m per tan(incidence) m, the
  iso-range circle per cot(incidence) m, in the same direction);
- **hidden from the optical sensor**: likewise along the optical line of sight (the optical
  model localized at two heights).

The surface is a grid of the highest LiDAR point per cell; a check looks up the grid at the
displaced points, one step per cell along the direction, up to the grid's highest point.
The SAR directions are each pixel's; the optical one is that at the scene centre (it changes
little over a scene of a few km).
"""

from __future__ import annotations

import numpy as np
from pyproj import Transformer

from saropt.adjustment.optical_in_sar import HeightGrid, SarGround
from saropt.epipolar import projection_kwargs

#: cell of the surface grid [m]
CELL_M = 1.0
#: a surface this close to the height checked counts as reaching it [m]
TOL_M = 1.0
#: heights closer than this above the point are its own surface (noise, a gentle slope) [m]
MIN_RISE_M = 2.0
#: empty cells are filled from the highest neighbour within this many cells [-]
FILL_CELLS = 2


def surface_grid(xyz, crs, *, cell_m: float = CELL_M) -> HeightGrid:
    """The highest z per cell of ``cell_m`` [m] of points (N, 3) in a projected ``crs``, as a
    :class:`~saropt.adjustment.optical_in_sar.HeightGrid`; empty cells take the highest
    neighbour within :data:`FILL_CELLS` cells, NaN beyond."""
    from scipy.ndimage import maximum_filter

    xyz = np.asarray(xyz, np.float64)
    x0, y1 = float(xyz[:, 0].min()), float(xyz[:, 1].max())
    col = ((xyz[:, 0] - x0) / cell_m).astype(np.int64)
    row = ((y1 - xyz[:, 1]) / cell_m).astype(np.int64)
    h, w = int(row.max()) + 1, int(col.max()) + 1
    flat = np.full(h * w, -np.inf)
    np.maximum.at(flat, row * w + col, xyz[:, 2])
    grid = flat.reshape(h, w)
    near = maximum_filter(grid, size=2 * FILL_CELLS + 1, mode="constant", cval=-np.inf)
    grid = np.where(np.isfinite(grid), grid, near)
    return HeightGrid(np.where(np.isfinite(grid), grid, np.nan), x0, y1, cell_m, crs)


def _optical_direction(opt_model, ground: SarGround) -> np.ndarray:
    """Horizontal displacement [m per m of height] along the optical line of sight at the
    scene centre (the optical model localized at two heights)."""
    r, c = (s // 2 for s in ground.height.shape)
    fin = np.isfinite(ground.opt_row)
    if not fin[r, c]:
        r, c = (int(v[len(v) // 2]) for v in np.nonzero(fin))
    h = float(ground.height[r, c])
    kw = projection_kwargs(opt_model.localize, True)
    lon, lat = opt_model.localize(np.full(2, ground.opt_row[r, c]),
                                  np.full(2, ground.opt_col[r, c]), np.array([h, h + 1.0]), **kw)
    x, y = Transformer.from_crs(4326, ground.crs, always_xy=True).transform(
        np.asarray(lon), np.asarray(lat))
    return np.array([x[1] - x[0], y[1] - y[0]])


def _reached(surface: HeightGrid, ground: SarGround, vx, vy, rise_m):
    """True where the surface reaches height h + t at X + t (vx, vy) for some t in
    [MIN_RISE_M, rise_m] (steps of one cell along the fastest displacement)."""
    speed = float(np.nanmax(np.hypot(vx, vy)))
    out = np.zeros(ground.height.shape, bool)
    if not speed > 0:
        return out
    dt = surface.cell_m / speed
    for t in np.arange(MIN_RISE_M, rise_m + dt, dt):
        g = surface(ground.x + t * vx, ground.y + t * vy)
        out |= g >= ground.height + t - TOL_M
    return out


def clean_ground(ground: SarGround, surface: HeightGrid, opt_model) -> dict:
    """Per SAR pixel: ``clean`` (bool) where its ground point on ``surface`` (``ground``,
    :func:`saropt.adjustment.optical_in_sar.sar_ground`) is none of the module docstring's
    cases, each case's mask (``unsettled``: no height fixed point, ``layover``,
    ``sar_shadow``, ``optical_hidden``) and their ``shares`` of the SAR pixels."""
    h = ground.height
    rise = float(np.nanmax(surface.grid) - np.nanmin(h)) + TOL_M
    b2 = np.maximum(ground.bx ** 2 + ground.by ** 2, 1e-12)
    v_opt = _optical_direction(opt_model, ground)
    masks = {"unsettled": ~ground.settled,
             "layover": _reached(surface, ground, ground.bx, ground.by, rise),
             "sar_shadow": _reached(surface, ground, ground.bx / b2, ground.by / b2, rise),
             "optical_hidden": _reached(surface, ground, np.full(h.shape, v_opt[0]),
                                        np.full(h.shape, v_opt[1]), rise)}
    clean = np.isfinite(h) & ~np.logical_or.reduce(list(masks.values()))
    shares = {k: float(np.mean(m)) for k, m in masks.items()}
    shares["clean"] = float(np.mean(clean))
    return {"clean": clean, **masks, "shares": shares}
