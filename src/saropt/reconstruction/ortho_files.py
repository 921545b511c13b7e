"""Orthoimages from files to files: the entry point of rule orthorectify.

:func:`ortho_files` resamples the preprocessed SAR amplitude (through the fitted SAR RPC)
and the preprocessed optical image (through the adjusted optical RPC) onto one north-up
UTM grid over the filled DSM (:mod:`saropt.reconstruction.fill`: measured heights, filled
gaps, SRTM beyond), at the preprocessing spacing, so the two overlay in a GIS. For a
synthetic area it also renders both images through the truth (the rigorous SAR model, the
vendor RPC with the injected bias removed, the truth DSM) and measures each orthoimage's
shift against its truth twin by phase correlation
(:func:`saropt.reconstruction.ortho.phase_correlation_shift`), and the SAR-optical shift.
"""

from __future__ import annotations

import json
import logging

import numpy as np

from saropt.io.atomic import write_json
from saropt.io.crs import horizontal_epsg, raster_epsg
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_readers import read_rpc
from saropt.reconstruction.ortho import bilinear, cell_centres, grid_lonlat, orthorectify, phase_correlation_shift

log = logging.getLogger(__name__)

#: nodata of the orthoimages (float32; cells outside the image or without a height)
ORTHO_NODATA = -9999.0


def ortho_grid(dsm_transform, dsm_shape, spacing_m: float):
    """(transform, shape) of the ortho grid: the DSM's extent at ``spacing_m`` [m]."""
    x0, res, _, y0, _, _ = (float(v) for v in dsm_transform)
    rows = max(1, int(round(dsm_shape[0] * res / spacing_m)))
    cols = max(1, int(round(dsm_shape[1] * res / spacing_m)))
    return (x0, float(spacing_m), 0.0, y0, 0.0, -float(spacing_m)), (rows, cols)


def sample_grid(values, transform, x, y, *, nearest: bool) -> np.ndarray:
    """A north-up raster's values at easting, northing (x, y) [m]: its cell (nearest) or
    bilinear between cell centres; NaN outside."""
    x0, res, _, y0, _, _ = (float(v) for v in transform)
    r = (y0 - np.asarray(y)) / res - 0.5
    c = (np.asarray(x) - x0) / res - 0.5
    if nearest:
        r, c = np.round(r), np.round(c)
    return bilinear(values, r, c)


def _heights(path):
    a, meta = read_raster(path)
    z = a.astype(np.float64)
    if meta["nodata"] is not None:
        z[z == meta["nodata"]] = np.nan
    return z, meta


def _common_window(a: np.ndarray, b: np.ndarray) -> tuple[slice, slice]:
    """The largest box of cells finite in both images (the classic maximal rectangle: per
    row, the histogram of finite runs above it and a stack): the footprint's edges would
    otherwise correlate at zero shift."""
    both = np.isfinite(a) & np.isfinite(b)
    heights = np.zeros(both.shape[1] + 1, np.int64)
    best, box = 0, (0, both.shape[0], 0, both.shape[1])
    for r in range(both.shape[0]):
        heights[:-1] = np.where(both[r], heights[:-1] + 1, 0)
        stack: list[int] = []
        for c in range(len(heights)):
            while stack and heights[stack[-1]] >= heights[c]:
                h = int(heights[stack.pop()])
                left = stack[-1] + 1 if stack else 0
                if h * (c - left) > best:
                    best, box = h * (c - left), (r - h + 1, r + 1, left, c)
            stack.append(c)
    return slice(box[0], box[1]), slice(box[2], box[3])


def measured_shift(moving: np.ndarray, reference: np.ndarray, spacing_m: float) -> dict:
    """Phase-correlation shift of ``moving`` against ``reference`` (one grid) in metres:
    east, north and its length; the correlation peak."""
    rs, cs = _common_window(moving, reference)
    drow, dcol, peak = phase_correlation_shift(moving[rs, cs], reference[rs, cs])
    east, north = dcol * spacing_m, -drow * spacing_m
    return {"east_m": east, "north_m": north, "offset_m": float(np.hypot(east, north)),
            "peak": peak, "window_px": [rs.stop - rs.start, cs.stop - cs.start]}


