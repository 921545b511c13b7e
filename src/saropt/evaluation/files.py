"""The evaluation from files to files (paper 3.5, Tables 5-6): the entry point of rule
evaluate, the distances to the LiDAR's local planes of the original cloud, the
SRTM-filtered cloud and SRTM itself.

No cloud is held whole: one pass over each file in chunks bins the LiDAR (rule bin_lidar
does it once for all the area's costs, :func:`bin_lidar_files`), the reconstructed cloud (with each point's SRTM height and index) and the SRTM-filtered cloud
into per-block files in a temporary folder (removed afterwards); the evaluation runs block
by block and its figures are computed from the results on disk
(:mod:`saropt.evaluation.stream`), and distances.npz is streamed from them, so the memory is
bounded by the block and chunk sizes, not by the area.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pyproj

from saropt.streaming import sizes
from saropt.evaluation.api import reproject_points
from saropt.evaluation.stream import (
    FILTERED_COLUMNS,
    POINT_COLUMNS,
    streamed_accuracy_report,
)
from saropt.geodesy import transform_xy, utm_epsg
from saropt.io.atomic import atomic_path, write_json
from saropt.io.crs import ellipsoidal_crs, horizontal_epsg
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import header_crs, read_point_chunks
from saropt.io.point_bins import PointBlockStore, ScratchFolder, write_npz

log = logging.getLogger(__name__)

EVAL_CHUNK_POINTS = sizes.EVAL_CHUNK_POINTS  # saropt.streaming.sizes
#: the point cloud's per-point values that distances.npz keeps (the rest is dropped on reading)
KEPT_FIELDS = ("sar_row", "sar_col")
#: the report's statistics copied into the summary, and their quantiles
SUMMARY_SETS = ("original", "filtered", "srtm", "original_cloudcompare")
SUMMARY_QUANTILES = ("q25", "q50", "q75", "mean")


def bin_lidar(scratch, path, crs, lidar_crs, block_size_m, prefix="block"):
    """The LiDAR at ``path`` reprojected to ``crs``, binned into a PointBlockStore."""
    # a LiDAR file without a CRS needs the area's lidar_crs; feet are converted on reading
    lcrs, _, chunks = read_point_chunks(path, crs=lidar_crs)
    store = scratch.store(prefix, block_size_m)
    for chunk in chunks:
        store.add(reproject_points(chunk, lcrs, crs))
    log.info("binned %d LiDAR points into %d blocks of %.0f m (%.0f MB in %s)", store.count,
             len(store.counts), block_size_m, store.nbytes() / 1e6, scratch.folder)
    return store


#: prefix of the binned LiDAR's block files in the folder bin_lidar_files writes
LIDAR_PREFIX = "lidar"
#: permissions of that folder (a plain mkdir's under the usual umask)
BLOCKS_FOLDER_MODE = 0o755


def lidar_block_crs(path, area: dict) -> pyproj.CRS:
    """The CRS the LiDAR at ``path`` is binned in for an area's evaluation: the clouds' CRS
    when the area fixes it (``utm_epsg``), else the UTM zone of the LiDAR's box centre
    (the clouds take the zone of their median point: the same one unless the area straddles
    a zone border, where :func:`evaluate_files` bins the LiDAR again), with ellipsoidal
    heights."""
    if area.get("utm_epsg"):
        return ellipsoidal_crs(int(area["utm_epsg"]))
    import laspy

    with laspy.open(path) as reader:
        header = reader.header
        lcrs = header_crs(header, area.get("lidar_crs"), Path(path))
        cx, cy = (header.mins[:2] + header.maxs[:2]) / 2
    lon, lat = transform_xy([cx], [cy], lcrs, 4326)
    return ellipsoidal_crs(utm_epsg(float(lon[0]), float(lat[0])))


def bin_lidar_files(inputs: dict, outputs: dict, *, cfg: dict, area: dict) -> dict:
    """Bin an area's LiDAR once for all its costs' evaluations (rule bin_lidar).

    Parameters
    ----------
    inputs : path ``lidar`` (LAS / LAZ; reprojected to :func:`lidar_block_crs`).
    outputs : path ``blocks``: a folder, written whole or not at all, holding the
        :class:`saropt.io.point_bins.PointBlockStore` block files and its index, whose
        ``meta`` holds the CRS (``crs_wkt``) and the source file.
    cfg : the validated ``evaluation`` config (``block_size_m``).
    area : the area config (``utm_epsg``, ``lidar_crs``).

    Returns
    -------
    dict
        The index's meta.
    """
    dest = Path(outputs["blocks"])
    dest.parent.mkdir(parents=True, exist_ok=True)
    crs = lidar_block_crs(inputs["lidar"], area)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    os.chmod(tmp, BLOCKS_FOLDER_MODE)  # mkdtemp makes 0700
    try:
        store = bin_lidar(ScratchFolder(tmp), inputs["lidar"], crs, area.get("lidar_crs"),
                          float(cfg["block_size_m"]), prefix=LIDAR_PREFIX)
        meta = {"crs_wkt": crs.to_wkt(), "source": str(inputs["lidar"])}
        store.save_index(meta)
        if dest.exists():  # an earlier store goes only once the new one is complete
            shutil.rmtree(dest)
        os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return meta


def binned_lidar(scratch, inputs: dict, crs, area: dict, block_size_m: float):
    """The LiDAR binned in ``crs``: the store rule bin_lidar wrote (``inputs["lidar_blocks"]``)
    when it has that CRS and block size, else binned here from ``inputs["lidar"]``."""
    folder = inputs.get("lidar_blocks")
    if folder:
        store, meta = PointBlockStore.open(folder, prefix=LIDAR_PREFIX)
        store_crs = pyproj.CRS.from_wkt(meta["crs_wkt"])
        if store_crs.equals(crs) and store.block_size_m == block_size_m:
            log.info("LiDAR: %d points binned by bin_lidar in %s", store.count, folder)
            return store
        log.warning("the LiDAR in %s is binned in %s / %.0f m blocks, the cloud is in %s / "
                    "%.0f m: binning it again", folder, store_crs.name, store.block_size_m,
                    crs.name, block_size_m)
    return bin_lidar(scratch, inputs["lidar"], crs, area.get("lidar_crs"), block_size_m)


def srtm_heights(dem, xyz, crs):
    """(N,) SRTM height [m, ellipsoidal] at each point's (x, y)."""
    lon, lat = transform_xy(xyz[:, 0], xyz[:, 1], crs, 4326)
    return sample_dem(dem, lon, lat)


