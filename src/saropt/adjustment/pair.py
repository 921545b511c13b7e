"""The adjustment stage from files to files (paper 2.3, 3.4; Tables 3-4, Fig 15): the entry
point of rule adjust_optical_rpc.

The SAR RPC is fixed. Tie points (manual, from the CSV) get heights (``height_source``:
``mean`` the area's mean; ``lidar`` / ``srtm`` where their SAR ray meets that surface, the
root nearest to the SAR-optical triangulation, the mean where it meets none; ``column``
the CSV's ``height_m``), and the optical bias (shift or affine) is estimated by iterative least
squares with outlier removal. Check points give Table 4 (Eq. 44) before and after
(:mod:`saropt.adjustment.check_points`: LiDAR heights, else the CSV's or the DEM's).
Optionally, automatic tie points are found and adjusted the same way (robustly)
and reported beside the manual result; when they are reliable (and ``auto_combine``) the
written RPC comes from one adjustment of both groups, each weighted by its own sigma0.

A real area may lack some inputs (:mod:`saropt.area_products`): without a LiDAR,
``height_source: lidar`` resolves to ``srtm``; without manual tie points the automatic ones
alone give the estimate (:class:`~saropt.errors.TiePointError` when too few are reliable);
without check points Table 4 says "not measured". Nothing is written when the adjustment
fails (too few tie points, no convergence).
"""

from __future__ import annotations

import json
import logging

import numpy as np

from saropt.adjustment.automatic import AUTO_MIN_POINTS, automatic, candidate_kwargs
from saropt.adjustment.check_points import check_point_figures
from saropt.adjustment.registration_pair import register_pair, registration_surface
from saropt.adjustment.estimate import adjust_optical_rpc, combine_groups, table3_rows
from saropt.adjustment.surface_heights import point_heights
from saropt.adjustment.surfaces import load_surfaces, mean_height, query_pixels
from saropt.adjustment.tiepoints.match import tie_point_candidates
from saropt.area_products import resolve_height_source
from saropt.errors import InputError, TiePointError
from saropt.io.atomic import write_json, write_text
from saropt.io.points import read_points
from saropt.io.raster import read_raster
from saropt.io.raster_windows import WindowReader, raster_info
from saropt.io.rpc_writers import write_rpb, write_rpc_json
from saropt.io.vrt import RPC_ROLE_ADJUSTED, RPC_ROLE_KEY, write_rpc_vrt
from saropt.plots.adjustment import plot_tie_point_residuals
from saropt.summary import NOT_MEASURED_KEY
from saropt.io.rpc_readers import read_rpc
from saropt.io.tables import rows_csv

log = logging.getLogger(__name__)

#: rounds of (tie-point heights from the surface, adjustment) at most, and their stop [m]
HEIGHT_ITERATIONS = 4
HEIGHT_TOL_M = 0.01
#: Table 3 and the summary of an area left unadjusted (adjustment.vendor_rpc_fallback)
NOT_ADJUSTED_NOTE = "not adjusted (too few reliable tie points): the vendor RPC"
#: tags of the delivered optical VRT (the preprocessed pixels with the adjusted RPC)
ADJUSTED_RPC_TAGS = {RPC_ROLE_KEY: RPC_ROLE_ADJUSTED,
                     "RPC_NOTE": "block-adjusted optical RPC (optical_adjusted.rpc.json / .RPB) "
                                 "over ../preprocess/optical.tif, whose own RPC is the vendor's"}


def adjust_pair(inputs: dict, outputs: dict, cfg: dict, area: dict | None = None, *,
        whole_lidar: bool = False, whole_images: bool = False) -> dict:
    """The adjustment from files to files; returns the summary figures.

    inputs : paths ``sar_rpc``, ``sar``, ``optical``, ``tie_points``, ``check_points``;
    optional ``lidar``, ``srtm``, ``truth`` (synthetic areas: the bias error). outputs : paths
    ``rpc_json``, ``rpb``, ``table3``, ``table4``, ``summary``, ``figure``, optional ``vrt``
    (a GDAL VRT over ``optical`` with the adjusted RPC). cfg : the
    validated ``adjustment`` config (every key present, the schema's defaults filled);
    area : the area config (``mean_height_m``, ``name``).
    The adjustment on files; ``whole_lidar`` builds the LiDAR surface from the whole cloud,
    ``whole_images`` reads the whole SAR and optical images (the references the
    bounded-memory default is tested against: by default the automatic tie points read the
    images by windows, :mod:`saropt.adjustment.tiepoints.windows`)."""
    if whole_images:
        sar_img, sar_meta = read_raster(inputs["sar"])
        opt_img, opt_meta = read_raster(inputs["optical"])
        return _run(inputs, outputs, cfg, area, whole_lidar, sar_img, sar_meta, opt_img,
                    opt_meta)
    sar_meta, opt_meta = raster_info(inputs["sar"]), raster_info(inputs["optical"])
    with WindowReader(inputs["sar"]) as sar_img, WindowReader(inputs["optical"]) as opt_img:
        return _run(inputs, outputs, cfg, area, whole_lidar, sar_img, sar_meta, opt_img,
                    opt_meta)


