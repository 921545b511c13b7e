"""Rule reconstruct (tiled): join the per-tile point clouds, grid the DSM, summarise.

From each tile only the points whose source SAR pixel lies in its core are kept
(saropt.tiling.merge_point_clouds), so no pixel gives two points; they are sorted in SAR
row-major order, the order of an untiled run. The DSM and the summary fragment are made
from the merged cloud exactly as reconstruct.py makes them from its own.
"""

import logging
import sys
from pathlib import Path

import numpy as np
from affine import Affine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tile_io import read_cloud_npz, read_layout, setup_logging  # noqa: E402

from saropt import tiling  # noqa: E402
from saropt.errors import InputError  # noqa: E402
from saropt.io.atomic import write_json  # noqa: E402
from saropt.io.las import write_points  # noqa: E402
from saropt.io.raster import read_raster, write_raster  # noqa: E402
from saropt.io.rpc_readers import read_rpc  # noqa: E402
from saropt.reconstruct import DSM_NODATA, PointCloud, grid_dsm, two_ray_check  # noqa: E402

log = logging.getLogger("merge_reconstruct_tiles")


def main(snakemake):
    setup_logging(snakemake.log[0])
    cfg, cost = snakemake.params.cfg, snakemake.wildcards.cost
    shape, tiles, _ = read_layout(snakemake.input.layout)
    clouds, epsgs = [], set()
    for tile, p in zip(tiles, snakemake.input.points):
        xyz, lonlat, extra, epsg, origin = read_cloud_npz(p)
        if origin != tile.outer[::2]:
            raise InputError(f"points of tile {tile.name} come from window origin {origin}, expected {tile.outer[::2]}",
                             path=p, field="origin")
        epsgs.add(epsg)
        clouds.append((xyz, {**extra, "_lon": lonlat[:, 0], "_lat": lonlat[:, 1]}))
    if len(epsgs) != 1:
        raise InputError(f"tiles in different UTM zones {sorted(epsgs)}", path=snakemake.input.points[0], field="epsg")
    epsg = epsgs.pop()
    xyz, extra = tiling.merge_point_clouds(tiles, clouds)
    order = np.lexsort((extra["sar_col"], extra["sar_row"]))  # SAR row-major, as untiled
    xyz, extra = xyz[order], {k: v[order] for k, v in extra.items()}
    lonlat = np.column_stack([extra.pop("_lon"), extra.pop("_lat")])
    write_points(snakemake.output.points, xyz, epsg=epsg, extra=extra)
    cloud = PointCloud(xyz, int(epsg), extra, lonlat)
    sar, optical = read_rpc(snakemake.input.sar_rpc), read_rpc(snakemake.input.optical_rpc)
    check = two_ray_check(sar, optical, cloud, tolerance_m=cfg["intersection_tolerance_m"])
    dsm, gt = grid_dsm(xyz, cfg["dsm_resolution_m"])
    write_raster(snakemake.output.dsm, np.where(np.isfinite(dsm), dsm, DSM_NODATA).astype(np.float32),
                 crs=epsg, transform=Affine.from_gdal(*gt), nodata=DSM_NODATA,
                 tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    height, hmeta = read_raster(snakemake.input.height)
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_raster(snakemake.input.valid)
    write_json(snakemake.output.summary, {"reconstruction": {cost: {
        "points": int(len(xyz)),
        "valid_pixels": int(np.count_nonzero((valid != 0) & np.isfinite(height))),
        "epsg": int(epsg),
        "two_ray_check": check,
        "dsm_resolution_m": float(cfg["dsm_resolution_m"]),
        "dsm_shape": list(dsm.shape),
        "dsm_valid_cells": int(np.isfinite(dsm).sum()),
    }}})
    log.info("%s: %d points from %d tiles, DSM %s", cost, len(xyz), len(tiles), dsm.shape)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
