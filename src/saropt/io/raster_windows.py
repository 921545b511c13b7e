"""A raster band read by windows: ``reader(r0, r1, c0, c1)`` returns rows r0:r1, columns c0:c1.

The dataset stays open while the reader is (a ``with`` block), with GDAL's block cache
capped at :data:`WINDOW_CACHE_MB`, so reading many small windows (the tie-point
candidates' patches, the corner blocks) costs one open and holds a few decompressed tiles,
not the image.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.raster import rasterio_module, read_raster

log = logging.getLogger(__name__)

WINDOW_CACHE_MB = sizes.WINDOW_CACHE_MB  # saropt.streaming.sizes

__all__ = ["WINDOW_CACHE_MB", "WindowReader", "raster_info"]

#: rasterio band types with no numpy twin, and the numpy type rasterio reads them as:
#: GDAL's CInt16 (the Sentinel-1 SLC measurement GeoTIFF's, "16 bit Signed Integer"
#: complex samples) comes back as complex64 (measured with rasterio 1.4 / GDAL 3.10)
READ_AS = {"complex_int16": "complex64"}


def raster_info(path: str | os.PathLike) -> dict:
    """The ``meta`` dict of :func:`saropt.io.raster.read_raster` without reading the pixels
    (one pixel is read; ``shape`` and ``rpc`` describe the whole raster)."""
    _, meta = read_raster(path, window=(0, 1, 0, 1))
    rasterio = rasterio_module()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(path) as src:
            meta["shape"] = (src.height, src.width)
            meta["transform"] = src.transform
    if meta["rpc"] is not None:
        meta["rpc"].shape = meta["shape"]
    return meta


class WindowReader:
    """Windows of band ``band`` of a raster: ``reader(r0, r1, c0, c1) -> (r1 - r0, c1 - c0)``,
    a :class:`saropt.streaming.readers.Reader` once open.

    ``shape`` (rows, cols) [px] and ``dtype`` are set on entering the ``with`` block;
    ``windows`` counts the reads and ``pixels`` the pixels read.
    """

    def __init__(self, path: str | os.PathLike, band: int = 1, *,
                 cache_mb: int = WINDOW_CACHE_MB):
        self.path = Path(path)
        self.band = int(band)
        self.cache_mb = int(cache_mb)
        self._stack = contextlib.ExitStack()
        self._src = None
        self.windows = self.pixels = 0

    def __enter__(self):  # -> Self (typing.Self needs Python 3.11)
        rasterio = rasterio_module()
        if not self.path.exists():
            raise InputError("raster file not found", path=self.path)
        try:
            self._stack.enter_context(rasterio.Env(GDAL_CACHEMAX=self.cache_mb))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                self._src = self._stack.enter_context(rasterio.open(self.path))
        except Exception as exc:
            self._stack.close()
            raise InputError(f"cannot read raster: {exc}", path=self.path) from exc
        if not 1 <= self.band <= self._src.count:
            self._stack.close()
            raise InputError(f"band {self.band} requested, the file has {self._src.count}",
                             path=self.path, field="band")
        self.shape = (self._src.height, self._src.width)
        band_type = self._src.dtypes[self.band - 1]
        self.dtype = np.dtype(READ_AS.get(band_type, band_type))
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()
        self._src = None
        log.debug("%s: %d windows, %d px read", self.path, self.windows, self.pixels)

    def __call__(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        from rasterio.windows import Window

        r0, r1, c0, c1 = int(r0), int(r1), int(c0), int(c1)
        if self._src is None:
            raise InputError("the reader is not open (use it in a with block)", path=self.path)
        if not (0 <= r0 < r1 <= self.shape[0] and 0 <= c0 < c1 <= self.shape[1]):
            raise InputError(f"window rows {r0}:{r1}, cols {c0}:{c1} is not inside the "
                             f"{self.shape[0]} x {self.shape[1]} raster", path=self.path,
                             field="window")
        try:
            out = self._src.read(self.band, window=Window(c0, r0, c1 - c0, r1 - r0))
        except Exception as exc:
            raise InputError(f"cannot read rows {r0}:{r1}, cols {c0}:{c1}: {exc}",
                             path=self.path) from exc
        self.windows += 1
        self.pixels += out.size
        return out
