"""The reconstruction stage from files to files (paper 3.5, Fig 17): the entry point of rule
reconstruct (untiled).

:func:`reconstruct_files` reads the SAR height map of one cost and its validity mask, makes
one ground point per valid pixel with a finite height
(:func:`~saropt.reconstruction.points.points_from_height_map`), checks them by intersecting
the SAR and optical rays (:func:`~saropt.reconstruction.points.two_ray_check`), and writes the
UTM point cloud (LAZ), the DSM gridded from it (float32 GeoTIFF, ellipsoidal heights,
``DSM_NODATA`` where no point falls) and the summary ``{"reconstruction": {cost: {...}}}``.
"""

from __future__ import annotations

import logging

import numpy as np
from affine import Affine

from saropt.io.atomic import write_json
from saropt.io.crs import ellipsoidal_crs
from saropt.io.las import write_points
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_readers import read_rpc
from saropt.reconstruction.points import DSM_NODATA, grid_dsm, points_from_height_map, two_ray_check
from saropt.reconstruction.products import POINT_DESCRIPTIONS, SarIntensity, describe_dsm, point_notes

log = logging.getLogger(__name__)


def reconstruct_files(inputs: dict, outputs: dict, *, cfg: dict, area: dict, cost: str) -> dict:
    """Reconstruct one cost's height map from files to files; returns the summary figures.

    Parameters
    ----------
    inputs : paths ``height`` (SAR geometry, m above the WGS84 ellipsoid; NaN or the
        raster's nodata: none), ``valid`` (SAR geometry, non-zero: matched), ``sar_rpc`` and
        ``optical_rpc`` (the fitted SAR and the adjusted optical RPC); optional ``sar`` (the
        preprocessed SAR amplitude: the points' LAS intensity).
    outputs : paths ``points`` (LAZ in the area's UTM zone with ellipsoidal heights (3-D
        CRS), the per-point SAR row / column, cost id and quality, described in the file),
        ``dsm`` (GeoTIFF, its 3-D CRS in the ``.aux.xml`` sidecar) and ``summary`` (JSON).
    cfg : the ``reconstruction`` config: ``intersection_tolerance_m`` (the two-ray check's
        stopping tolerance [m]) and ``dsm_resolution_m`` (DSM cell size [m]).
    area : the area config; ``utm_epsg`` (optional) fixes the cloud's CRS, else the UTM zone
        of the cloud's centre.
    cost : the matching cost the height map came from (``census``, ``mi``, ``mi_census``).

    Returns
    -------
    dict
        What the summary holds under ``reconstruction / cost``: ``points``, ``valid_pixels``,
        ``epsg``, ``two_ray_check``, ``dsm_resolution_m``, ``dsm_shape`` (rows, cols) and
        ``dsm_valid_cells``.

    Raises
    ------
    saropt.errors.InputError
        When no pixel is valid, or none can be localized with the SAR model.
    """
    height, hmeta = read_raster(inputs["height"])
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_raster(inputs["valid"])
    sar = read_rpc(inputs["sar_rpc"])
    optical = read_rpc(inputs["optical_rpc"])

    conf = read_raster(inputs["confidence"])[0] if inputs.get("confidence") else None
    cloud = points_from_height_map(sar, height, valid != 0, cost=cost, confidence=conf,
                                   epsg=area.get("utm_epsg"))
    check = two_ray_check(sar, optical, cloud, tolerance_m=cfg["intersection_tolerance_m"])
    intensity, scale = None, None
    if inputs.get("sar"):
        with SarIntensity(inputs["sar"]) as sar_amp:
            intensity = sar_amp.values(cloud.extra["sar_row"], cloud.extra["sar_col"])
            scale = sar_amp.scale
    write_points(outputs["points"], cloud.xyz, crs=ellipsoidal_crs(cloud.epsg), extra=cloud.extra,
                 intensity=intensity,
                 descriptions={k: v for k, v in POINT_DESCRIPTIONS.items() if k in cloud.extra},
                 notes=point_notes(scale))

    dsm, gt = grid_dsm(cloud.xyz, cfg["dsm_resolution_m"])
    write_raster(outputs["dsm"], np.where(np.isfinite(dsm), dsm, DSM_NODATA).astype(np.float32),
                 crs=cloud.epsg, transform=Affine.from_gdal(*gt), nodata=DSM_NODATA,
                 tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    describe_dsm(outputs["dsm"], cloud.epsg)
    summary = {
        "points": int(len(cloud.xyz)),
        "valid_pixels": int(np.count_nonzero((valid != 0) & np.isfinite(height))),
        "epsg": cloud.epsg,
        "two_ray_check": check,
        "dsm_resolution_m": float(cfg["dsm_resolution_m"]),
        "dsm_shape": list(dsm.shape),
        "dsm_valid_cells": int(np.isfinite(dsm).sum()),
    }
    write_json(outputs["summary"], {"reconstruction": {cost: summary}})
    log.info("%s: %d points, DSM %s", cost, len(cloud.xyz), dsm.shape)
    return summary
