"""The matching stage from files to files (paper 2.4, 3.5): the entry point of rule match.

:func:`match_files` reads the preprocessed SAR and optical images and their (fitted /
adjusted) RPCs, takes the search centre from SRTM (``height_source: srtm``) or the area's
mean height, runs :func:`~saropt.matching.epipolar_volume.match_epipolar` with one cost, and
writes, in SAR geometry: ``height`` (float32, m above the ellipsoid, every left-right
consistent height, NaN none), ``disparity`` (float32, optical px along the curve from the
search centre), ``confidence`` (float32, the combined score of
:mod:`saropt.matching.confidence`, 0..1, NaN where no height), ``valid`` (uint8: consistent
and at least ``confidence_min`` confident, the pixels reconstruction keeps), ``summary`` (``{"matching": {cost: {...}}}``, with the height error against
``truth_dsm`` when given) and, optionally, ``figure``.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from saropt.io.atomic import write_json
from saropt.errors import InputError
from saropt.io.dem import dem_extent_lonlat, read_dem, sample_dem
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_readers import read_rpc
from saropt.matching.epipolar_volume import height_map_summary, match_epipolar, params_from_config
from saropt.matching.projection_grid import base_height_map

log = logging.getLogger(__name__)

#: least share of the SAR scene's ground a DEM must cover to centre the search [-]
MIN_DEM_COVERAGE = 0.9
#: nodes per side of the grid the DEM coverage is checked on [-]
COVERAGE_NODES = 21


def read_image(path):
    """(pixels, valid mask) of band 1: non-finite and nodata pixels are not valid."""
    arr, meta = read_raster(path)
    valid = np.isfinite(arr) if arr.dtype.kind == "f" else np.ones(arr.shape, bool)
    if meta["nodata"] is not None and np.isfinite(meta["nodata"]):
        valid &= arr != meta["nodata"]
    return arr, valid


def check_dem_coverage(dem, sar_rpc, shape, height_m: float, *, path=None) -> float:
    """Share [-] of the SAR scene's ground (a grid of :data:`COVERAGE_NODES` x
    :data:`COVERAGE_NODES` pixels localized at ``height_m``) where the DEM has a height;
    raise :class:`InputError` naming ``path``, the DEM's extent and the scene's when it is
    below :data:`MIN_DEM_COVERAGE` (matching would fall back to the mean height there)."""
    r = np.linspace(0.0, shape[0] - 1.0, COVERAGE_NODES)
    c = np.linspace(0.0, shape[1] - 1.0, COVERAGE_NODES)
    rr, cc = np.meshgrid(r, c, indexing="ij")
    lon, lat = sar_rpc.localize(rr, cc, np.full(rr.shape, float(height_m)), check_validity=False)
    share = float(np.mean(np.isfinite(sample_dem(dem, lon, lat))))
    if share < MIN_DEM_COVERAGE:
        lo0, lo1, la0, la1 = dem_extent_lonlat(dem)
        raise InputError(
            f"the DEM covers {share:.0%} of the SAR scene's ground (DEM posts lon {lo0:.5f}.."
            f"{lo1:.5f}, lat {la0:.5f}..{la1:.5f}; the scene lon {np.min(lon):.5f}.."
            f"{np.max(lon):.5f}, lat {np.min(lat):.5f}..{np.max(lat):.5f}); expected at least "
            f"{MIN_DEM_COVERAGE:.0%} (a DEM of another place, or too small)", path=path,
            field="extent")
    return share


def search_centre(sar_rpc, shape, dem, mean_height_m, height_source: str, *, dem_path=None):
    """(search centre, mean height) [m]: per pixel from the DEM where ``height_source`` is
    ``srtm`` and a DEM is given, else the mean height (the area's, else the DEM's mean).
    A DEM that does not cover the scene is refused (:func:`check_dem_coverage`)."""
    mean_h = mean_height_m
    if mean_h is None and dem is not None:
        mean_h = float(np.nanmean(dem.heights))
    if height_source == "srtm" and dem is not None:
        check_dem_coverage(dem, sar_rpc, shape, float(mean_h), path=dem_path)
        return base_height_map(sar_rpc, shape, lambda lo, la: sample_dem(dem, lo, la),
                               float(mean_h)), mean_h
    return float(mean_h), mean_h


#: a truth height counts for the oracle rates where h = DSM(localize(r, c, h)) holds within
#: this after the fixed-point iteration [m] (layover pixels may converge on either surface)
TRUTH_CONVERGED_M = 0.25


def truth_heights(sar_rpc, shape, truth_at, mean_h: float) -> np.ndarray:
    """(H, W) per-pixel truth heights [m] in SAR geometry, NaN where the fixed point
    h = truth(localize(r, c, h)) did not converge within :data:`TRUTH_CONVERGED_M`."""
    h = base_height_map(sar_rpc, shape, truth_at, float(mean_h), spacing=1)
    rr, cc = np.indices(shape)
    lon, lat = sar_rpc.localize(rr.astype(float), cc.astype(float), h, check_validity=False)
    again = np.asarray(truth_at(lon, lat), float)
    return np.where(np.abs(again - h) <= TRUTH_CONVERGED_M, h, np.nan)


def match_files(inputs: dict, outputs: dict, *, cfg: dict, area: dict, cost: str,
                px_per_m: float | None = None) -> dict:
    """Match one cost from files to files; returns the summary figures.

    Parameters
    ----------
    inputs : paths ``sar``, ``optical``, ``sar_rpc``, ``optical_rpc``; optional ``srtm``
        (search centre) and ``truth_dsm`` (synthetic areas: height errors).
    outputs : paths ``height``, ``disparity``, ``valid``, ``summary``; optional ``figure``.
    cfg : the ``matching`` config; area : the area config (``mean_height_m``, ``name``).
    cost : ``census``, ``mi`` or ``mi_census``.
    px_per_m : the height step's parallax when the caller fixes it (tiles share the whole
        scene's), else the matcher's own.
    """
    t0 = time.perf_counter()
    sar, sar_valid = read_image(inputs["sar"])
    optical, opt_valid = read_image(inputs["optical"])
    sar_rpc, opt_rpc = read_rpc(inputs["sar_rpc"]), read_rpc(inputs["optical_rpc"])
    dem = read_dem(inputs["srtm"]) if inputs.get("srtm") else None
    # area: an area file (mean_height_m required there) or a library caller's partial dict;
    # without it the search centre takes the DEM's mean
    base, mean_h = search_centre(sar_rpc, sar.shape, dem, area.get("mean_height_m"),
                                 cfg["height_source"], dem_path=inputs.get("srtm"))
    params = params_from_config(cfg, cost)
    truth_at = truth_sar_px = None
    if inputs.get("truth_dsm"):
        truth = read_dem(inputs["truth_dsm"])
        truth_at = lambda lo, la: sample_dem(truth, lo, la)  # noqa: E731
        truth_sar_px = truth_heights(sar_rpc, sar.shape, truth_at, float(mean_h))
    log.info("matching %s: SAR %s, optical %s, %s", cost, sar.shape, optical.shape, params)
    m = match_epipolar(sar, optical, sar_rpc, opt_rpc, base_height=base,
                       halfrange_m=float(cfg["height_halfrange_m"]), params=params,
                       ref_valid=sar_valid, other_valid=opt_valid, px_per_m=px_per_m,
                       truth_height=truth_sar_px)
    consistent = m.valid
    score = (m.confidence.score if m.confidence is not None
             else np.where(consistent, 1.0, np.nan).astype(np.float32))
    cmin = float(cfg.get("confidence_min", 0.0))
    with np.errstate(invalid="ignore"):
        m.valid = consistent & (score >= cmin) if cmin > 0 else consistent
    tags = {"COST": cost, "VERTICAL_DATUM": "WGS84_ELLIPSOID"}
    write_raster(outputs["height"], m.height, nodata=np.nan, rpc=sar_rpc, tags=dict(tags, UNITS="m"))
    write_raster(outputs["disparity"], m.disparity, nodata=np.nan, rpc=sar_rpc,
                 tags=dict(tags, UNITS="optical px along the epipolar curve"))
    write_raster(outputs["valid"], m.valid.astype(np.uint8), rpc=sar_rpc,
                 tags=dict(tags, CONFIDENCE_MIN=f"{cmin:g}"))
    if outputs.get("confidence"):
        write_raster(outputs["confidence"], score.astype(np.float32), nodata=np.nan, rpc=sar_rpc,
                     tags=dict(tags, UNITS="confidence 0..1 (saropt.matching.confidence)",
                               CONFIDENCE_MIN=f"{cmin:g}"))
    summary = dict(m.info(), **height_map_summary(sar_rpc, m.height, m.valid, truth_at),
                   consistent_fraction=float(consistent.mean()), confidence_min=cmin,
                   **({"oracle": m.oracle} if m.oracle else {}),
                   height_source="srtm" if np.ndim(base) else "mean",
                   seconds=round(time.perf_counter() - t0, 2))
    write_json(outputs["summary"], {"matching": {cost: summary}})
    if outputs.get("figure"):
        from saropt.plots.matching import plot_height_map

        truth_sar = None if truth_at is None else base_height_map(
            sar_rpc, sar.shape, truth_at, float(mean_h), spacing=2)
        plot_height_map(outputs["figure"], sar, m.height, m.valid, truth=truth_sar,
                        title=f"{area.get('name', '')} matching, {cost}")
    log.info("%s: %s", cost, summary)
    return summary
