"""The part of a large LAS / LAZ cloud near given ground points, read in one streamed pass.

A LiDAR surface (:class:`saropt.adjustment.surface_heights.PointSurface`) that is only queried along a few
SAR rays needs only the points near those rays: :func:`read_points_near` streams the file
(:func:`saropt.io.las.read_point_chunks`, same CRS and unit rules as
:func:`saropt.io.las.read_points`) and keeps the points within a distance of the query
ground points, so the memory is bounded by the number of rays, not by the area. The
cloud's exact z range (of all points, not only the kept ones) comes with them, since it
sets the height range of the ray search.

The query points depend on that z range (a ray is sampled over it), which is only known
after the pass: the header's z range (widened by :data:`HEADER_Z_TOL_M`) is used for the
query points, and when the streamed range falls outside it (a stale header) the file is
read a second time with the exact range.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import laspy
import numpy as np
import pyproj

from saropt.errors import InputError
from saropt.io.las import (
    DEFAULT_CHUNK_POINTS,
    header_crs,
    linear_units_m,
    read_point_chunks,
)

log = logging.getLogger(__name__)

#: the header's z range is widened by this before the query points are made from it [m]
#: (covers the rounding of header values to the coordinate scale)
HEADER_Z_TOL_M = 0.01


@dataclass(frozen=True)
class NearPoints:
    """Points of a cloud near query points.

    xyz : (n, 3) float64 kept points [m], in file order, bit for bit as
        :func:`saropt.io.las.read_points` returns them; crs : their pyproj.CRS (metre axes);
    z_range : (z_min, z_max) of all points of the file [m]; count : points read;
    distance_m : the distance within which points were kept (the caller's plus half the
        spacing of consecutive query points) [m]; passes : file passes (1, or 2 after a
        stale header).
    """

    xyz: np.ndarray
    crs: pyproj.CRS
    z_range: tuple[float, float]
    count: int
    distance_m: float
    passes: int


def read_points_near(
    path: str | os.PathLike,
    footprint: Callable[[float, float], tuple[np.ndarray, np.ndarray]],
    distance_m: float,
    *,
    crs: pyproj.CRS | str | int | None = None,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
) -> NearPoints:
    """Stream a LAS / LAZ file and keep its points near the ground points of ``footprint``.

    Parameters
    ----------
    path : a .las or .laz file; crs : override of its CRS, as in
        :func:`saropt.io.las.read_points`. Coordinates are converted to metres.
    footprint : callable (z_min, z_max) [m] -> (lon, lat) [deg, WGS84], arrays of shape
        (n_lines, m): n polylines of m ground points each (e.g. SAR rays over that height
        range, :func:`saropt.adjustment.surface_heights.ray_footprint`). Over a wider z range it must cover
        the points it gives over a narrower one.
    distance_m : a point is kept when it lies within this horizontal distance [m] plus
        half the largest spacing of consecutive points of a polyline of at least one
        polyline point (so of every point of the polylines' segments).
    chunk_points : points read at a time.

    Returns
    -------
    NearPoints

    Raises
    ------
    InputError : as :func:`saropt.io.las.read_point_chunks`; a negative distance.
    """
    path = Path(path)
    if not distance_m >= 0:
        raise InputError(f"distance_m must be >= 0, got {distance_m}", field="distance_m")
    out_crs, count, _ = read_point_chunks(path, crs=crs, chunk_points=chunk_points)
    guess = _header_z_range(path, crs)
    z_lo, z_hi = guess[0] - HEADER_Z_TOL_M, guess[1] + HEADER_Z_TOL_M
    xyz, z_range, dist = _near_pass(path, crs, chunk_points, out_crs, footprint(z_lo, z_hi),
                                    distance_m)
    passes = 1
    if z_range[0] < z_lo or z_range[1] > z_hi:
        log.warning("%s: header z range %.3f..%.3f m, points %.3f..%.3f m; reading again",
                    path, guess[0], guess[1], *z_range)
        xyz, z_range, dist = _near_pass(path, crs, chunk_points, out_crs,
                                        footprint(*z_range), distance_m)
        passes = 2
    log.info("%s: kept %d of %d points within %.2f m of the query points", path, len(xyz),
             count, dist)
    return NearPoints(xyz, out_crs, z_range, count, dist, passes)


def _header_z_range(path: Path, crs) -> tuple[float, float]:
    """The z range the header declares, in metres (unit rules of read_points)."""
    with laspy.open(path) as reader:
        header = reader.header
    _, v = linear_units_m(header_crs(header, crs, path))
    z = sorted((float(header.mins[2]) * v, float(header.maxs[2]) * v))
    return z[0], z[1]


def _near_pass(path, crs, chunk_points, out_crs, lonlat, distance_m):
    """One pass: (kept points, exact z range of all points, distance used)."""
    from scipy.spatial import cKDTree

    lon, lat = (np.atleast_2d(np.asarray(a, float)) for a in lonlat)
    to = pyproj.Transformer.from_crs(4326, out_crs, always_xy=True)
    qx, qy = (np.asarray(a, float).reshape(lon.shape) for a in to.transform(lon, lat))
    gap = np.hypot(np.diff(qx, axis=1), np.diff(qy, axis=1))
    gap = gap[np.isfinite(gap)]  # a ground point the model could not give
    dist = float(distance_m) + (0.5 * float(np.max(gap)) if gap.size else 0.0)
    q = np.column_stack([qx.ravel(), qy.ravel()])
    q = q[np.all(np.isfinite(q), axis=1)]
    cells = _CellSet(q, dist)
    tree = cKDTree(q) if len(q) else None
    parts, z_min, z_max = [], np.inf, -np.inf
    _, _, chunks = read_point_chunks(path, crs=crs, chunk_points=chunk_points)
    for xyz in chunks:
        if len(xyz) == 0:
            continue
        z_min, z_max = min(z_min, float(xyz[:, 2].min())), max(z_max, float(xyz[:, 2].max()))
        if tree is None:
            continue
        sel = np.flatnonzero(cells.contains(xyz[:, 0], xyz[:, 1]))
        if sel.size:
            d, _ = tree.query(xyz[sel, :2], k=1, distance_upper_bound=dist)
            sel = sel[d <= dist]
        parts.append(xyz[sel])
    if not np.isfinite(z_min):
        raise InputError("the point cloud holds no points", path=path)
    kept = np.concatenate(parts) if parts else np.zeros((0, 3))
    return kept, (z_min, z_max), dist


class _CellSet:
    """Square cells of side ``dist`` holding or next to a query point: every point within
    ``dist`` of a query point lies in one of them (a cheap first filter of a chunk)."""

    def __init__(self, q: np.ndarray, dist: float):
        self.size = max(float(dist), 1e-3)
        if len(q) == 0:
            self.keys = np.zeros(0, np.int64)
            return
        ij = np.floor(q / self.size).astype(np.int64)
        self.lo = ij.min(axis=0) - 1
        self.n = ij.max(axis=0) - self.lo + 2  # cells per axis, one spare on each side
        near = (ij[:, None, :] + np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
                ).reshape(-1, 2)
        self.keys = np.unique(self._key(near - self.lo))

    def _key(self, ij: np.ndarray) -> np.ndarray:
        return ij[:, 0] * self.n[1] + ij[:, 1]

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(n,) bool: the points (x, y) [m] lie in a cell of the set."""
        if self.keys.size == 0:
            return np.zeros(x.shape, bool)
        ij = np.floor(np.column_stack([x, y]) / self.size).astype(np.int64) - self.lo
        inside = np.all((ij >= 0) & (ij < self.n), axis=1)
        out = np.zeros(x.shape, bool)
        k = self._key(ij[inside])
        pos = np.minimum(np.searchsorted(self.keys, k), self.keys.size - 1)
        out[inside] = self.keys[pos] == k
        return out
