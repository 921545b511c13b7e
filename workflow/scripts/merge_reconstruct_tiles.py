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


#: points gridded at once when the DSM is made strip by strip (grid_dsm's temporaries are
#: about 100 bytes per point)
DSM_STRIP_POINTS = 500_000


def grid_dsm_by_strips(xyz, resolution_m, strip_points: int = DSM_STRIP_POINTS):
    """``grid_dsm(xyz, resolution_m)`` (median), made on strips of DSM rows of about
    ``strip_points`` points each: the origin and shape are computed as grid_dsm computes
    them, each point goes to the strip of the row grid_dsm gives it, so every cell sees the
    same points and gets the same median. Returns (dsm (rows, cols) float64, transform).
    """
    n = len(xyz)
    if n <= strip_points or not resolution_m > 0:
        return grid_dsm(xyz, resolution_m)  # also its errors (no points, bad resolution)
    res = float(resolution_m)
    x0 = float(np.floor(xyz[:, 0].min() / res) * res)
    y0 = float(np.ceil(xyz[:, 1].max() / res) * res)
    row = np.floor((y0 - xyz[:, 1]) / res).astype(np.int64)
    n_cols = max(int(np.floor((xyz[i:i + strip_points, 0] - x0) / res).astype(np.int64).max())
                 for i in range(0, n, strip_points)) + 1
    n_rows = int(row.max()) + 1
    dsm = np.full((n_rows, n_cols), np.nan)
    step = max(1, -(-n_rows * strip_points // n))  # DSM rows per strip
    for a in range(0, n_rows, step):
        pick = (row >= a) & (row < a + step)
        if pick.any():  # the same origin, only the rows down to the strip's end
            part, _ = grid_dsm(xyz[pick], res, origin=(x0, y0), shape=(min(a + step, n_rows), n_cols))
            dsm[a:a + step] = part[a:a + step]
    return dsm, (x0, res, 0.0, y0, 0.0, -res)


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
    del lonlat  # the LAZ and the DSM do not need it
    write_points(snakemake.output.points, xyz, epsg=epsg, extra=extra)
    del extra  # the DSM needs only xyz
    dsm, gt = grid_dsm_by_strips(xyz, cfg["dsm_resolution_m"])
    del xyz
    dsm_shape, dsm_valid = list(dsm.shape), int(np.isfinite(dsm).sum())
    dsm[~np.isfinite(dsm)] = DSM_NODATA
    write_raster(snakemake.output.dsm, dsm.astype(np.float32), crs=epsg, transform=Affine.from_gdal(*gt),
                 nodata=DSM_NODATA, tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    del dsm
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
        "dsm_shape": dsm_shape,
        "dsm_valid_cells": dsm_valid,
    }}})
    log.info("%s: %d points from %d tiles, DSM %s", cost, n_points, len(tiles), dsm_shape)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