def _run(inputs, outputs, cfg, area, whole_lidar, sar_img, sar_meta, opt_img, opt_meta):
    """:func:`run` with the images (arrays or window readers) and their ``meta`` dicts."""
    area = area or {}
    sar = read_rpc(inputs["sar_rpc"])
    opt = opt_meta["rpc"]
    if opt is None:
        raise InputError("the optical image carries no RPC metadata", path=inputs["optical"],
                         field="RPC")
    shapes = {"sar_shape": sar_meta["shape"], "opt_shape": opt_meta["shape"]}
    # either may hold no point: a real area without products.tie_points / check_points
    tie = read_points(inputs["tie_points"], **shapes)
    chk = read_points(inputs["check_points"], **shapes)
    if len(tie) == 0 and not cfg["auto_tie_points"]:
        raise InputError("no manual tie point and adjustment.auto_tie_points is false: "
                         "nothing to adjust with", path=inputs["tie_points"], field="tie_points")
    corners = cfg["auto_tie_points"] and cfg["auto_method"] == "corners"
    cand = tie_point_candidates(sar_img, **candidate_kwargs(cfg)) if corners else None
    rows, cols = (None, None) if whole_lidar else query_pixels(tie, chk, cand, cfg)
    surfaces = load_surfaces(inputs.get("lidar"), inputs.get("srtm"), sar, rows, cols,
                             lidar_crs=area.get("lidar_crs"))
    h0 = mean_height(area, surfaces)
    # no LiDAR: adjustment.height_source lidar falls back to the DEM (a logged note)
    src = resolve_height_source(cfg["height_source"], surfaces, area_name=area.get("name", ""))
    if src in ("lidar", "srtm") and src not in surfaces:
        raise InputError(f"height_source {src!r} but no {src} input", field="height_source")
    ls = {"model": cfg["model"],
          "threshold_px": float(cfg["outlier_threshold_px"]),
          "max_iter": int(cfg["max_iterations"]), "tol_px": float(cfg["tolerance_px"])}
    res, adjusted = (manual_adjustment(sar, opt, tie, surfaces.get(src, (None, None)), src,
                                       h0, ls, inputs["tie_points"])
                     if len(tie) else (None, opt))
    summary = {
        "model": cfg["model"], "height_source": src, "mean_height_m": h0,
        "tie_points_total": len(tie), "manual": _result_entry(res) if res else None,
    }
    if src != cfg["height_source"]:
        summary["height_source_requested"] = cfg["height_source"]
    final, auto_plot, combined = res, None, None
    if cfg["auto_tie_points"]:
        # plane masks need the LiDAR around the templates (a second streamed read), or the
        # whole LiDAR when the surface already holds it
        plane_lidar = None
        if src == "lidar" and "lidar" in surfaces:
            plane_lidar = surfaces["lidar"][0] if whole_lidar else inputs["lidar"]
        if corners:
            auto, auto_plot, auto_res = automatic(sar_img, opt_img, sar, opt, cfg,
                                                  surfaces.get(src), h0, ls, cand,
                                                  plane_lidar=plane_lidar,
                                                  lidar_crs=area.get("lidar_crs"))
        else:
            surface, name = registration_surface(inputs, sar, sar_meta["shape"], h0, area)
            auto, auto_plot, auto_res = register_pair(
                sar_img, opt_img, sar, opt, surface, h0, cfg, ls, surface_name=name,
                surface_path=inputs.get("lidar") if name == "lidar" else inputs.get("srtm"))
        summary.update(auto)
        if res is None:
            # no manual tie points: the automatic ones alone, when reliable
            final = _automatic_only(auto, auto_res, area, inputs["tie_points"],
                                    fallback=bool(cfg.get("vendor_rpc_fallback")))
            adjusted = opt if final is None else final.adjusted(opt)
        elif cfg["auto_combine"] and auto_res is not None and auto["auto_status"] == "ok":
            # manual and reliable automatic tie points in one adjustment, each group weighted
            # by its own a-posteriori sigma0
            mr, mc = tie.opt
            groups = [(mr - res.before_row_px, mc - res.before_col_px, mr, mc, res), auto_res]
            final, _ = combine_groups(groups, **ls)
            adjusted = final.adjusted(opt)
            combined = {"manual_sigma0_px": res.sigma0_px,
                        "auto_sigma0_px": auto_res[-1].sigma0_px,
                        "manual_used": res.n_used, "auto_used": auto_res[-1].n_used}
    checks = check_point_figures(sar, opt, adjusted, chk, surfaces, h0, inputs["check_points"])
    if final is None:
        return _write_unadjusted(inputs, outputs, summary, checks, opt, opt_meta, auto_plot, area)
    summary.update({
        "estimate": ("automatic tie points" if res is None else
                     "manual + automatic tie points" if combined else "manual tie points"),
        "combined": combined,
        "bias_row_px": final.shift_row_px, "bias_col_px": final.shift_col_px,
        "bias_row_std_px": final.param("n0")[1], "bias_col_std_px": final.param("m0")[1],
        "sigma0_px": final.sigma0_px if combined is None else res.sigma0_px,
        "tie_points_used": final.n_used,
        **checks.summary,
        "parameters": {n: {"value": float(v), "std": float(s)}
                       for n, v, s in zip(final.names, final.params, final.std)},
    })
    if inputs.get("truth"):
        with open(inputs["truth"]) as f:
            truth = json.load(f).get("optical_rpc_bias_px")
        if truth:
            summary["truth_bias_row_px"] = float(truth["row"])
            summary["truth_bias_col_px"] = float(truth["col"])
            summary["bias_error_row_px"] = final.shift_row_px - float(truth["row"])
            summary["bias_error_col_px"] = final.shift_col_px - float(truth["col"])
            if summary.get("auto_bias_row_px") is not None:
                summary["auto_bias_error_row_px"] = summary["auto_bias_row_px"] - float(truth["row"])
                summary["auto_bias_error_col_px"] = summary["auto_bias_col_px"] - float(truth["col"])
            if res is not None:
                summary["manual"]["bias_error_row_px"] = res.shift_row_px - float(truth["row"])
                summary["manual"]["bias_error_col_px"] = res.shift_col_px - float(truth["col"])
    # everything computed: now write
    write_rpc_json(outputs["rpc_json"], adjusted)
    write_rpb(outputs["rpb"], adjusted)
    if outputs.get("vrt"):
        write_rpc_vrt(outputs["vrt"], inputs["optical"], adjusted, tags=ADJUSTED_RPC_TAGS)
    write_text(outputs["table3"], rows_csv(table3_rows(final)))
    write_text(outputs["table4"], rows_csv(checks.table4))
    if res is not None:
        manual = (tie.opt_row, tie.opt_col, res.before_row_px, res.before_col_px,
                  *_manual_residuals(res, final, *tie.opt), res.used)
    else:
        empty = np.zeros(0)
        manual = (empty, empty, empty, empty, empty, empty, np.zeros(0, dtype=bool))
    plot_tie_point_residuals(outputs["figure"], opt_meta["shape"], *manual, auto=auto_plot,
                             title=f"{area.get('name', '')} {final.model} adjustment")
    write_json(outputs["summary"], {"adjustment": summary})
    log.info("adjustment summary: %s", summary)
    return summary


