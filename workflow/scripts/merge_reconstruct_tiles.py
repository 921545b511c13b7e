"""Rule reconstruct (tiled): join the per-tile point clouds, grid the DSM, summarise.

From each tile only the points whose source SAR pixel lies in its core are kept
(saropt.tiling.merge_point_clouds), so no pixel gives two points; they are sorted in SAR
row-major order, the order of an untiled run. The DSM and the summary fragment are made
from the merged cloud exactly as reconstruct.py makes them from its own. Each point array
is held once, already sorted (_tile_io.merge_cloud_files fills it tile by tile), and the
DSM is gridded after the other arrays are dropped.
"""

import logging
import sys
from pathlib import Path

import numpy as np
from affine import Affine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tile_io import merge_cloud_files, read_layout, setup_logging  # noqa: E402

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
    _, tiles, _ = read_layout(snakemake.input.layout)
    xyz, lonlat, extra, epsgs = merge_cloud_files(tiles, list(snakemake.input.points))
    if len(epsgs) != 1:
        raise InputError(f"tiles in different UTM zones {sorted(epsgs)}", path=snakemake.input.points[0], field="epsg")
    epsg = epsgs.pop()
    n_points = len(xyz)
    sar, optical = read_rpc(snakemake.input.sar_rpc), read_rpc(snakemake.input.optical_rpc)
    check = two_ray_check(sar, optical, PointCloud(xyz, int(epsg), extra, lonlat),
                          tolerance_m=cfg["intersection_tolerance_m"])
    write_points(snakemake.output.points, xyz, epsg=epsg, extra=extra)
    del lonlat, extra  # the DSM needs only xyz
    dsm, gt = grid_dsm(xyz, cfg["dsm_resolution_m"])
    del xyz
    write_raster(snakemake.output.dsm, np.where(np.isfinite(dsm), dsm, DSM_NODATA).astype(np.float32),
                 crs=epsg, transform=Affine.from_gdal(*gt), nodata=DSM_NODATA,
                 tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    height, hmeta = read_raster(snakemake.input.height)
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_raster(snakemake.input.valid)
    write_json(snakemake.output.summary, {"reconstruction": {cost: {
        "points": int(n_points),
        "valid_pixels": int(np.count_nonzero((valid != 0) & np.isfinite(height))),
        "epsg": int(epsg),
        "two_ray_check": check,
        "dsm_resolution_m": float(cfg["dsm_resolution_m"]),
        "dsm_shape": list(dsm.shape),
        "dsm_valid_cells": int(np.isfinite(dsm).sum()),
    }}})
    log.info("%s: %d points from %d tiles, DSM %s", cost, n_points, len(tiles), dsm.shape)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
