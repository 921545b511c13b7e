"""A DSM gridded from a point stream without holding the points: binned on disk by block.

One pass over the cloud (:meth:`DSMBlockBins.add`, chunk by chunk) appends each point's
grid cell and height to the raw file of its block of ``block_px`` x ``block_px`` DSM cells;
:meth:`DSMBlockBins.write_geotiff` then reduces one block at a time
(:func:`saropt.reconstruction.dsm.block_values`) and writes it as a window of the GeoTIFF, which
has the blocks of :func:`saropt.io.raster.write_raster` (tiled, deflate): written in
row-major block order, the file is byte for byte the one ``write_raster`` writes for the
whole array (tests/tiling/test_chunked_merges.py). Memory: one block's points and cells. The
folder is the caller's (a temporary one, removed with the job); the block files are kept by
the one scratch-bin store, :class:`saropt.io.scratch_bins.ScratchBins`.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
from saropt.reconstruction.dsm import DSMGrid, block_values, block_windows
from saropt.errors import InputError
from saropt.io.atomic import atomic_path
from saropt.io.raster import GTIFF_OPTIONS, TILE_SIZE
from saropt.io.scratch_bins import ScratchBins

log = logging.getLogger(__name__)

WRITE_CACHE_MB = sizes.DSM_WRITE_CACHE_MB  # saropt.streaming.sizes
#: one binned point: its grid cell and height [m]
RECORD = np.dtype([("row", "<i4"), ("col", "<i4"), ("z", "<f8")])


class DSMBlockBins:
    """Heights binned by DSM block under ``folder``.

    Parameters
    ----------
    folder : an existing folder owned by the caller.
    grid : the DSM grid (:meth:`saropt.reconstruction.dsm.DSMGrid.around` of the whole cloud).
    block_px : block side [cells]; the GeoTIFF's block size keeps the written file the
        one write_raster writes.
    """

    def __init__(self, folder: str | os.PathLike, grid: DSMGrid, block_px: int = TILE_SIZE):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise InputError("bin folder does not exist", path=self.folder)
        if block_px < 1:
            raise InputError(f"block size must be >= 1 cell, got {block_px}", field="block_px")
        self.grid, self.block_px = grid, int(block_px)
        self._bins = ScratchBins(self.folder, prefix="dsm_block", suffix="bin", dtype=RECORD)
        self.counts = self._bins.counts

    @property
    def count(self) -> int:
        """Points binned."""
        return self._bins.count

    def add(self, xyz: np.ndarray) -> None:
        """Append (n, 3) points [m] to their blocks; each must fall inside the grid."""
        a = np.asarray(xyz, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"expected an (N, 3) array of x, y, z, got shape {a.shape}", field="xyz")
        if len(a) == 0:
            return
        row, col = self.grid.cells(a[:, 0], a[:, 1])
        g = self.grid
        if row.min() < 0 or row.max() >= g.rows or col.min() < 0 or col.max() >= g.cols:
            raise InputError(f"points outside the DSM grid {g}", field="xyz")
        rec = np.empty(len(a), dtype=RECORD)
        rec["row"], rec["col"], rec["z"] = row, col, a[:, 2]
        self._bins.append(row // self.block_px, col // self.block_px, rec)

    def load(self, key: tuple[int, int]) -> np.ndarray:
        """The records (:data:`RECORD`) of block ``key`` (empty if none)."""
        return self._bins.load(key)

    def write_geotiff(self, path: str | os.PathLike, *, crs, nodata: float, tags=None,
                      statistic: str = "median", dtype=np.float32) -> int:
        """Write the DSM (``statistic`` of each cell's heights, ``nodata`` in empty cells)
        as a GeoTIFF, block by block, atomically. Returns the number of non-empty cells."""
        import rasterio
        from affine import Affine
        from rasterio.windows import Window

        g, path = self.grid, Path(path)
        profile = {"driver": "GTiff", "height": g.rows, "width": g.cols, "count": 1,
                   "dtype": np.dtype(dtype).name, **GTIFF_OPTIONS,
                   "crs": rasterio.crs.CRS.from_user_input(crs),
                   "transform": Affine.from_gdal(*g.transform), "nodata": nodata}
        valid = 0
        try:
            env = rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, GDAL_CACHEMAX=WRITE_CACHE_MB)
            with atomic_path(path) as tmp, env, rasterio.open(tmp, "w", **profile) as dst:
                for win in block_windows(g, self.block_px):
                    rec = self.load((win[0] // self.block_px, win[2] // self.block_px))
                    vals = block_values(win, rec["row"], rec["col"], rec["z"], statistic)
                    finite = np.isfinite(vals)
                    valid += int(finite.sum())
                    vals[~finite] = nodata
                    dst.write(vals.astype(dtype)[None],
                              window=Window(win[2], win[0], win[3] - win[2], win[1] - win[0]))
                if tags:
                    dst.update_tags(**{str(k): str(v) for k, v in tags.items()})
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"cannot write raster: {exc}", path=path) from exc
        log.info("DSM %d x %d cells, %d with points, from %d binned points", g.rows, g.cols, valid,
                 self.count)
        return valid
