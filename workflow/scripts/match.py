"""Rule match (paper 2.4, 3.5): semi-global matching of the SAR image against the optical
image along epipolar curves, one cost function (wildcards.cost) per job.

Inputs: sar, optical (preprocessed GeoTIFFs), sar_rpc, optical_rpc (adjusted) JSON, srtm
(search centre when matching.height_source is srtm), truth_dsm (synthetic areas: the
summary then reports the height error). Outputs, in SAR geometry: height.tif (float32,
m above the ellipsoid, NaN none), disparity.tif (float32, optical px along the curve from
the search centre), valid.tif (uint8) and summary_part.json {"matching": {cost: {...}}};
optionally a figure (output ``figure``: SAR, height, error against the truth).
"""

import logging
import time

import numpy as np

from saropt.io.atomic import write_json
from saropt.io.dem import read_dem, sample_dem
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_readers import read_rpc
from saropt.matching.epipolar_volume import (height_map_summary, match_epipolar,
                                             params_from_config)
from saropt.matching.projection_grid import base_height_map

log = logging.getLogger("match")


def _image(path):
    arr, meta = read_raster(path)
    valid = np.isfinite(arr) if arr.dtype.kind == "f" else np.ones(arr.shape, bool)
    if meta["nodata"] is not None and np.isfinite(meta["nodata"]):
        valid &= arr != meta["nodata"]
    return arr, valid


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from numba import set_num_threads

    set_num_threads(max(int(snakemake.threads), 1))
    cfg, area, cost = snakemake.params.cfg, snakemake.params.area, snakemake.wildcards.cost
    inp, out = snakemake.input, snakemake.output
    t0 = time.perf_counter()
    sar, sar_valid = _image(inp["sar"])
    optical, opt_valid = _image(inp["optical"])
    sar_rpc, opt_rpc = read_rpc(inp["sar_rpc"]), read_rpc(inp["optical_rpc"])
    dem = read_dem(inp["srtm"]) if inp.get("srtm") else None
    mean_h = area.get("mean_height_m")
    if mean_h is None and dem is not None:
        mean_h = float(np.nanmean(dem.heights))
    if cfg.get("height_source", "srtm") == "srtm" and dem is not None:
        base = base_height_map(sar_rpc, sar.shape, lambda lo, la: sample_dem(dem, lo, la),
                               float(mean_h))
    else:
        base = float(mean_h)
    params = params_from_config(cfg, cost)
    log.info("matching %s: SAR %s, optical %s, %s", cost, sar.shape, optical.shape, params)
    m = match_epipolar(sar, optical, sar_rpc, opt_rpc, base_height=base,
                       halfrange_m=float(cfg["height_halfrange_m"]), params=params,
                       ref_valid=sar_valid, other_valid=opt_valid,
                       px_per_m=getattr(snakemake.params, "px_per_m", None))
    tags = {"COST": cost, "VERTICAL_DATUM": "WGS84_ELLIPSOID"}
    write_raster(out["height"], m.height, nodata=np.nan, rpc=sar_rpc, tags=dict(tags, UNITS="m"))
    write_raster(out["disparity"], m.disparity, nodata=np.nan, rpc=sar_rpc,
                 tags=dict(tags, UNITS="optical px along the epipolar curve"))
    write_raster(out["valid"], m.valid.astype(np.uint8), rpc=sar_rpc, tags=tags)
    truth_at = None
    if inp.get("truth_dsm"):
        truth = read_dem(inp["truth_dsm"])
        truth_at = lambda lo, la: sample_dem(truth, lo, la)  # noqa: E731
    summary = dict(m.info(), **height_map_summary(sar_rpc, m.height, m.valid, truth_at),
                   height_source="srtm" if np.ndim(base) else "mean",
                   seconds=round(time.perf_counter() - t0, 2))
    write_json(out["summary"], {"matching": {cost: summary}})
    if out.get("figure"):               # optional: the rule may ask for a figure
        from saropt.plots.matching import plot_height_map

        truth_sar = None if truth_at is None else base_height_map(
            sar_rpc, sar.shape, truth_at, float(mean_h), spacing=2)
        plot_height_map(out["figure"], sar, m.height, m.valid, truth=truth_sar,
                        title=f"{area.get('name', '')} matching, {cost}")
    log.info("%s: %s", cost, summary)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
