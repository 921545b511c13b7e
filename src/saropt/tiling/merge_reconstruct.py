"""The tiled reconstruct merge (rule reconstruct with tiling on): join the per-tile point clouds, grid the DSM, summarise.

From each tile only the points whose source SAR pixel lies in its core are kept, so no
pixel gives two points; they come in SAR row-major order, the order of an untiled run.
Nothing holds the whole cloud: :class:`saropt.tiling.cloud_merge.TileCloudStream` sorts each tile's
core points to a temporary folder and hands the merged cloud back in chunks; each chunk is
appended to the LAZ (saropt.io.las.open_point_writer, the header's offsets from the exact
bounds found in the first pass), binned by DSM block (saropt.io.dsm_bins, the DSM written
block by block) and searched for the points of the two-ray check (the seeded subset of
saropt.reconstruction.points.check_sample). The LAZ, the DSM and the summary are byte for byte what
the one-shot merge wrote (measured on munich and munich_4x).
"""

from __future__ import annotations

import contextlib
import logging
import tempfile
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.dem_windows import WINDOW_CACHE_MB
from saropt.io.crs import ellipsoidal_crs
from saropt.io.dsm_bins import DSMBlockBins
from saropt.io.las import open_point_writer
from saropt.io.rpc_readers import read_rpc
from saropt.io.tile_files import raster_shape, read_layout, read_window
from saropt.reconstruction.dsm import DSMGrid
from saropt.reconstruction.points import DSM_NODATA, check_sample, two_ray_check_points
from saropt.streaming.windows import strips
from saropt.reconstruction.products import POINT_DESCRIPTIONS, SarIntensity, describe_dsm, point_notes
from saropt.tiling.cloud_merge import TileCloudStream

log = logging.getLogger(__name__)

COUNT_STRIP_ROWS = sizes.COUNT_STRIP_ROWS  # saropt.streaming.sizes


def count_valid_pixels(height_path, valid_path) -> int:
    """Pixels valid in ``valid`` with a finite height (nodata counts as none), read in
    strips of rows with GDAL's block cache bounded (its default keeps every block read)."""
    import rasterio

    rows, cols = raster_shape(height_path)
    n = 0
    with rasterio.Env(GDAL_CACHEMAX=WINDOW_CACHE_MB):
        for r0, r1 in strips(rows, COUNT_STRIP_ROWS):
            win = (r0, r1, 0, cols)
            height, hmeta = read_window(height_path, win)
            height = height.astype(np.float64)
            if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
                height[height == hmeta["nodata"]] = np.nan
            valid, _ = read_window(valid_path, win)
            n += int(np.count_nonzero((valid != 0) & np.isfinite(height)))
    return n


def merge_reconstruct_files(inputs: dict, outputs: dict, *, cfg: dict, cost: str,
                            tmpdir=None) -> dict:
    """Merge the tiles' point files into ``points`` (LAZ), ``dsm`` and ``summary``.

    inputs : ``layout``, ``sar_rpc``, ``optical_rpc``, ``height``, ``valid`` (the merged
    maps), ``points`` (the tiles' point files, in the layout's tile order), optional ``sar``
    (the preprocessed SAR amplitude: the points' intensity, as the untiled rule). cfg : the
    ``reconstruction`` config. tmpdir : scratch folder root (beside the points when None).
    """
    out = outputs
    _, tiles, _ = read_layout(inputs["layout"])
    sar, optical = read_rpc(inputs["sar_rpc"]), read_rpc(inputs["optical_rpc"])
    tmp_root = tmpdir or Path(out["points"]).parent
    Path(tmp_root).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".merge_reconstruct_", dir=tmp_root) as tmp:
        stream = TileCloudStream(tiles, list(inputs["points"]), Path(tmp))
        if len(stream.epsgs) != 1:
            raise InputError(f"tiles in different UTM zones {sorted(stream.epsgs)}",
                             path=inputs["points"][0], field="epsg")
        epsg = stream.epsgs.pop()
        grid = DSMGrid.around(stream.mins, stream.maxs, cfg["dsm_resolution_m"])
        bins = DSMBlockBins(Path(tmp), grid)
        idx, picked, start = check_sample(stream.count), [], 0
        amp = SarIntensity(inputs["sar"]) if inputs.get("sar") else None
        with amp or contextlib.nullcontext(), open_point_writer(
                out["points"], mins=stream.mins, maxs=stream.maxs, crs=ellipsoidal_crs(epsg),
                extra_types={k: stream.dtypes[k] for k in stream.keys},
                descriptions={k: v for k, v in POINT_DESCRIPTIONS.items() if k in stream.keys},
                notes=point_notes(amp.scale if amp is not None else None)) as laz:
            for xyz, lonlat, extra in stream.chunks():
                laz.write(xyz, extra, None if amp is None else
                          amp.values(extra["sar_row"], extra["sar_col"]))
                bins.add(xyz)
                at = idx[(idx >= start) & (idx < start + len(xyz))] - start
                picked.append((extra["sar_row"][at], extra["sar_col"][at], lonlat[at], xyz[at, 2]))
                start += len(xyz)
        dsm_valid = bins.write_geotiff(out["dsm"], crs=epsg, nodata=DSM_NODATA,
                                       tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
        describe_dsm(out["dsm"], epsg)
    check = two_ray_check_points(sar, optical, *(np.concatenate(v) for v in zip(*picked)),
                                 tolerance_m=cfg["intersection_tolerance_m"])
    summary = {"reconstruction": {cost: {
        "points": int(stream.count),
        "valid_pixels": count_valid_pixels(inputs["height"], inputs["valid"]),
        "epsg": int(epsg),
        "two_ray_check": check,
        "dsm_resolution_m": float(cfg["dsm_resolution_m"]),
        "dsm_shape": [grid.rows, grid.cols],
        "dsm_valid_cells": dsm_valid,
    }}}
    write_json(out["summary"], summary)
    log.info("%s: %d points from %d tiles, DSM %s", cost, stream.count, len(tiles), [grid.rows, grid.cols])
    return summary
