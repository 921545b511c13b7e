"""GeoTIFF reading and writing (through rasterio), RPCs included.

``read_raster`` returns the pixels and a plain ``meta`` dict; ``write_raster`` writes a
tiled, deflate-compressed GeoTIFF atomically (:func:`saropt.io.atomic.atomic_path`), with
RPCs in GDAL's RPC metadata domain (TIFF RPCCoefficientTag), which GDAL, rasterio and
``gdalwarp -rpc`` read back. Every error names the file.
"""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from saropt.errors import InputError, RPCFormatError
from saropt.io.atomic import atomic_path

logger = logging.getLogger(__name__)

#: GeoTIFF tile edge [px]; GDAL needs a multiple of 16
TILE_SIZE = 256
#: creation options of every GeoTIFF written here
GTIFF_OPTIONS = {"tiled": True, "blockxsize": TILE_SIZE, "blockysize": TILE_SIZE,
                 "compress": "deflate", "BIGTIFF": "IF_SAFER"}  # fmt: skip


def rasterio_module():
    import rasterio  # local import: rasterio (GDAL) is slow to import

    return rasterio


def read_raster(path: str | os.PathLike, band: int | None = 1, *, window=None):
    """Read a raster band (or all bands) and its georeferencing.

    Parameters
    ----------
    path : any GDAL-readable raster (GeoTIFF, NITF, ...).
    band : 1-based band number, or None for all bands.
    window : (row0, row1, col0, col1), half-open, to read only that part; ``transform``
        and ``rpc`` then describe the window (the RPC shifted exactly by (-row0, -col0),
        with the window's shape) and ``shape`` is the window's.

    Returns
    -------
    array : ndarray, shape (rows, cols) for one band, (bands, rows, cols) for None.
    meta : dict with ``crs`` (rasterio CRS or None), ``transform`` (affine.Affine; the
        identity when the file has none), ``nodata``, ``rpc`` (an
        :class:`~saropt.sensors.rpc.RPCModel` with the raster's shape, or None), ``tags``
        (default-domain metadata, dict of str), ``shape`` (rows, cols), ``count``,
        ``dtype``, ``path``.
    """
    rasterio = rasterio_module()
    path = Path(path)
    if not path.exists():
        raise InputError("raster file not found", path=path)
    try:
        with warnings.catch_warnings():
            # images in sensor geometry (RPC or none) have no transform: expected here
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            src = rasterio.open(path)
        with src:
            if band is not None and not 1 <= band <= src.count:
                raise InputError(f"band {band} requested, the file has {src.count}", path=path, field="band")
            win = None
            if window is not None:
                from rasterio.windows import Window

                r0, r1, c0, c1 = (int(v) for v in window)
                if not (0 <= r0 < r1 <= src.height and 0 <= c0 < c1 <= src.width):
                    raise InputError(f"window {tuple(window)} is not inside the {src.height} x "
                                     f"{src.width} raster", path=path, field="window")  # fmt: skip
                win = Window(c0, r0, c1 - c0, r1 - r0)
            array = src.read(band, window=win) if band is not None else src.read(window=win)
            meta = {
                "crs": src.crs,
                "transform": src.transform if win is None else _window_transform(src.transform, r0, c0),
                "nodata": src.nodata,
                "tags": dict(src.tags()),
                "shape": (src.height, src.width) if win is None else (r1 - r0, c1 - c0),
                "count": src.count,
                "dtype": str(src.dtypes[0]),
                "path": str(path),
                "rpc": None,
            }
            rpc_md = src.tags(ns="RPC")
    except InputError:
        raise
    except Exception as exc:  # rasterio / GDAL errors: name the file
        raise InputError(f"cannot read raster: {exc}", path=path) from exc
    if rpc_md:
        from saropt.sensors.rpc import RPCModel

        rpc = RPCModel.from_gdal(rpc_md, path=path)
        if window is not None:
            rpc = rpc.shifted(-r0, -c0)
        rpc.shape = meta["shape"]
        meta["rpc"] = rpc
    return array, meta


def _window_transform(transform, row0: int, col0: int):
    """The transform of a window starting at (row0, col0) (rasterio's warns in affine 2.4)."""
    from affine import Affine

    return transform @ Affine.translation(col0, row0)


def write_raster(
    path: str | os.PathLike,
    array,
    *,
    crs=None,
    transform=None,
    nodata=None,
    rpc=None,
    tags: dict[str, Any] | None = None,
    dtype=None,
) -> Path:
    """Write a tiled deflate GeoTIFF atomically.

    Parameters
    ----------
    path : destination (.tif).
    array : ndarray (rows, cols) or (bands, rows, cols).
    crs : anything rasterio.crs.CRS accepts (EPSG int, "EPSG:32632", WKT), or None.
    transform : affine.Affine or a 6-tuple in GDAL order (c, a, b, f, d, e), or None.
    nodata : nodata value, or None.
    rpc : an RPCModel (anything with ``to_gdal_metadata()``; a ``BiasCorrectedModel``
        is exported with ``to_rpc()`` first), or None. The TIFF RPC tag keeps the 90
        numbers and ERR_BIAS / ERR_RAND, not the MIN/MAX_LONG/LAT keys.
    tags : default-domain metadata (values stringified).
    dtype : output data type; default the array's.

    Returns
    -------
    The destination path.
    """
    rasterio = rasterio_module()
    from affine import Affine

    path = Path(path)
    arr = np.asarray(array)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3:
        raise InputError(f"expected a 2-D or 3-D array, got shape {arr.shape}", path=path, field="array")
    dtype = np.dtype(dtype or arr.dtype)
    if dtype == np.bool_:
        dtype = np.dtype(np.uint8)
    if transform is not None and not isinstance(transform, Affine):
        transform = Affine.from_gdal(*transform)
    if rpc is not None and not hasattr(rpc, "to_gdal_metadata") and hasattr(rpc, "to_rpc"):
        rpc = rpc.to_rpc()
    try:
        profile = {
            "driver": "GTiff",
            "height": arr.shape[1],
            "width": arr.shape[2],
            "count": arr.shape[0],
            "dtype": dtype.name,
            **GTIFF_OPTIONS,
        }
        if crs is not None:
            profile["crs"] = rasterio.crs.CRS.from_user_input(crs)
        if transform is not None:
            profile["transform"] = transform
        if nodata is not None:
            profile["nodata"] = nodata
        with atomic_path(path) as tmp:
            with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), warnings.catch_warnings():
                # an image in sensor geometry (RPC, no transform) is expected here
                warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
                with rasterio.open(tmp, "w", **profile) as dst:
                    dst.write(arr.astype(dtype, copy=False))
                    if tags:
                        dst.update_tags(**{str(k): str(v) for k, v in tags.items()})
                    if rpc is not None:
                        dst.update_tags(ns="RPC", **rpc.to_gdal_metadata())
    except (InputError, RPCFormatError):
        raise
    except Exception as exc:
        raise InputError(f"cannot write raster: {exc}", path=path) from exc
    logger.debug("wrote %s %s %s", path, arr.shape, dtype)
    return path
