"""Rule reconstruct (paper 3.5, Fig 17): SAR height map -> UTM point cloud (LAZ) and DSM."""

import logging

import numpy as np
from affine import Affine

from saropt.io.atomic import write_json
from saropt.io.las import write_points
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_formats import read_rpc
from saropt.reconstruction.points import DSM_NODATA, grid_dsm, points_from_height_map, two_ray_check

log = logging.getLogger("reconstruct")


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    cfg, area = snakemake.params.cfg, snakemake.params.area
    cost = snakemake.wildcards.cost
    height, hmeta = read_raster(snakemake.input.height)
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_raster(snakemake.input.valid)
    sar = read_rpc(snakemake.input.sar_rpc)
    optical = read_rpc(snakemake.input.optical_rpc)

    cloud = points_from_height_map(sar, height, valid != 0, cost=cost, epsg=area.get("utm_epsg"))
    check = two_ray_check(sar, optical, cloud, tolerance_m=cfg["intersection_tolerance_m"])
    write_points(snakemake.output.points, cloud.xyz, epsg=cloud.epsg, extra=cloud.extra)

    dsm, gt = grid_dsm(cloud.xyz, cfg["dsm_resolution_m"])
    write_raster(snakemake.output.dsm, np.where(np.isfinite(dsm), dsm, DSM_NODATA).astype(np.float32),
                 crs=cloud.epsg, transform=Affine.from_gdal(*gt), nodata=DSM_NODATA,
                 tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    write_json(snakemake.output.summary, {"reconstruction": {cost: {
        "points": int(len(cloud.xyz)),
        "valid_pixels": int(np.count_nonzero((valid != 0) & np.isfinite(height))),
        "epsg": cloud.epsg,
        "two_ray_check": check,
        "dsm_resolution_m": float(cfg["dsm_resolution_m"]),
        "dsm_shape": list(dsm.shape),
        "dsm_valid_cells": int(np.isfinite(dsm).sum()),
    }}})
    log.info("%s: %d points, DSM %s", cost, len(cloud.xyz), dsm.shape)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
