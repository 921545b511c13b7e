"""Rasters read and written by strips of whole rows, so that a job holds one strip at a time.

:class:`RowReader` reads rows ``r0:r1`` (all columns) of one band; :class:`RowWriter` writes a
GeoTIFF row strip by row strip with the creation options of :func:`saropt.io.raster.write_raster`
(tiled, deflate) and sets its tags and RPCs last, as ``write_raster`` does. It hands GDAL
whole GeoTIFF tile rows (:data:`saropt.io.raster.TILE_SIZE`), which fill the tiles in the
order ``write_raster`` writes them: measured, the files are then byte-identical (and not
when strips of other heights go to GDAL directly: the tiles are reordered). The output is written to a temporary file and renamed only when the writer closes without error
(:func:`saropt.io.atomic.atomic_path`).

GDAL keeps every block it reads or writes in its block cache (by default 5 % of the
machine's memory), which would hold the whole image after a pass; both classes cap it at
:data:`STRIP_CACHE_MB` while they are open.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import warnings
from pathlib import Path
from typing import Literal

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.atomic import atomic_path
from saropt.io.raster import GTIFF_OPTIONS, TILE_SIZE, rasterio_module
from saropt.io.raster_windows import WindowReader, raster_info

log = logging.getLogger(__name__)

STRIP_CACHE_MB = sizes.STRIP_CACHE_MB  # saropt.streaming.sizes

__all__ = ["STRIP_CACHE_MB", "TILE_SIZE", "RowReader", "RowWriter", "raster_info"]


class RowReader(WindowReader):
    """Rows of band ``band`` of a raster, all columns: ``reader(r0, r1) -> (r1 - r0, cols)``
    (a :class:`saropt.io.raster_windows.WindowReader` with the strip cache)."""

    def __init__(self, path: str | os.PathLike, band: int = 1):
        super().__init__(path, band, cache_mb=STRIP_CACHE_MB)

    def __call__(self, r0: int, r1: int) -> np.ndarray:  # type: ignore[override]  # rows only, by design
        r0, r1 = int(r0), int(r1)
        if self._src is not None and not 0 <= r0 < r1 <= self.shape[0]:
            raise InputError(f"rows {r0}:{r1} are not inside the {self.shape[0]} rows of the raster",
                             path=self.path, field="window")
        return super().__call__(r0, r1, 0, self.shape[1] if self._src is not None else 1)


class RowWriter:
    """A single-band GeoTIFF written strip by strip: ``writer(r0, rows)``, rows in order.

    Strips of any height are gathered into whole tile rows (:data:`TILE_SIZE` rows, one
    buffer of that many image rows), and each tile row goes to GDAL once it is full, so the
    file is byte-identical to :func:`saropt.io.raster.write_raster`'s whatever the strips.

    Parameters
    ----------
    path : destination (.tif); written only when the ``with`` block ends without error.
    shape : (rows, cols) of the whole raster [px].
    dtype : pixel type of the file; strips are cast to it.
    rpc, tags, crs, transform, nodata : as :func:`saropt.io.raster.write_raster`.
    """

    def __init__(self, path, shape, dtype, *, rpc=None, tags=None, crs=None, transform=None,
                 nodata=None):
        self.path = Path(path)
        self.shape = (int(shape[0]), int(shape[1]))
        self.dtype = np.dtype(dtype)
        if self.dtype == np.bool_:
            self.dtype = np.dtype(np.uint8)
        if rpc is not None and not hasattr(rpc, "to_gdal_metadata") and hasattr(rpc, "to_rpc"):
            rpc = rpc.to_rpc()
        self.rpc, self.tags = rpc, tags
        self.crs, self.transform, self.nodata = crs, transform, nodata
        self._stack = contextlib.ExitStack()
        self._dst = None
        self._rows_written = 0
        self._buf: np.ndarray | None = None  # the tile row being filled

    def __enter__(self):  # -> Self (typing.Self needs Python 3.11)
        rasterio = rasterio_module()
        from affine import Affine

        profile = {"driver": "GTiff", "height": self.shape[0], "width": self.shape[1],
                   "count": 1, "dtype": self.dtype.name, **GTIFF_OPTIONS}
        if self.crs is not None:
            profile["crs"] = rasterio.crs.CRS.from_user_input(self.crs)
        if self.transform is not None:
            t = self.transform
            profile["transform"] = t if isinstance(t, Affine) else Affine.from_gdal(*t)
        if self.nodata is not None:
            profile["nodata"] = self.nodata
        try:
            tmp = self._stack.enter_context(atomic_path(self.path))
            self._stack.enter_context(rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True,
                                                   GDAL_CACHEMAX=STRIP_CACHE_MB))
            self._stack.enter_context(warnings.catch_warnings())
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            self._dst = self._stack.enter_context(rasterio.open(tmp, "w", **profile))
        except Exception as exc:
            self._stack.close()
            raise InputError(f"cannot write raster: {exc}", path=self.path) from exc
        return self

    def __call__(self, r0: int, rows: np.ndarray) -> None:
        """Write ``rows`` ((n, cols)) at row ``r0``: the rows must follow the last ones written."""
        arr = np.asarray(rows)
        if arr.ndim != 2 or arr.shape[1] != self.shape[1] or int(r0) != self._rows_written \
                or arr.shape[0] > self.shape[0] - int(r0):
            raise InputError(f"a strip of shape {arr.shape} at row {r0} does not fit the "
                             f"{self.shape[0]} x {self.shape[1]} raster after its first "
                             f"{self._rows_written} rows", path=self.path, field="window")
        if self._buf is None:
            self._buf = np.empty((min(TILE_SIZE, self.shape[0]), self.shape[1]), self.dtype)
        done = 0
        while done < arr.shape[0]:  # fill the tile row, write it when full (or the last one)
            row = self._rows_written
            t0 = row - row % TILE_SIZE
            t1 = min(t0 + TILE_SIZE, self.shape[0])
            n = min(t1 - row, arr.shape[0] - done)
            self._buf[row - t0:row - t0 + n] = arr[done:done + n]
            done += n
            self._rows_written += n
            if self._rows_written == t1:
                self._write(t0, self._buf[:t1 - t0])

    def _write(self, r0: int, rows: np.ndarray) -> None:
        from rasterio.windows import Window

        try:
            self._dst.write(rows, 1, window=Window(0, int(r0), self.shape[1], rows.shape[0]))
        except Exception as exc:
            raise InputError(f"cannot write rows {r0}:{r0 + rows.shape[0]}: {exc}",
                             path=self.path) from exc

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        try:
            if exc_type is None:
                if self._rows_written < self.shape[0]:
                    raise InputError(f"only {self._rows_written} of {self.shape[0]} rows were "
                                     "written", path=self.path, field="rows")
                if self.tags:
                    self._dst.update_tags(**{str(k): str(v) for k, v in self.tags.items()})
                if self.rpc is not None:
                    self._dst.update_tags(ns="RPC", **self.rpc.to_gdal_metadata())
        except BaseException:
            self._stack.__exit__(*sys.exc_info())
            raise
        # closes the dataset, then renames (or, after an error, removes) the temporary file
        self._stack.__exit__(exc_type, exc, tb)
        self._dst = self._buf = None
        return False
