"""The SAR RPC fit from files to files (paper 2.1, 3.2, Table 2): the entry point of rule
fit_sar_rpc.

:func:`fit_sar_rpc_files` reads the (preprocessed) TerraSAR-X L1B annotation, fits a cubic
RPC00B to its range-Doppler model (:func:`saropt.rpcfit.fit_rpc`) over a VGCP cube spanning
the area's mean height + [``height_min_m``, ``height_max_m``], and writes the RPC as JSON
(GDAL keys) and as .RPB (where GDAL reads it), Table 2 as CSV and the ``sar_rpc`` summary
part.
"""

from __future__ import annotations

import logging

from saropt.io.atomic import write_json, write_text
from saropt.io.rpc_writers import write_rpb, write_rpc_json
from saropt.io.sar_products import read_sar_product
from saropt.io.vrt import RPC_ROLE_FITTED, RPC_ROLE_KEY, write_rpc_vrt
from saropt.rpcfit import fit_rpc
from saropt.io.tables import rows_csv

log = logging.getLogger(__name__)

#: tags of the delivered SAR VRT (the preprocessed amplitude with the fitted RPC)
FITTED_RPC_TAGS = {RPC_ROLE_KEY: RPC_ROLE_FITTED,
                   "RPC_NOTE": "RPC00B fitted to the range-Doppler model (sar.rpc.json / .RPB) "
                               "over ../preprocess/sar.tif"}


def table2_csv(report) -> str:
    """Table 2 (one row per point set: vgcp, check) as CSV text.

    Parameters
    ----------
    report : the fit report of :func:`saropt.rpcfit.fit_rpc` (its ``table_rows()``).

    Returns
    -------
    str
        Header and one line per row, ``\\n``-terminated; floats as ``%.6e``.
    """
    return rows_csv(report.table_rows(), ".6e")


def mean_height(area: dict, meta: dict) -> float:
    """The area's mean height [m, ellipsoidal]: the area file's, else the annotation's.

    Parameters
    ----------
    area : the area config; ``mean_height_m`` (or ``mean_height``) when set wins.
    meta : the annotation metadata of :func:`saropt.io.terrasarx.read_tsx_annotation`
        (``scene_average_height_m``).
    """
    for key in ("mean_height_m", "mean_height"):
        if area and area.get(key) is not None:
            return float(area[key])
    return float(meta["scene_average_height_m"])


def fit_sar_rpc_files(inputs: dict, outputs: dict, *, cfg: dict,
                      area: dict | None = None) -> dict:
    """Fit the SAR RPC from the annotation file and write it; returns the summary part.

    Parameters
    ----------
    inputs : path ``annotation`` (TerraSAR-X L1B XML as written by preprocess, or any SAR
        product :func:`saropt.io.sar_products.read_sar_product` reads); ``sar``
        (the image it describes) where ``outputs`` has ``vrt``.
    outputs : paths ``rpc_json`` (RPC, GDAL keys), ``rpb`` (the same RPC as .RPB),
        ``table2`` (CSV, one row per point set: vgcp, check) and ``summary``
        (``{"sar_rpc": {...}}``); optional ``vrt``: a GDAL VRT over ``inputs["sar"]`` with
        the fitted RPC.
    cfg : the ``sar_rpc`` config: ``height_min_m``, ``height_max_m`` [m, relative to the
        mean height], ``grid_size``, ``layers``, ``regularization``.
    area : the area config (``mean_height_m``); without it the annotation's scene average
        height.

    Returns
    -------
    dict
        The fit report's summary with the absolute ``height_min_m`` / ``height_max_m`` [m,
        ellipsoidal] of the VGCP cube, as written under ``sar_rpc``.
    """
    # any SAR product saropt reads: the workflow's preprocessed TerraSAR-X annotation, or a
    # raw TerraSAR-X / Sentinel-1 StripMap / SICD / ICEYE SLC product (the command line)
    model, meta = read_sar_product(inputs["annotation"])
    h0 = mean_height(area or {}, meta)
    height_range = (h0 + float(cfg["height_min_m"]), h0 + float(cfg["height_max_m"]))
    log.info("fitting %s over heights %.1f .. %.1f m (mean %.1f m)", model, *height_range, h0)
    rpc, report = fit_rpc(model, height_range=height_range, grid_size=int(cfg["grid_size"]),
                          layers=int(cfg["layers"]), regularization=cfg["regularization"])
    write_rpc_json(outputs["rpc_json"], rpc)
    write_rpb(outputs["rpb"], rpc)
    if outputs.get("vrt"):
        write_rpc_vrt(outputs["vrt"], inputs["sar"], rpc, tags=FITTED_RPC_TAGS)
    write_text(outputs["table2"], table2_csv(report))
    summary = dict(report.summary(), height_min_m=height_range[0],
                   height_max_m=height_range[1])
    write_json(outputs["summary"], {"sar_rpc": summary})
    log.info("Table 2: %s", summary)
    return summary
