"""Rule evaluate (paper 3.5, Tables 5-6): distances to the LiDAR's local planes for the
original cloud, the SRTM-filtered cloud and SRTM itself."""

import logging

import numpy as np

from saropt.evaluate import accuracy_report, reproject_points
from saropt.geodesy import transform_xy
from saropt.io.atomic import atomic_path, write_json
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import read_points

log = logging.getLogger("evaluate")


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    cfg, area = snakemake.params.cfg, snakemake.params.area
    cost = snakemake.wildcards.cost
    xyz, crs, extra = read_points(snakemake.input.points)
    filtered, fcrs, _ = read_points(snakemake.input.filtered)
    # a LiDAR file without a CRS needs the area's lidar_crs; feet are converted on reading
    lidar, lcrs, _ = read_points(snakemake.input.lidar, crs=area.get("lidar_crs"))
    lidar = reproject_points(lidar, lcrs, crs)
    filtered = reproject_points(filtered, fcrs, crs)
    dem = read_dem(snakemake.input.srtm)
    lon, lat = transform_xy(xyz[:, 0], xyz[:, 1], crs, 4326)
    report, arrays = accuracy_report(
        xyz, filtered, lidar, sample_dem(dem, lon, lat), k=cfg["knn"],
        near_threshold_m=cfg["near_threshold_m"], workers=snakemake.threads)
    report = {"cost": cost, "crs_epsg": crs.to_epsg(), "lidar_points": int(len(lidar)), **report}
    write_json(snakemake.output.accuracy, report)
    with atomic_path(snakemake.output.distances) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, xyz=xyz, sar_row=extra.get("sar_row", np.zeros(0)),
                                sar_col=extra.get("sar_col", np.zeros(0)), **arrays)
    keys = ("original", "filtered", "srtm", "original_cloudcompare")
    part = {k: {q: report[k][q] for q in ("q25", "q50", "q75", "mean")} for k in keys}
    write_json(snakemake.output.summary, {"accuracy": {cost: {
        "points": report["points"], **part,
        "filtered_points": report["filtered"]["points"],
        "rmse_xyz_m": report["rmse_xyz_m"], "table5": report["table5"],
        "near_fraction": report["near_fraction"],
    }}})
    log.info("%s: median |d| %.3f m over %d points", cost, report["original"]["q50"], report["points"])


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
