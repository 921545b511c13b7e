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
#: rasters with a side longer than this get internal overviews (GIS viewers otherwise read
#: every full-resolution block to draw the whole raster) [px]
OVERVIEW_MIN_PX = 2048
#: overviews stop when the smallest level's longer side is at most this [px]
OVERVIEW_SMALLEST_PX = 256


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
    band_descriptions: list[str] | None = None,
    units: list[str] | None = None,
    overviews: bool | None = None,
    overview_resampling: str = "average",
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
    band_descriptions, units : one description / unit string per band (GDAL's band
        Description and ``Unit Type``, e.g. ``"metre"``), or None.
    overviews : build internal overviews (factors 2, 4, ...); None: when a side exceeds
        :data:`OVERVIEW_MIN_PX`. ``overview_resampling``: GDAL's name (``average``,
        ``nearest`` for classes and counts).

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
                    _describe_bands(dst, band_descriptions, units, path)
                    if overviews or (overviews is None and needs_overviews(arr.shape[1:])):
                        _build_overviews(dst, overview_resampling)
    except (InputError, RPCFormatError):
        raise
    except Exception as exc:
        raise InputError(f"cannot write raster: {exc}", path=path) from exc
    logger.debug("wrote %s %s %s", path, arr.shape, dtype)
    return path


def needs_overviews(shape) -> bool:
    """Whether a raster of ``shape`` (rows, cols) gets overviews (a side > OVERVIEW_MIN_PX)."""
    return max(int(v) for v in shape) > OVERVIEW_MIN_PX


def overview_factors(shape) -> list[int]:
    """Decimation factors 2, 4, ... until the longer side is at most OVERVIEW_SMALLEST_PX."""
    side, out, f = max(int(v) for v in shape), [], 2
    while side / (f // 2) > OVERVIEW_SMALLEST_PX:
        out.append(f)
        f *= 2
    return out


def _describe_bands(dst, descriptions, units, path) -> None:
    for what, values in (("band_descriptions", descriptions), ("units", units)):
        if values is not None and len(values) != dst.count:
            raise InputError(f"{len(values)} {what} for {dst.count} band(s)", path=path, field=what)
    for i in range(dst.count):
        if descriptions is not None:
            dst.set_band_description(i + 1, str(descriptions[i]))
        if units is not None:
            dst.set_band_unit(i + 1, str(units[i]))


def _build_overviews(dst, resampling: str) -> None:
    rasterio = rasterio_module()
    factors = overview_factors((dst.height, dst.width))
    if factors:
        dst.build_overviews(factors, rasterio.enums.Resampling[resampling])
        dst.update_tags(ns="rio_overview", resampling=resampling)


def describe_raster(path: str | os.PathLike, *, band_descriptions: list[str] | None = None,
                    units: list[str] | None = None, tags: dict[str, Any] | None = None,
                    overviews: bool | None = None, overview_resampling: str = "average") -> Path:
    """Set band descriptions, units, default-domain tags and overviews (the rules of
    :func:`write_raster`) on an existing GeoTIFF, pixels untouched, atomically (a copy is
    updated, then renamed over the file): for rasters written block by block elsewhere."""
    import shutil

    rasterio = rasterio_module()
    path = Path(path)
    if not path.is_file():
        raise InputError("raster file not found", path=path)
    try:
        with atomic_path(path) as tmp:
            shutil.copyfile(path, tmp)
            with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(tmp, "r+") as dst:
                if tags:
                    dst.update_tags(**{str(k): str(v) for k, v in tags.items()})
                _describe_bands(dst, band_descriptions, units, path)
                if overviews or (overviews is None and needs_overviews((dst.height, dst.width))):
                    _build_overviews(dst, overview_resampling)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"cannot update raster: {exc}", path=path) from exc
    return path