def bin_points(scratch, path, dem, block_size_m):
    """The reconstructed cloud binned with its SRTM heights and indices, and its xyz and
    KEPT_FIELDS as columns in file order: (crs, store, {name: column or empty array})."""
    crs, _, chunks = read_point_chunks(path, chunk_points=EVAL_CHUNK_POINTS, with_extra=True)
    store = scratch.store("points", block_size_m, POINT_COLUMNS)
    kept = {"xyz": scratch.column("xyz", width=3)}
    for xyz, extra in chunks:
        for k in KEPT_FIELDS:
            if k in extra and k not in kept:
                kept[k] = scratch.column(k, np.asarray(extra[k]).dtype)
            if k in kept:
                kept[k].append(extra[k])
        kept["xyz"].append(xyz)
        index = np.arange(store.count, store.count + len(xyz), dtype=np.float64)
        store.add(np.column_stack([xyz, srtm_heights(dem, xyz, crs), index]))
    return crs, store, {k: kept.get(k, np.zeros(0)) for k in ("xyz", *KEPT_FIELDS)}


def bin_filtered(scratch, path, crs, block_size_m):
    """The SRTM-filtered cloud in ``crs``, binned with its indices."""
    fcrs, _, chunks = read_point_chunks(path, chunk_points=EVAL_CHUNK_POINTS)
    store = scratch.store("filtered", block_size_m, FILTERED_COLUMNS)
    for xyz in chunks:
        index = np.arange(store.count, store.count + len(xyz), dtype=np.float64)
        store.add(np.column_stack([reproject_points(xyz, fcrs, crs), index]))
    return store


