"""Files of the tiled workflow: the layout record, windows of rasters, per-tile point files.

The tile math is in :mod:`saropt.tiling.layout`; this module reads and writes the files the
per-tile rules pass each other (``layout.json``, cropped rasters, ``points.npz``).
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.io.raster import read_raster, write_raster
from saropt.tiling.layout import layout_from_dict

log = logging.getLogger(__name__)

#: environment variable naming a tile (e.g. r000_c001) whose first match attempt fails,
#: to test that Snakemake reruns it alone (tests/tiling/test_tile_scripts.py)
FAIL_ONCE_ENV = "SAROPT_FAIL_TILE_ONCE"


def read_layout(path):
    """(shape, tiles, record) of a layout.json written by tile_layout.py."""
    record = json.loads(Path(path).read_text())
    shape, tiles = layout_from_dict(record)
    return shape, tiles, record


def tile_by_name(tiles, name: str, path=None):
    for t in tiles:
        if t.name == name:
            return t
    raise InputError(f"tile {name!r} is not in the layout ({len(tiles)} tiles)", path=path, field="tile")


def raster_shape(path) -> tuple[int, int]:
    import rasterio

    with rasterio.open(path) as src:
        return (src.height, src.width)


def read_window(path, window):
    """Pixels of band 1 in ``window`` (row0, row1, col0, col1) and the metadata of the
    window (transform and RPC shifted to it), via :func:`saropt.io.raster.read_raster`."""
    return read_raster(path, window=window)


def write_crop(src, dst, window) -> Path:
    """Write ``window`` of raster ``src`` to ``dst`` (GeoTIFF, RPC cropped), atomically."""
    arr, meta = read_window(src, window)
    georef = meta["crs"] is not None
    return write_raster(dst, arr, crs=meta["crs"], transform=meta["transform"] if georef else None,
                        nodata=meta["nodata"], rpc=meta["rpc"], tags=meta["tags"])


def fail_once_if_asked(tile_name: str, marker: Path, outputs) -> None:
    """Simulate a job killed while writing: when $SAROPT_FAIL_TILE_ONCE names this tile and
    its marker does not exist yet, leave a truncated output behind and exit like SIGKILL."""
    if os.environ.get(FAIL_ONCE_ENV) != tile_name or marker.exists():
        return
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text("failed once on purpose\n")
    out = Path(outputs[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(b"II*\x00truncated")  # a half-written TIFF, as a killed non-atomic writer leaves
    log.error("tile %s: failing on purpose ($%s), marker %s", tile_name, FAIL_ONCE_ENV, marker)
    logging.shutdown()
    os._exit(137)


#: per-point arrays of saropt.reconstruction.points.PointCloud, with their types (for empty tiles)
CLOUD_EXTRA = {"sar_row": np.int32, "sar_col": np.int32, "cost_id": np.uint8, "quality": np.float32}


def write_cloud_npz(path, cloud, *, epsg: int, origin) -> None:
    """A tile's PointCloud, unrounded, atomically: xyz, lonlat, extras (sar_row / sar_col in
    full-image pixels), epsg and the tile's outer origin (row0, col0), as a check."""
    from saropt.io.atomic import atomic_path

    if cloud is None:
        arrays = {"xyz": np.empty((0, 3)), "lonlat": np.empty((0, 2)),
                  **{f"extra_{k}": np.empty(0, t) for k, t in CLOUD_EXTRA.items()}}
    else:
        arrays = {"xyz": cloud.xyz, "lonlat": cloud.lonlat, **{f"extra_{k}": v for k, v in cloud.extra.items()}}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, epsg=np.int64(epsg), origin=np.asarray(origin, np.int64), **arrays)


def read_cloud_npz(path):
    """(xyz, lonlat, extra, epsg, origin) of a file written by :func:`write_cloud_npz`."""
    try:
        with np.load(path) as z:
            extra = {k[6:]: z[k] for k in z.files if k.startswith("extra_")}
            return z["xyz"], z["lonlat"], extra, int(z["epsg"]), tuple(int(v) for v in z["origin"])
    except Exception as exc:
        raise InputError(f"not a tile point file: {exc}", path=path) from exc
