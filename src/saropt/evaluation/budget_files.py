"""Rule error_budget from files to files: the matcher's error budget and the
accuracy-completeness curve of every cost against the truth (synthetic areas;
:mod:`saropt.evaluation.error_budget`)."""

from __future__ import annotations

import logging

import numpy as np

from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.raster import read_raster

from saropt.evaluation.error_budget import error_budget, surface_distance, surface_span

log = logging.getLogger(__name__)

#: bands of scene/truth_optical_in_sar.tif
TRUTH_BANDS = 4


def _read_truth(path) -> np.ndarray:
    import rasterio

    with rasterio.open(path) as ds:
        if ds.count != TRUTH_BANDS:
            raise InputError(f"expected {TRUTH_BANDS} bands (optical, seen by both, truth "
                             f"height, crossings), got {ds.count}", path=path, field="bands")
        return ds.read().astype(np.float64)


def error_budget_files(inputs: dict, outputs: dict, *, costs) -> dict:
    """inputs: ``truth`` (scene/truth_optical_in_sar.tif) and per cost ``height_{cost}``,
    ``valid_{cost}``, ``confidence_{cost}`` (matching/{cost}/...); outputs: ``summary``
    (``{"error_budget": {cost: ...}}``), ``figure`` (the accuracy-completeness curves).
    With ``sar_rpc`` and ``truth_dsm`` also the share of matched points on a truth surface
    (:func:`saropt.evaluation.error_budget.surface_distance`)."""
    truth = _read_truth(inputs["truth"])
    sar_rpc = span = None
    if inputs.get("sar_rpc") and inputs.get("truth_dsm"):
        from saropt.io.dem import read_dem
        from saropt.io.rpc_readers import read_rpc

        sar_rpc, span = read_rpc(inputs["sar_rpc"]), surface_span(read_dem(inputs["truth_dsm"]))
    budgets = {}
    for cost in costs:
        h, _ = read_raster(inputs[f"height_{cost}"])
        if h.shape != truth.shape[1:]:
            raise InputError(f"height map is {h.shape}, the truth {truth.shape[1:]}",
                             path=inputs[f"height_{cost}"], field="shape")
        v, _ = read_raster(inputs[f"valid_{cost}"])
        c, _ = read_raster(inputs[f"confidence_{cost}"])
        d = None if span is None else surface_distance(sar_rpc, h, span)
        budgets[cost] = error_budget(h, v != 0, c, truth, d)
        log.info("%s: kept %s, curve AUC %s", cost, budgets[cost]["kept"]["median_abs_height_error_m"],
                 budgets[cost]["curve"]["auc"])
    write_json(outputs["summary"], {"error_budget": budgets})
    if outputs.get("figure"):
        from saropt.plots.matching import plot_accuracy_completeness

        plot_accuracy_completeness(outputs["figure"], budgets)
    return budgets