def evaluate_files(inputs: dict, outputs: dict, *, cfg: dict, area: dict, cost: str,
                   workers: int = 1, tmp_root: str | os.PathLike | None = None) -> dict:
    """Evaluate one cost's clouds against the LiDAR from files to files; returns the report.

    Parameters
    ----------
    inputs : paths ``points`` (the reconstructed cloud, LAS / LAZ with a projected CRS in
        metres, ellipsoidal heights, optional ``sar_row`` / ``sar_col``), ``filtered`` (the
        SRTM-filtered cloud), ``lidar`` (the reference; reprojected to the cloud's CRS) and
        ``srtm`` (the DEM, read by :func:`saropt.io.dem.read_dem`); optional
        ``lidar_blocks``, the LiDAR binned by :func:`bin_lidar_files` (used when its CRS and
        block size are the cloud's, else the LiDAR is binned again here).
    outputs : paths ``accuracy`` (the report, JSON), ``distances`` (npz: ``xyz`` (N, 3) and
        ``sar_row`` / ``sar_col`` (N,) of the cloud in file order, empty when absent, and the
        arrays of :func:`saropt.evaluation.stream.streamed_accuracy_report`) and ``summary``
        (``{"accuracy": {cost: {...}}}``).
    cfg : the validated ``evaluation`` config: ``knn`` (neighbours of a plane),
        ``near_threshold_m`` [m] and ``block_size_m`` (ground block [m]).
    area : the area config; ``lidar_crs`` (optional) for a LiDAR file without a CRS.
    cost : the matching cost of the clouds, written into the report.
    workers : threads of the kd-tree queries.
    tmp_root : folder of the temporary block files; default the folder of
        ``outputs["accuracy"]`` (created when missing).

    Returns
    -------
    dict
        The report written to ``accuracy``: ``cost``, ``crs_epsg``, ``lidar_points`` and the
        streamed report's figures (``points``, ``original``, ``filtered``, ``srtm``,
        ``original_cloudcompare``, ``rmse_xyz_m``, ``table5``, ``near_fraction``, ...).

    Raises
    ------
    saropt.errors.InputError
        An empty cloud, a LiDAR that does not cover the cloud, a missing CRS.
    """
    block_size_m = float(cfg["block_size_m"])
    if not tmp_root:
        tmp_root = Path(outputs["accuracy"]).parent
        tmp_root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="evaluate_lidar_", dir=tmp_root) as tmp:
        scratch = ScratchFolder(tmp)
        crs, points, kept = bin_points(scratch, inputs["points"], read_dem(inputs["srtm"]),
                                       block_size_m)
        filtered = bin_filtered(scratch, inputs["filtered"], crs, block_size_m)
        lidar = binned_lidar(scratch, inputs, crs, area, block_size_m)
        report, arrays = streamed_accuracy_report(
            points, filtered, lidar, scratch, k=cfg["knn"],
            near_threshold_m=cfg["near_threshold_m"], workers=workers)
        # the cloud's CRS is 3-D (UTM + ellipsoidal height): the EPSG code of its UTM zone
        report = {"cost": cost, "crs_epsg": horizontal_epsg(crs), "lidar_points": int(lidar.count),
                  **report}
        write_json(outputs["accuracy"], report)
        with atomic_path(outputs["distances"]) as out, open(out, "wb") as fh:
            write_npz(fh, {**kept, **arrays})
        log.info("scratch folder: %.0f MB", scratch.nbytes() / 1e6)
    part = {k: {q: report[k][q] for q in SUMMARY_QUANTILES} for k in SUMMARY_SETS}
    write_json(outputs["summary"], {"accuracy": {cost: {
        "points": report["points"], **part,
        "filtered_points": report["filtered"]["points"],
        "rmse_xyz_m": report["rmse_xyz_m"], "table5": report["table5"],
        "near_fraction": report["near_fraction"],
    }}})
    log.info("%s: median |d| %.3f m over %d points", cost, report["original"]["q50"], report["points"])
    return report
