"""Heights of SAR pixels on a reference surface (LiDAR points or a DEM) along their rays.

A SAR pixel seen from the sensor is a locus: localized at every height it moves across the
ground (the "ray"). Where it meets a reference surface gives the pixel's height, several
times in layover. Used for tie and check points (paper 3.4: check-point heights from the
LiDAR) and for the automatic tie points' height hypotheses (:mod:`saropt.adjustment.tiepoints.match`).
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.epipolar import projection_kwargs

log = logging.getLogger(__name__)

#: default height step of the ray-surface search [m]
RAY_STEP_M = 0.25
#: |dz/dh| of the surface along the ray above which a root is an edge crossing [-]
EDGE_SLOPE = 0.5
#: an edge-crossing root this close to a smooth-surface root is dropped [m]
EDGE_MERGE_M = 2.0
#: a grid height within this of the surface counts as a touching root [m]
TOUCH_TOL_M = 0.5
#: neighbours of a LiDAR surface query [-], and the farthest one used [m]
SURFACE_K = 4
SURFACE_RADIUS_M = 1.5


class PointSurface:
    """Surface height of a point cloud (LiDAR): median z of the k nearest points.

    Parameters
    ----------
    xyz : (N, 3) coordinates [m] in ``crs`` (a projected CRS in metres, e.g. UTM), z above
        the WGS84 ellipsoid. It may be only the part of a cloud near the places that will be
        queried (:func:`saropt.io.las_subset.read_points_near`): a query only sees points
        within ``radius_m``.
    crs : anything pyproj.CRS accepts.
    k : neighbours per query; radius_m: farther neighbours are ignored (NaN if none).
    z_range : (z_min, z_max) [m] of the whole cloud, when ``xyz`` is a part of it; default
        the range of ``xyz``.
    """

    def __init__(self, xyz, crs, *, k: int = SURFACE_K, radius_m: float = SURFACE_RADIUS_M,
                 z_range=None):
        from pyproj import Transformer
        from scipy.spatial import cKDTree

        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        self._tree = cKDTree(xyz[:, :2])
        self._z = xyz[:, 2]
        self._to = Transformer.from_crs(4326, crs, always_xy=True)
        self.k, self.radius_m = int(k), float(radius_m)
        if z_range is None:
            z_range = (np.min(self._z), np.max(self._z))
        self.z_range = (float(z_range[0]), float(z_range[1]))

    def __call__(self, lon, lat):
        lon, lat = np.broadcast_arrays(np.asarray(lon, float), np.asarray(lat, float))
        out = np.full(lon.size, np.nan)
        if self._z.size == 0:
            return out.reshape(lon.shape)
        x, y = self._to.transform(lon.ravel(), lat.ravel())
        d, i = self._tree.query(np.column_stack([x, y]), k=self.k,
                                distance_upper_bound=self.radius_m)
        d, i = d.reshape(-1, self.k), i.reshape(-1, self.k)
        z = np.where(np.isfinite(d), self._z[np.minimum(i, self._z.size - 1)], np.nan)
        some = np.any(np.isfinite(z), axis=1)
        if some.any():
            out[some] = np.nanmedian(z[some], axis=1)
        return out.reshape(lon.shape)


def ray_footprint(sar_model, rows, cols, h_range, *, step_m=RAY_STEP_M):
    """Ground points of SAR pixels' rays over a height range: where a surface is queried.

    The same heights as :func:`ray_surface_heights` with the same ``h_range`` and
    ``step_m`` searches, so a surface built only from the points near these ground points
    (within its query radius plus half the spacing of consecutive ones) answers every query
    of that search as the whole cloud does.

    Parameters
    ----------
    sar_model : SensorModel of the SAR image.
    rows, cols : (n,) SAR pixels [px].
    h_range : (h_min, h_max) [m]; step_m : height step [m].

    Returns
    -------
    lon, lat : (n, m) [deg], one row per pixel, ordered by height (m heights).
    """
    rows, cols = np.ravel(rows).astype(float), np.ravel(cols).astype(float)
    grid = np.arange(h_range[0], h_range[1] + 0.5 * step_m, step_m)
    rr, cc, hh = np.broadcast_arrays(rows[:, None], cols[:, None], grid[None, :])
    lon, lat = sar_model.localize(rr, cc, hh, **projection_kwargs(sar_model.localize, True))
    return np.asarray(lon, float).reshape(rr.shape), np.asarray(lat, float).reshape(rr.shape)


def ray_surface_heights(sar_model, rows, cols, surface, h_range, *, step_m=RAY_STEP_M,
                        hint=None):
    """Height where each SAR pixel's ray meets a surface: roots of h - z(localize(h)).

    Parameters
    ----------
    sar_model : SensorModel of the SAR image.
    rows, cols : (n,) SAR pixels [px].
    surface : callable (lon, lat) -> height [m above the ellipsoid] (NaN where unknown),
        e.g. :class:`PointSurface` or a bilinear DEM sampler.
    h_range : (h_min, h_max) [m] searched, in ``step_m`` steps.
    hint : (n,) heights [m] (e.g. from triangulation); the root nearest to it is chosen.
        Without it, the highest root (the surface first met from above).

    Returns
    -------
    heights : (n,) [m], NaN where the ray meets no surface.
    roots : list of n arrays of the roots found (layover gives several); a root where the
        ray crosses a step edge of the surface (|dz/dh| > :data:`EDGE_SLOPE`, or only
        touches it) is dropped when a root on smooth surface lies within
        :data:`EDGE_MERGE_M`.
    """
    rows, cols = np.ravel(rows).astype(float), np.ravel(cols).astype(float)
    grid = np.arange(h_range[0], h_range[1] + 0.5 * step_m, step_m)
    rr, cc, hh = np.broadcast_arrays(rows[:, None], cols[:, None], grid[None, :])
    lon, lat = sar_model.localize(rr, cc, hh, **projection_kwargs(sar_model.localize, True))
    f = hh - surface(lon, lat)
    roots = []
    for i in range(rows.size):
        fi = f[i]
        ok = np.isfinite(fi[:-1]) & np.isfinite(fi[1:])
        k = np.flatnonzero(ok & (np.sign(fi[:-1]) != np.sign(fi[1:])))
        t = fi[k] / (fi[k] - fi[k + 1])
        r: list[float] = []
        smooth: list[bool] = []
        # the surface's own change along the ray at the crossing, dz/dh = 1 - df/dh: small
        # on a roof or the ground, large where the ray crosses a step edge
        dz_dh = 1.0 - (fi[k + 1] - fi[k]) / step_m
        for x, sl in zip(grid[k] + t * step_m, dz_dh):  # a node root shows up twice
            if not any(abs(x - y) < 0.5 * step_m for y in r):
                r.append(float(x))
                smooth.append(bool(abs(sl) <= EDGE_SLOPE))
        # touching roots (a ray grazing a step edge): local minima of |f| near zero
        a = np.abs(fi)
        m = np.flatnonzero((a[1:-1] <= a[:-2]) & (a[1:-1] <= a[2:]) & (a[1:-1] < TOUCH_TOL_M))
        for j in m:
            if not any(abs(grid[j + 1] - x) < 2 * step_m for x in r):
                r.append(float(grid[j + 1]))
                smooth.append(False)
        r_arr, sm = np.asarray(r, dtype=float), np.asarray(smooth, dtype=bool)
        # an edge crossing next to a root on the smooth surface beside it is the same
        # surface seen through the blurred edge: keep only the smooth one
        near = np.array([np.any(sm & (np.abs(r_arr - x) < EDGE_MERGE_M)) for x in r_arr],
                        dtype=bool)
        roots.append(np.sort(r_arr[sm | ~near]))
    heights = np.full(rows.size, np.nan)
    for i, r in enumerate(roots):
        if r.size:
            if hint is not None and np.isfinite(hint[i]):
                heights[i] = r[np.argmin(np.abs(r - hint[i]))]
            else:
                heights[i] = r[-1]
    return heights, roots


def point_heights(sar_model, opt_model, sar_row, sar_col, opt_row, opt_col, *,
                  mean_height_m: float, surface=None, h_range=None, given=None,
                  max_hint_diff_m: float | None = None):
    """Height of each SAR-optical point pair [m above the ellipsoid].

    Order of precedence: ``given`` (e.g. a ``height_m`` column; NaN = not given); else,
    with a ``surface``, the ray-surface root (:func:`ray_surface_heights`) nearest to the
    height triangulated from the two image points (so the right one of several layover
    roots is taken); else, and where the ray meets no surface, ``mean_height_m``. With
    ``max_hint_diff_m``, a surface root farther than that from the triangulated height is
    not trusted: the point gets NaN and source 'unresolved' (near walls the ray can meet
    only the wrong side of an edge).

    Returns
    -------
    heights : (n,) [m]; source : (n,) str array, 'given', 'surface', 'mean' or 'unresolved'.
    """
    from saropt.triangulate import triangulate

    n = np.size(sar_row)
    h = np.full(n, float(mean_height_m))
    src = np.full(n, "mean", dtype=object)
    if surface is not None and n:
        _, _, h_tri, _ = triangulate([sar_model, opt_model], [sar_row, opt_row],
                                     [sar_col, opt_col], h0=mean_height_m)
        hs, _ = ray_surface_heights(sar_model, sar_row, sar_col, surface, h_range,
                                    hint=np.asarray(h_tri))
        ok = np.isfinite(hs)
        h[ok], src[ok] = hs[ok], "surface"
        if max_hint_diff_m is not None:
            far = ok & ~(np.abs(hs - np.asarray(h_tri)) <= max_hint_diff_m)
            h[far], src[far] = np.nan, "unresolved"
    if given is not None:
        g = np.asarray(given, dtype=float)
        ok = np.isfinite(g)
        h[ok], src[ok] = g[ok], "given"
    log.info("point heights: %s", {k: int(np.sum(src == k)) for k in ("given", "surface",
                                                                      "mean", "unresolved")})
    return h, src.astype(str)