def ortho_files(inputs: dict, outputs: dict, *, spacing_m: float) -> dict:
    """Write both orthoimages (and, for a synthetic area, their shifts against the truth).

    inputs : ``dsm_filled`` (band 1: heights), ``sar`` and ``optical`` (the preprocessed
    images), ``sar_rpc`` (fitted), ``optical_rpc`` (adjusted); for the truth measurement
    ``truth_dsm``, ``truth`` (truth.json: the injected bias), ``sar_annotation`` (the
    rigorous model of the preprocessed SAR image). outputs : ``sar``, ``optical``
    (float32 GeoTIFFs) and ``offsets`` (JSON). spacing_m : the ortho grid's cell [m].
    """
    z, meta = _heights(inputs["dsm_filled"])
    epsg = raster_epsg(meta)
    gt, shape = ortho_grid(meta["transform"].to_gdal(), z.shape, spacing_m)
    x, y = cell_centres(gt, shape)
    h = sample_grid(z, meta["transform"].to_gdal(), x, y, nearest=True)
    lon, lat = grid_lonlat(gt, shape, epsg)
    models = {"sar": read_rpc(inputs["sar_rpc"]), "optical": read_rpc(inputs["optical_rpc"])}
    images = {k: read_raster(inputs[k])[0].astype(np.float64) for k in ("sar", "optical")}
    orthos = {k: orthorectify(models[k], images[k], lon, lat, h) for k in models}
    for k, what in (("sar", "SAR amplitude [DN] through the fitted SAR RPC"),
                    ("optical", "optical DN through the block-adjusted optical RPC")):
        write_raster(outputs[k], np.where(np.isfinite(orthos[k]), orthos[k], ORTHO_NODATA),
                     crs=epsg, transform=gt, nodata=ORTHO_NODATA, dtype=np.float32,
                     band_descriptions=[what], units=[""],
                     tags={"SURFACE": "dsm_filled.tif band 1 (measured, filled, SRTM)",
                           "GROUND_SPACING_M": spacing_m})
    report: dict = {"grid": {"epsg": epsg, "transform": list(gt), "shape": list(shape)},
                    "sar_vs_optical": measured_shift(orthos["sar"], orthos["optical"], spacing_m),
                    "truth": None}
    if inputs.get("truth_dsm") and inputs.get("truth") and inputs.get("sar_annotation"):
        report["truth"] = _against_truth(inputs, orthos, images, lon, lat, x, y, h,
                                         spacing_m, epsg)
    write_json(outputs["offsets"], report)
    log.info("orthoimages %s at %.2f m: %s", shape, spacing_m, report)
    return report


def _against_truth(inputs, orthos, images, lon, lat, x, y, h, spacing_m, epsg) -> dict:
    """Each orthoimage against its twins rendered through the true sensor models: over the
    same surface (``same_surface``: the delivered geometry alone, the fitted SAR RPC and
    the adjusted optical RPC against the truth) and over the truth DSM (``truth_surface``:
    geometry and surface; a SAR image moves by the height error / tan(incidence), 2.4 m per
    metre at 23 degrees, so its twin correlates weakly where the DSM is wrong)."""
    from saropt.io.terrasarx import read_tsx_annotation
    from saropt.sensors.bias import BiasCorrectedModel, ImageBias

    with open(inputs["truth"]) as f:
        b = json.load(f)["optical_rpc_bias_px"]
    vendor = read_raster(inputs["optical"], window=(0, 1, 0, 1))[1]["rpc"]
    vendor.shape = images["optical"].shape
    truth_models = {"sar": read_tsx_annotation(inputs["sar_annotation"])[0],
                    "optical": BiasCorrectedModel(vendor, ImageBias.shift(b["row"], b["col"]))}
    tz, tmeta = _heights(inputs["truth_dsm"])
    if tmeta["crs"] is not None and horizontal_epsg(tmeta["crs"]) != epsg:
        import pyproj

        t = pyproj.Transformer.from_crs(4326, tmeta["crs"].to_wkt(), always_xy=True)
        x, y = (np.asarray(v) for v in t.transform(lon, lat))
    surfaces = {"same_surface": h,
                "truth_surface": sample_grid(tz, tmeta["transform"].to_gdal(), x, y, nearest=False)}
    out: dict = {}
    for name, surface in surfaces.items():
        part: dict = {k: measured_shift(orthos[k], orthorectify(m, images[k], lon, lat, surface), spacing_m)
                for k, m in truth_models.items()}
        part["sar_minus_optical_m"] = float(np.hypot(
            part["sar"]["east_m"] - part["optical"]["east_m"],
            part["sar"]["north_m"] - part["optical"]["north_m"]))
        out[name] = part
    return out
