"""The scene part of the summary from files to files (paper 3.1, Fig 8): the entry point of
rule scene_truth.

:func:`scene_truth_files` renders the optical image in the preprocessed SAR geometry through
the truth DSM (what a perfect matcher would see; the DSM read by windows,
:func:`saropt.scene.truth_blocks.optical_in_sar_blocks`), with the mask of what both sensors
see, the truth height per SAR pixel and the surface crossings of each pixel's range-Doppler
locus; then the pair's correlation and mutual information
(:func:`saropt.scene.truth.pair_statistics`), window matchability, speckle CV and the realism
check against real urban pairs (:mod:`saropt.scene.realism`), and Fig 8.
"""

from __future__ import annotations

import json
import logging

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.raster import read_raster, write_raster
from saropt.io.raster_windows import raster_info
from saropt.io.terrasarx import read_tsx_annotation
from saropt.matchability import summary as matchability_summary
from saropt.matchability import window_matchability
from saropt.plots.scene import plot_pair_in_sar
from saropt.preprocess.resample import speckle_cv
from saropt.scene.geometry import GridSpec
from saropt.scene.realism import REAL_PAIRS_MEASURED, check_realism
from saropt.scene.truth import pair_statistics
from saropt.scene.truth_blocks import optical_in_sar_blocks
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.streaming.windows import strips

log = logging.getLogger(__name__)

RANGE_STRIP_ROWS = sizes.TRUTH_RANGE_STRIP_ROWS  # saropt.streaming.sizes
#: half size of the Fig 8 panel around a changed building [px]
CHANGE_PANEL_HALF_PX = 40


def dsm_reader(path: str):
    """The truth DSM by windows, its range from one pass over row strips.

    Parameters
    ----------
    path : a single-band raster of heights [m] (NaN: none).

    Returns
    -------
    read_dsm : callable
        ``read_dsm(i0, i1, j0, j1)`` -> float32 array (i1 - i0, j1 - j0): rows i0:i1 and
        columns j0:j1 of the DSM.
    range : tuple of numpy.float32
        (min, max) height of the whole DSM [m], NaN ignored.
    shape : tuple of int
        (rows, cols) of the DSM [cells].
    """
    def read(i0, i1, j0, j1):
        return read_raster(path, window=(i0, i1, j0, j1))[0].astype(np.float32, copy=False)

    rows, cols = (int(v) for v in raster_info(path)["shape"])
    lo, hi = np.float32(np.inf), np.float32(-np.inf)
    for a, b in strips(rows, RANGE_STRIP_ROWS):
        strip = read(a, b, 0, cols)
        lo, hi = min(lo, np.nanmin(strip)), max(hi, np.nanmax(strip))
    return read, (lo, hi), (rows, cols)


def change_site_box(sar_model, shape, change):
    """The Fig 8 panel around the first building absent at one date that fits the image.

    Parameters
    ----------
    sar_model : the preprocessed SAR model (``project(lon, lat, h) -> (row, col)``).
    shape : (rows, cols) of the SAR image [px].
    change : ``truth["change"]`` of the scene (``absent_sites``: dicts with ``lon``, ``lat``
        [deg], ``h`` [m], ``id``, ``epoch_absent``), or None.

    Returns
    -------
    tuple or None
        ((row0, row1, col0, col1), label): a box of half size CHANGE_PANEL_HALF_PX [px]
        around the site's SAR pixel, inside the image; None when no site's box fits.
    """
    for site in (change or {}).get("absent_sites", []):
        r, c = sar_model.project(site["lon"], site["lat"], site["h"])
        r, c, h = int(round(float(r))), int(round(float(c))), CHANGE_PANEL_HALF_PX
        if h <= r < shape[0] - h and h <= c < shape[1] - h:
            return ((r - h, r + h, c - h, c + h),
                    f"building {site['id']} absent at the {site['epoch_absent']} date")
    return None