def manual_adjustment(sar, opt, tie, surface, src, h0, ls, path):
    """The adjustment from the manual tie points: (result, adjusted optical model).

    Tie-point heights from ``surface`` ((surface, h_range) of ``src``; ``column``: the
    CSV's ``height_m``), re-picked with the adjusted model until they settle."""
    surf, h_range = surface
    given = None
    if src == "column":
        if "height_m" not in tie.extra:
            raise InputError("height_source 'column' needs a height_m column", path=path,
                             field="height_m")
        given = tie.extra["height_m"]
    # surface heights pick the ray-surface root nearest to the SAR-optical triangulation,
    # which the optical bias shifts: adjust, re-triangulate with the adjusted model, re-pick
    adjusted, h_prev = opt, None
    for _ in range(HEIGHT_ITERATIONS):
        h_tie, _ = point_heights(sar, adjusted, *tie.sar, *tie.opt, mean_height_m=h0,
                                 surface=surf, h_range=h_range, given=given)
        if h_prev is not None and np.max(np.abs(h_tie - h_prev)) < HEIGHT_TOL_M:
            break
        adjusted, res = adjust_optical_rpc(sar, opt, *tie.sar, *tie.opt, h_tie, **ls)
        h_prev = h_tie
    return res, adjusted


def _automatic_only(auto: dict, auto_res, area: dict, path, *, fallback: bool = False):
    """The estimate of an area without manual tie points: the automatic one; when too few
    reliable automatic tie points remain, None with ``fallback`` (the vendor RPC is kept,
    a warning logged), else :class:`TiePointError`."""
    if auto_res is not None and auto.get("auto_status") == "ok":
        return auto_res[-1]
    found = int(auto.get("auto_tie_points_used", 0))
    needed = int(auto.get("auto_tie_points_needed", AUTO_MIN_POINTS))
    if fallback:
        log.warning("area %r: no manual tie points and %d reliable automatic ones of %d needed: "
                    "the vendor RPC is kept unadjusted (adjustment.vendor_rpc_fallback)",
                    area.get("name", "?"), found, needed)
        return None
    raise TiePointError(
        f"area {area.get('name', '?')!r} has no manual tie points (products.tie_points left "
        f"out) and too few reliable automatic ones: {found} consistent of "
        f"{auto.get('auto_tie_points_found', 0)} matched ({auto.get('auto_candidates', 0)} SAR "
        f"candidates), {needed} needed ({auto.get('auto_status')}); give a tie point CSV "
        f"(products.tie_points), raise adjustment.auto_candidates / auto_search_px, or set "
        f"adjustment.vendor_rpc_fallback: true to keep the vendor RPC unadjusted",
        found=found, needed=needed, path=path, field="tie_points")


