"""A DEM sampled by windows: only the posts each call needs are read (a truth DSM much
larger than one chunk of points)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
import pyproj

log = logging.getLogger(__name__)


WINDOW_CACHE_MB = sizes.DEM_WINDOW_CACHE_MB  # saropt.streaming.sizes


class WindowedDEMSampler:
    """``sample_dem(read_dem(path), lon, lat)`` that reads only the DEM posts each call needs.

    For a truth DSM much larger than one chunk of points (height_map_summary calls it per
    chunk): the fractional post indices come from the whole file's transform, exactly as
    :func:`saropt.io.dem.sample_dem` computes them, and only the four neighbouring posts are
    gathered from a window read around the call's points, so the samples are the same to
    the last bit. Only a GeoTIFF with ellipsoidal heights is read by windows; any other
    DEM (EGM96 heights, .hgt, no CRS) is read whole with read_dem, as before. Use as a
    context manager (it keeps the file open).
    """

    def __init__(self, path):
        import rasterio

        from saropt.io import dem as dem_io

        self.path, self._src, self._whole = Path(path), None, None
        self._env = rasterio.Env(GDAL_CACHEMAX=WINDOW_CACHE_MB)  # else GDAL keeps every block read
        self._env.__enter__()
        src = rasterio.open(self.path)
        datum = None
        if src.crs is not None and src.driver == "GTiff":
            tags = {k.upper(): v for k, v in src.tags().items()}
            datum, horizontal = dem_io.file_vertical_datum(pyproj.CRS.from_wkt(src.crs.to_wkt()), src.driver, tags,
                                                       None, self.path)
        if datum != dem_io.ELLIPSOID:
            src.close()
            self._whole = dem_io.read_dem(self.path)
            return
        self._src, self.crs = src, horizontal
        self.shape = (src.height, src.width)
        self._to_grid = None if horizontal.is_geographic else \
            pyproj.Transformer.from_crs(4326, horizontal, always_xy=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._src is not None:
            self._src.close()
        self._env.__exit__(*exc)

    def __call__(self, lon, lat) -> np.ndarray:
        from rasterio.windows import Window

        from saropt.io.dem import bilinear_blend, bilinear_posts, sample_dem

        if self._whole is not None:
            return sample_dem(self._whole, lon, lat)
        x, y = np.broadcast_arrays(np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64))
        if self._to_grid is not None:
            x, y = (np.asarray(v) for v in self._to_grid.transform(x, y))
        inside, r0, r1, c0, c1, tr, tc = bilinear_posts(self._src.transform, self.shape, x, y)
        if not inside.any():
            return np.full(x.shape, np.nan)
        wr0, wr1 = int(r0[inside].min()), int(r1[inside].max()) + 1
        wc0, wc1 = int(c0[inside].min()), int(c1[inside].max()) + 1
        log.debug("truth window %d x %d posts for %d points", wr1 - wr0, wc1 - wc0, x.size)
        raw = self._src.read(1, window=Window(wc0, wr0, wc1 - wc0, wr1 - wr0)).astype(np.float64)
        g = raw  # the post values of read_dem: nodata and non-finite posts NaN
        if self._src.nodata is not None:
            g[raw == self._src.nodata] = np.nan
        g[~np.isfinite(g)] = np.nan
        # posts of points outside the grid do not matter (their sample is NaN): any in the window
        r0, r1 = (np.where(inside, v - wr0, 0) for v in (r0, r1))
        c0, c1 = (np.where(inside, v - wc0, 0) for v in (c0, c1))
        return bilinear_blend(g, (inside, r0, r1, c0, c1, tr, tc))
