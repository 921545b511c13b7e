"""File plumbing shared by the per-tile rule scripts (tile_layout, match_tile,
reconstruct_tile, merge_match_tiles, merge_reconstruct_tiles).

The tile math is in :mod:`saropt.tiling`; this module only reads and writes windows of
files and calls another rule's script on per-tile files, so the tiled workflow runs the
very code of the untiled rules (match.py, reconstruct.py) without changing them.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyproj

from saropt import tiling
from saropt.errors import InputError
from saropt.io.raster import read_raster, write_raster

log = logging.getLogger("tiles")

#: environment variable naming a tile (e.g. r000_c001) whose first match attempt fails,
#: to test that Snakemake reruns it alone (tests/test_70_tiling.py)
FAIL_ONCE_ENV = "SAROPT_FAIL_TILE_ONCE"


def read_layout(path):
    """(shape, tiles, record) of a layout.json written by tile_layout.py."""
    record = json.loads(Path(path).read_text())
    shape, tiles = tiling.layout_from_dict(record)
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


def load_script(path):
    """Import a rule script as a module (its `main(snakemake)` is not run on import)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"saropt_rule_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not hasattr(module, "main"):
        raise InputError("rule script has no main(snakemake)", path=path)
    return module


class NamedList(list):
    """A list whose items also have names (attribute and key access), like Snakemake's."""

    def __init__(self, named: dict):
        super().__init__(named.values())
        self._names = list(named)
        for k, v in named.items():
            setattr(self, k, v)

    def keys(self):
        return list(self._names)

    def items(self):
        return [(k, getattr(self, k)) for k in self._names]

    def get(self, key, default=None):
        return getattr(self, key) if key in self._names else default

    def __getitem__(self, key):
        return getattr(self, key) if isinstance(key, str) else super().__getitem__(key)

    def __contains__(self, key):
        return key in self._names if isinstance(key, str) else super().__contains__(key)


def snakemake_like(*, input: dict, output: dict, params: dict, log: list, wildcards: dict,
                   threads: int, resources=None, rule: str = ""):
    """An object with the attributes a rule script reads from `snakemake`."""

    def nl(d):
        return NamedList({k: (str(v) if isinstance(v, os.PathLike) else
                              [str(x) for x in v] if isinstance(v, (list, tuple)) else v)
                          for k, v in d.items()})

    return SimpleNamespace(input=nl(input), output=nl(output), params=nl(params), log=[str(p) for p in log],
                           wildcards=nl(wildcards), threads=threads, resources=resources or nl({}),
                           rule=rule, config={})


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


#: per-point arrays of saropt.reconstruct.PointCloud, with their types (for empty tiles)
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


#: GDAL block cache while a DEM is read by windows [MB] (its default, 5 % of the RAM, would
#: end up holding the whole file)
WINDOW_CACHE_MB = 32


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
            datum, horizontal = dem_io._vertical_datum(pyproj.CRS.from_wkt(src.crs.to_wkt()), src.driver, tags,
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


def setup_logging(path) -> None:
    logging.basicConfig(filename=str(path), level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")


def finite_range(values: np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise InputError("no finite value to take a height range from", field="srtm")
    return float(v.min()), float(v.max())
