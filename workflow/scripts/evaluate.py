"""Rule evaluate (paper 3.5, Tables 5-6): distances to the LiDAR's local planes for the
original cloud, the SRTM-filtered cloud and SRTM itself.

The LiDAR is never held whole: one pass over the file in chunks bins it into per-block files
in a temporary folder (under ``resources.tmpdir``, removed afterwards), and the evaluation
runs block by block (saropt.evaluate_blocks), so the memory is bounded by the block size."""

import logging
import tempfile
from pathlib import Path

import numpy as np

from saropt.evaluate import reproject_points
from saropt.evaluate_blocks import DEFAULT_BLOCK_SIZE_M, blockwise_accuracy_report
from saropt.geodesy import transform_xy
from saropt.io.atomic import atomic_path, write_json
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import read_point_chunks, read_points
from saropt.io.point_bins import PointBlockStore

log = logging.getLogger("evaluate")

#: points per SRTM-sampling chunk: bounds the bilinear sampler's temporaries (~20 float64
#: arrays of the chunk's length) [-]
SRTM_CHUNK_POINTS = 500_000
#: the point cloud's per-point values that distances.npz keeps (the rest is dropped on reading)
KEPT_FIELDS = ("sar_row", "sar_col")


def bin_lidar(path, crs, lidar_crs, folder, block_size_m):
    """The LiDAR at ``path`` reprojected to ``crs``, binned into a PointBlockStore."""
    # a LiDAR file without a CRS needs the area's lidar_crs; feet are converted on reading
    lcrs, _, chunks = read_point_chunks(path, crs=lidar_crs)
    store = PointBlockStore(folder, block_size_m)
    for chunk in chunks:
        store.add(reproject_points(chunk, lcrs, crs))
    log.info("binned %d LiDAR points into %d blocks of %.0f m (%.0f MB in %s)", store.count,
             len(store.counts), block_size_m, store.nbytes() / 1e6, folder)
    return store


def srtm_heights(dem, xyz, crs):
    """(N,) SRTM height [m, ellipsoidal] at each point's (x, y), sampled chunk by chunk."""
    out = np.empty(len(xyz))
    for s in range(0, len(xyz), SRTM_CHUNK_POINTS):
        lon, lat = transform_xy(xyz[s:s + SRTM_CHUNK_POINTS, 0], xyz[s:s + SRTM_CHUNK_POINTS, 1],
                                crs, 4326)
        out[s:s + SRTM_CHUNK_POINTS] = sample_dem(dem, lon, lat)
    return out


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    cfg, area = snakemake.params.cfg, snakemake.params.area
    cost = snakemake.wildcards.cost
    block_size_m = float(cfg.get("block_size_m", DEFAULT_BLOCK_SIZE_M))
    xyz, crs, extra = read_points(snakemake.input.points)
    extra = {k: np.array(extra[k]) for k in KEPT_FIELDS if k in extra}  # frees the LAS record
    filtered, fcrs, _ = read_points(snakemake.input.filtered)
    filtered = reproject_points(filtered, fcrs, crs)
    srtm_z = srtm_heights(read_dem(snakemake.input.srtm), xyz, crs)
    tmp_root = getattr(getattr(snakemake, "resources", None), "tmpdir", None)
    if not tmp_root:
        tmp_root = Path(snakemake.output.accuracy).parent
        tmp_root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="evaluate_lidar_", dir=tmp_root) as tmp:
        lidar = bin_lidar(snakemake.input.lidar, crs, area.get("lidar_crs"), tmp, block_size_m)
        report, arrays = blockwise_accuracy_report(
            xyz, filtered, lidar, srtm_z, k=cfg["knn"], near_threshold_m=cfg["near_threshold_m"],
            workers=snakemake.threads, block_size_m=block_size_m)
    report = {"cost": cost, "crs_epsg": crs.to_epsg(), "lidar_points": int(lidar.count), **report}
    write_json(snakemake.output.accuracy, report)
    with atomic_path(snakemake.output.distances) as tmp, open(tmp, "wb") as fh:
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
