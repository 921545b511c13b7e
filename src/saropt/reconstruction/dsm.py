"""The DSM of :func:`saropt.reconstruction.points.grid_dsm`, made block by block.

``grid_dsm`` needs all points at once: its origin and shape come from the points' extent,
and each cell's median from the points that fall in it. For clouds too large to hold, the
same grid is fixed from the cloud's bounds alone (:meth:`DSMGrid.around`, exactly the
origin and shape ``grid_dsm`` computes, see there), each point's cell is computed with
``grid_dsm``'s arithmetic on the whole grid's origin (:meth:`DSMGrid.cells`), and the cells
of one block are reduced by :func:`cell_statistic`, the code ``grid_dsm`` itself runs. A
cell's median depends only on the heights that fall in it, not on their order, so a DSM
made block by block equals ``grid_dsm``'s bit for bit (tests/tiling/test_chunked_merges.py).
Binning the points on disk is :mod:`saropt.io.dsm_bins`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saropt.errors import InputError
from saropt.streaming.windows import blocks

#: statistics a DSM cell can take of its points' heights
STATISTICS = ("median", "max", "mean")


@dataclass(frozen=True)
class DSMGrid:
    """A north-up DSM grid.

    x0, y0 : x of the left edge and y of the top edge [m, CRS units].
    resolution_m : cell size [m].
    rows, cols : shape.
    """

    x0: float
    y0: float
    resolution_m: float
    rows: int
    cols: int

    @classmethod
    def around(cls, mins, maxs, resolution_m: float) -> DSMGrid:
        """The grid ``grid_dsm(xyz, resolution_m)`` makes, from the points' bounds only.

        ``mins``, ``maxs``: exact (3,) minimum and maximum of x, y, z over the points [m].
        The origin is ``grid_dsm``'s expression on the extreme coordinates. The shape is
        the row and column of the extreme points: ``floor((y0 - y) / res)`` is monotone in
        y (IEEE subtraction and division round monotonically, floor is monotone), so its
        largest value over the points is the one of the smallest y; likewise for x.
        """
        if not resolution_m > 0:
            raise InputError(f"resolution must be > 0 m, got {resolution_m}", field="resolution_m")
        lo, hi = np.asarray(mins, dtype=np.float64), np.asarray(maxs, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & np.isfinite(hi)):
            raise InputError(f"expected finite (3,) bounds of a non-empty cloud, got {lo} .. {hi}",
                             field="xyz")
        res = float(resolution_m)
        x0 = float(np.floor(lo[0] / res) * res)
        y0 = float(np.ceil(hi[1] / res) * res)
        rows = int(np.floor((np.float64(y0) - lo[1]) / res)) + 1
        cols = int(np.floor((hi[0] - np.float64(x0)) / res)) + 1
        return cls(x0, y0, res, rows, cols)

    @property
    def transform(self) -> tuple[float, float, float, float, float, float]:
        """GDAL-order geotransform (x_left, res, 0, y_top, 0, -res), as grid_dsm returns."""
        return (self.x0, self.resolution_m, 0.0, self.y0, 0.0, -self.resolution_m)

    def cells(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) int64 of the cells of points (x, y) [m], grid_dsm's arithmetic."""
        res = self.resolution_m
        col = np.floor((np.asarray(x, dtype=np.float64) - self.x0) / res).astype(np.int64)
        row = np.floor((self.y0 - np.asarray(y, dtype=np.float64)) / res).astype(np.int64)
        return row, col


def cell_statistic(cell: np.ndarray, z: np.ndarray, n_cells: int,
                   statistic: str = "median") -> np.ndarray:
    """(n_cells,) float64: the statistic of the heights ``z`` [m] of each cell, NaN where
    a cell has none. ``cell``: (N,) int64 cell index in [0, n_cells) of each height.

    The median of a cell is the mean of the two middle values of its sorted heights (the
    value itself for an odd count).
    """
    if statistic not in STATISTICS:
        raise InputError(f"statistic must be median, max or mean, got {statistic!r}",
                         field="statistic")
    out = np.full(n_cells, np.nan)
    if cell.size == 0:
        return out
    if statistic == "mean":
        s = np.bincount(cell, weights=z, minlength=n_cells)
        c = np.bincount(cell, minlength=n_cells)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(c > 0, s / np.maximum(c, 1), np.nan)
    order = np.lexsort((z, cell))
    cs, zs = cell[order], z[order]
    starts = np.flatnonzero(np.r_[True, cs[1:] != cs[:-1]])
    ends = np.r_[starts[1:], cs.size]
    if statistic == "max":
        val = zs[ends - 1]
    else:  # median of each sorted run
        lo = starts + (ends - starts - 1) // 2
        hi = starts + (ends - starts) // 2
        val = 0.5 * (zs[lo] + zs[hi])
    out[cs[starts]] = val
    return out


def block_windows(grid: DSMGrid, block_px: int):
    """(row0, row1, col0, col1) of the blocks of ``block_px`` x ``block_px`` cells that
    cover the grid, row-major (the last row and column of blocks may be smaller)."""
    if block_px < 1:
        raise InputError(f"block size must be >= 1 cell, got {block_px}", field="block_px")
    yield from blocks((grid.rows, grid.cols), block_px)


def block_values(window, row: np.ndarray, col: np.ndarray, z: np.ndarray,
                 statistic: str = "median") -> np.ndarray:
    """(rows, cols) float64 DSM of one block ``window`` (row0, row1, col0, col1) from the
    points that fall in it: their grid (row, col) (:meth:`DSMGrid.cells`) and heights [m]."""
    r0, r1, c0, c1 = window
    row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
    if row.size and (row.min() < r0 or row.max() >= r1 or col.min() < c0 or col.max() >= c1):
        raise InputError(f"points outside the block {window}", field="xyz")
    h, w = r1 - r0, c1 - c0
    cell = (row - r0) * w + (col - c0)
    return cell_statistic(cell, np.asarray(z, dtype=np.float64), h * w, statistic).reshape(h, w)
