"""The SAR model and RPC fit on real orbits (target ``validation``): the entry point of rule
validate_sar_rpc.

Cases (files in resources/validation, see its README):

- ``s1_stripmap``: Sentinel-1A StripMap S3 SLC annotation; the rigorous model against the
  945-point ESA geolocation grid (line / range sample), then an RPC fitted over the grid's
  full height range (0 .. 1642 m), checked on its own check points and on the grid.
- ``iceye_grd``: ICEYE-X9 spotlight GRD metadata; the rigorous model against the 810 GCPs
  (line / GRD pixel), then an RPC over the GCPs' height range.

:func:`validate_sar_rpc_files` writes each case's RPC (``sar.rpc.json``) and one CSV row per
case.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from saropt.io.atomic import write_text
from saropt.io.iceye import read_iceye_geotiff
from saropt.io.rpc_writers import write_rpb, write_rpc_json
from saropt.io.sentinel1 import grid_image_coordinates, read_s1_annotation
from saropt.rpcfit import fit_rpc
from saropt.io.tables import rows_csv

log = logging.getLogger(__name__)

#: the file of each case, relative to the resource folder
CASE_FILES = {
    "s1_stripmap": "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml",
    "iceye_grd": "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif",
}


def load_case(case: str, resource_dir):
    """(model, lon, lat, h, row_ref, col_ref) of a validation case.

    Parameters
    ----------
    case : a key of :data:`CASE_FILES`.
    resource_dir : the folder holding the case files.

    Returns
    -------
    tuple
        The rigorous model and the reference points: (n,) longitude, latitude [deg], height
        [m, ellipsoidal] and their reference image coordinates row (line), col (sample) [px].
    """
    path = Path(resource_dir) / CASE_FILES[case]
    if case == "s1_stripmap":
        model, meta = read_s1_annotation(path)
        g = meta["geolocation_grid"]
        row_ref, col_ref = grid_image_coordinates(model, g)
        return model, g["longitude"], g["latitude"], g["height"], row_ref, col_ref
    model, meta = read_iceye_geotiff(path)
    g = meta["gcps"]
    return model, g["lon"], g["lat"], g["height"], g["row"], g["col"]


def _abs_max(a):
    return float(np.abs(a).max())


def validate_case(case: str, resource_dir, cfg: dict, rpc_json, rpb=None) -> dict:
    """Check one case's rigorous model on its reference points, fit and write its RPC.

    Parameters
    ----------
    case : a key of :data:`CASE_FILES`; resource_dir : the folder holding the case files.
    cfg : the ``sar_rpc`` config (``grid_size``, ``layers``, ``regularization``); the height
        range is the reference points'.
    rpc_json : where the fitted RPC is written (JSON, GDAL keys); rpb : and as .RPB (GDAL's
        sidecar format), or None.

    Returns
    -------
    dict
        One table row: the model's and the RPC's differences to the reference [px], the
        fit report's VGCP / check figures.
    """
    model, lon, lat, h, row_ref, col_ref = load_case(case, resource_dir)
    row, col = model.project(lon, lat, h)
    rpc, report = fit_rpc(model, height_range=(float(h.min()), float(h.max())),
                          grid_size=int(cfg["grid_size"]), layers=int(cfg["layers"]),
                          regularization=cfg["regularization"])
    write_rpc_json(rpc_json, rpc)
    if rpb is not None:
        write_rpb(rpb, rpc)
    r_rpc, c_rpc = rpc.project(lon, lat, h)
    s = report.summary()
    out = {
        "case": case, "n_reference_points": int(lon.size),
        "height_min_m": float(h.min()), "height_max_m": float(h.max()),
        "model_line_mean": float(np.mean(row - row_ref)),
        "model_line_max_abs": _abs_max(row - row_ref),
        "model_sample_mean": float(np.mean(col - col_ref)),
        "model_sample_max_abs": _abs_max(col - col_ref),
        "rpc_vs_reference_line_max_abs": _abs_max(r_rpc - row_ref),
        "rpc_vs_reference_sample_max_abs": _abs_max(c_rpc - col_ref),
    }
    out.update({k: s[k] for k in (
        "vgcp_row_std_px", "vgcp_col_std_px", "check_row_std_px", "check_col_std_px",
        "check_row_rmse_px", "check_col_rmse_px", "check_max_px", "n_vgcp", "n_check",
        "regularization")})
    log.info("%s: %s", case, out)
    return out


def to_csv(rows: list[dict]) -> str:
    """The validation table as CSV text: the first row's keys as header, floats as ``%.6e``."""
    return rows_csv(rows, ".6e")


def validate_sar_rpc_files(resource_dir, outputs: dict, *, cases, cfg: dict) -> list[dict]:
    """Validate the cases from their files and write the RPCs and the table; returns the rows.

    Parameters
    ----------
    resource_dir : the folder holding the case files (:data:`CASE_FILES`).
    outputs : ``rpcs``, one RPC JSON path per case in the order of ``cases``, ``rpbs`` (the
        same RPCs as .RPB, same order; optional) and ``table`` (CSV, one row per case).
    cases : the case names, keys of :data:`CASE_FILES`.
    cfg : the ``sar_rpc`` config (``grid_size``, ``layers``, ``regularization``).

    Returns
    -------
    list of dict
        One row per case (:func:`validate_case`), in the order of ``cases``.
    """
    rpbs = outputs.get("rpbs") or [None] * len(cases)
    rows = [validate_case(c, resource_dir, cfg, p, b)
            for c, p, b in zip(cases, outputs["rpcs"], rpbs)]
    write_text(outputs["table"], to_csv(rows))
    return rows