def scene_truth_files(inputs: dict, outputs: dict, *, area: dict) -> dict:
    """The pair in SAR geometry through the truth, its statistics and Fig 8; returns them.

    Parameters
    ----------
    inputs : paths ``sar``, ``sar_annotation``, ``optical`` (the preprocessed pair),
        ``truth_dsm`` (ellipsoidal heights on truth.json's grid), ``truth`` (truth.json of
        generate_scene: the grid, the optical RPC bias [px], both sensors' ``to_sensor_enu``).
    outputs : paths ``coregistered`` (4-band float32 GeoTIFF in SAR geometry: optical grey
        value, seen by both (1/0), truth height [m ellipsoidal], surface crossings; NaN
        none), ``summary`` (JSON ``{"scene": {...}}``), ``figure`` (Fig 8, PNG).
    area : the area config (``name`` for the figure's title).

    Returns
    -------
    dict
        the ``scene`` statistics as written: correlation, mutual information [bits],
        matchability, visible / imaged / layover fractions, speckle CV, generation figures,
        ``realism`` (:func:`saropt.scene.realism.check_realism`) and ``change``.

    Raises
    ------
    saropt.errors.InputError
        the truth DSM's shape is not truth.json's grid.
    """
    with open(inputs["truth"]) as f:
        truth = json.load(f)
    sar_model, _ = read_tsx_annotation(inputs["sar_annotation"])
    sar, _ = read_raster(inputs["sar"])
    opt, opt_meta = read_raster(inputs["optical"])
    b = truth["optical_rpc_bias_px"]
    opt_true = BiasCorrectedModel(opt_meta["rpc"], ImageBias.shift(b["row"], b["col"]))
    grid = GridSpec(**{k: (tuple(v) if k == "shape" else v) for k, v in truth["grid"].items()})  # type: ignore[arg-type]  # JSON
    # the DSM by windows: memory follows the SAR blocks, not the DSM (saropt.scene.truth_blocks)
    read_dsm, dsm_range, shape = dsm_reader(inputs["truth_dsm"])
    if tuple(shape) != tuple(grid.shape):
        raise InputError(f"truth DSM is {shape[0]} x {shape[1]}, truth.json's grid "
                         f"{grid.shape[0]} x {grid.shape[1]}", path=inputs["truth_dsm"],
                         field="grid.shape")
    img, mask, height, crossings = optical_in_sar_blocks(
        read_dsm, dsm_range, grid, sar_model, opt_true, opt,
        np.array(truth["sar"]["to_sensor_enu"]), np.array(truth["optical"]["to_sensor_enu"]))
    del opt
    write_raster(outputs["coregistered"],
                 np.stack([img, mask.astype(np.float32), height, crossings.astype(np.float32)]),
                 nodata=float("nan"), tags={"BAND_1": "optical grey value in SAR geometry",
                                            "BAND_2": "seen by both sensors (1) or not (0)",
                                            "BAND_3": "truth height [m ellipsoidal]",
                                            "BAND_4": "surface crossings of the pixel's "
                                                      "range-Doppler locus (> 1: layover)"})
    log.info("coregistered pair written")
    stats = pair_statistics(sar, img, mask)
    log.info("pair statistics done")
    match = matchability_summary(window_matchability(sar, img, np.asarray(mask) > 0))
    stats.update({"census_matchability": match["census_matchability"],
                  "mi_matchability": match["mi_matchability"],
                  "matchability_windows": match["windows"],
                  "matchability_protocol": match["protocol"]})
    log.info("window matchability done")
    sar_cv = speckle_cv(sar)
    log.info("speckle CV done")
    hit = np.isfinite(height)
    stats.update({
        "both_visible_fraction": float(mask.mean()),
        "imaged_fraction": float(hit.mean()),
        "layover_fraction": float((crossings > 1).mean()),
        "sar_cv_preprocessed": sar_cv,
        "sar_single_look_cv_homogeneous": truth.get("sar_speckle", {}).get("homogeneous_cv"),
        "real_urban_pairs": {"correlation": [0.09, 0.25], "mutual_information_bits": [0.05, 0.16],
                             **REAL_PAIRS_MEASURED},
        "generation_seconds": truth.get("timings_s", {}).get("total_s"),
        "generation_peak_memory_mb": truth.get("peak_memory_mb"),
        "optical_rpc_fit_check_max_px": truth.get("optical_rpc_fit", {}).get("check_max_px"),
        "optical_rpc_bias_px": b,
        "sar_incidence_deg": truth["sar"].get("incidence_deg"),
        "optical_off_nadir_deg": truth["optical"].get("off_nadir_deg"),
    })
    stats["realism"] = check_realism(stats)
    stats["change"] = truth.get("change")
    write_json(outputs["summary"], {"scene": stats})
    plot_pair_in_sar(outputs["figure"], sar, img, mask, height,
                     change_box=change_site_box(sar_model, sar.shape, truth.get("change")),
                     title=f"{area.get('name', '')}: pair in SAR geometry, correlation "
                           f"{stats['correlation'] or float('nan'):.3f}, MI "
                           f"{stats['mutual_information_bits'] or float('nan'):.3f} bits")
    log.info("scene truth: %s", stats)
    return stats