def _write_unadjusted(inputs, outputs, summary, checks, opt, opt_meta, auto_plot, area):
    """Write the outputs of an area whose optical RPC stays the vendor's (no reliable tie
    points, ``vendor_rpc_fallback``): Table 3 and the summary say "not adjusted"."""
    summary.update({"estimate": NOT_ADJUSTED_NOTE, "combined": None, "bias_row_px": None,
                    "bias_col_px": None, "bias_row_std_px": None, "bias_col_std_px": None,
                    "sigma0_px": None, "tie_points_used": 0, **checks.summary,
                    "parameters": {}})
    write_rpc_json(outputs["rpc_json"], opt)
    write_rpb(outputs["rpb"], opt)
    if outputs.get("vrt"):
        write_rpc_vrt(outputs["vrt"], inputs["optical"], opt, tags=ADJUSTED_RPC_TAGS)
    write_text(outputs["table3"], rows_csv([{"parameter": NOT_ADJUSTED_NOTE}]))
    write_text(outputs["table4"], rows_csv(checks.table4))
    empty = np.zeros(0)
    plot_tie_point_residuals(outputs["figure"], opt_meta["shape"], empty, empty, empty, empty,
                             empty, empty, np.zeros(0, dtype=bool), auto=auto_plot,
                             title=f"{area.get('name', '')}: {NOT_ADJUSTED_NOTE}")
    write_json(outputs["summary"], {"adjustment": summary,
                                    NOT_MEASURED_KEY: {"table3": NOT_ADJUSTED_NOTE}})
    log.info("adjustment summary: %s", summary)
    return summary


def _result_entry(res) -> dict:
    """Summary entries of one adjustment result."""
    return {"bias_row_px": res.shift_row_px, "bias_col_px": res.shift_col_px,
            "bias_row_std_px": res.param("n0")[1], "bias_col_std_px": res.param("m0")[1],
            "sigma0_px": res.sigma0_px, "tie_points_used": res.n_used}


def _manual_residuals(manual, final, meas_row, meas_col):
    """Residuals of the manual tie points after the final (maybe combined) estimate [px]."""
    if final is manual:
        return manual.residual_row_px, manual.residual_col_px
    cr, cc = final.bias.apply(meas_row - manual.before_row_px, meas_col - manual.before_col_px)
    return meas_row - cr, meas_col - cc
