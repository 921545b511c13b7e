"""Rule adjust_optical_rpc (paper 2.3, 3.4; Tables 3-4, Fig 15): optical RPC block adjustment.

The SAR RPC is fixed. Tie points (manual, from the CSV) get heights (``height_source``:
``mean`` the area's mean; ``lidar`` / ``srtm`` where their SAR ray meets that surface, the
root nearest to the SAR-optical triangulation, the mean where it meets none; ``column``
the CSV's ``height_m``), and the optical bias (shift or affine) is estimated by iterative least
squares with outlier removal. Check points with LiDAR heights give Table 4 (Eq. 44) before
and after. Optionally, automatic tie points are found and adjusted the same way (robustly)
and reported beside the manual result; when they are reliable (and ``auto_combine``) the
written RPC comes from one adjustment of both groups, each weighted by its own sigma0.
Nothing is written when the adjustment fails (too few tie points, no convergence).
"""

import csv
import io
import json
import logging

import numpy as np

from saropt.adjustment.estimate import (
    adjust_optical_rpc,
    check_point_residuals,
    combine_groups,
    estimate_bias,
    predict_in_optical,
    table3_rows,
    table4_rows,
)
from saropt.errors import ConvergenceError, InputError
from saropt.io.atomic import write_json, write_text
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import read_points as read_las
from saropt.io.las_subset import read_points_near
from saropt.io.points import read_points
from saropt.io.raster import read_raster
from saropt.io.raster_windows import WindowReader, raster_info
from saropt.io.rpc_writers import write_rpb, write_rpc_json
from saropt.plots.adjustment import plot_tie_point_residuals
from saropt.sensors.rpc import RPCModel
from saropt.adjustment.surface_heights import (
    SURFACE_RADIUS_M,
    PointSurface,
    point_heights,
    ray_footprint,
)
from saropt.adjustment.tiepoints.match import (
    find_tie_points,
    height_hypotheses,
    template_ground_points,
    tie_point_candidates,
)

log = logging.getLogger("adjust_optical_rpc")

#: margin added to a surface's height range for the ray search [m]
SURFACE_MARGIN_M = 5.0
#: rounds of (tie-point heights from the surface, adjustment) at most, and their stop [m]
HEIGHT_ITERATIONS = 4
HEIGHT_TOL_M = 0.01
#: a check point's LiDAR height must lie this close to the height where the SAR and the
#: adjusted optical rays intersect [m] (2 m: a gross-error bound, 5 px of SAR parallax;
#: the triangulation itself is good to a few decimetres)
CHECK_HEIGHT_TOL_M = 2.0
#: automatic tie points count as reliable with at least this many consistent matches, and
#: this fraction of all matches [-]
AUTO_MIN_POINTS = 6
AUTO_MIN_FRACTION = 0.2
#: LiDAR points kept within the surface's query radius plus this of the searched SAR rays [m]
#: (the rays' ground points are those of the search; this only covers rounding)
RAY_BUFFER_M = 1.0


def rows_csv(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def load_surfaces(lidar_path, srtm_path, sar=None, rows=None, cols=None):
    """{'lidar': (surface, h_range), 'srtm': (surface, h_range)} for the inputs present.

    With the SAR model and the SAR pixels ``rows``, ``cols`` whose rays will be searched,
    the LiDAR surface holds only the points near those rays (one streamed pass, memory
    bounded by the number of pixels, not by the area) and answers their searches as the
    whole cloud does; without them, the whole cloud.
    """
    out = {}
    if lidar_path and rows is None:
        xyz, crs, _ = read_las(lidar_path)
        s = PointSurface(xyz, crs)
        out["lidar"] = (s, (s.z_range[0] - SURFACE_MARGIN_M, s.z_range[1] + SURFACE_MARGIN_M))
    elif lidar_path:
        def rays(z_min, z_max):
            return ray_footprint(sar, rows, cols,
                                 (z_min - SURFACE_MARGIN_M, z_max + SURFACE_MARGIN_M))

        near = read_points_near(lidar_path, rays, SURFACE_RADIUS_M + RAY_BUFFER_M)
        s = PointSurface(near.xyz, near.crs, z_range=near.z_range)
        out["lidar"] = (s, (s.z_range[0] - SURFACE_MARGIN_M, s.z_range[1] + SURFACE_MARGIN_M))
    if srtm_path:
        dem = read_dem(srtm_path)
        z = dem.heights[np.isfinite(dem.heights)]
        out["srtm"] = (lambda lon, lat: sample_dem(dem, lon, lat),
                       (float(z.min()) - SURFACE_MARGIN_M, float(z.max()) + SURFACE_MARGIN_M))
    return out


def query_pixels(tie, chk, candidates, cfg):
    """SAR pixels whose rays the LiDAR surface is searched along: (rows, cols) [px].

    Check points always (LiDAR heights); tie points and the automatic candidates
    ((rows, cols) or None) when the height source is the LiDAR.
    """
    rows, cols = [chk.sar[0]], [chk.sar[1]]
    if cfg.get("height_source", "lidar") == "lidar":
        rows.append(tie.sar[0])
        cols.append(tie.sar[1])
        if candidates is not None:
            rows.append(candidates[0])
            cols.append(candidates[1])
    return (np.concatenate([np.ravel(a).astype(float) for a in rows]),
            np.concatenate([np.ravel(a).astype(float) for a in cols]))


def _candidate_kwargs(cfg):
    """Arguments of the automatic tie-point candidates, shared by query_pixels and automatic."""
    return {"n_candidates": int(cfg["auto_candidates"]),
            "sar_smoothing_px": float(cfg.get("auto_sar_smoothing_px", 0.0)),
            "template_px": int(cfg.get("auto_template_px", 20)),
            "search_px": int(cfg.get("auto_search_px", 12))}


def mean_height(area: dict, surfaces: dict) -> float:
    """The area's mean height [m]: the area file's ``mean_height_m``, else the surface's."""
    if area and area.get("mean_height_m") is not None:
        return float(area["mean_height_m"])
    for key in ("lidar", "srtm"):
        if key in surfaces:
            lo, hi = surfaces[key][1]
            return 0.5 * (lo + hi)
    raise InputError("no mean_height_m in the area file and no LiDAR / SRTM to derive it",
                     field="mean_height_m")


def run(inputs: dict, outputs: dict, cfg: dict, area: dict | None = None, *,
        whole_lidar: bool = False, whole_images: bool = False) -> dict:
    """The adjustment on files; ``whole_lidar`` builds the LiDAR surface from the whole cloud,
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
    sar = RPCModel.from_file(inputs["sar_rpc"])
    opt = opt_meta["rpc"]
    if opt is None:
        raise InputError("the optical image carries no RPC metadata", path=inputs["optical"],
                         field="RPC")
    shapes = {"sar_shape": sar_meta["shape"], "opt_shape": opt_meta["shape"]}
    tie = read_points(inputs["tie_points"], **shapes)
    chk = read_points(inputs["check_points"], **shapes)
    cand = (tie_point_candidates(sar_img, **_candidate_kwargs(cfg))
            if cfg.get("auto_tie_points", False) else None)
    rows, cols = (None, None) if whole_lidar else query_pixels(tie, chk, cand, cfg)
    surfaces = load_surfaces(inputs.get("lidar"), inputs.get("srtm"), sar, rows, cols)
    h0 = mean_height(area or {}, surfaces)
    src = cfg.get("height_source", "lidar")
    if src in ("lidar", "srtm") and src not in surfaces:
        raise InputError(f"height_source {src!r} but no {src} input", field="height_source")
    surf, h_range = surfaces.get(src, (None, None))
    given = None
    if src == "column":
        if "height_m" not in tie.extra:
            raise InputError("height_source 'column' needs a height_m column",
                             path=inputs["tie_points"], field="height_m")
        given = tie.extra["height_m"]
    ls = {"model": cfg.get("model", "shift"),
          "threshold_px": float(cfg["outlier_threshold_px"]),
          "max_iter": int(cfg["max_iterations"]), "tol_px": float(cfg["tolerance_px"])}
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
    # check points: LiDAR heights (paper 3.4), roots picked with the adjusted optical model;
    # a height_m column only without a LiDAR
    # a LiDAR root far from the (adjusted) SAR-optical intersection leaves the point out
    lsurf, lrange = surfaces.get("lidar", (None, None))
    h_chk, h_src = point_heights(sar, adjusted, *chk.sar, *chk.opt, mean_height_m=h0,
                                 surface=lsurf, h_range=lrange, max_hint_diff_m=CHECK_HEIGHT_TOL_M,
                                 given=None if lsurf is not None else chk.extra.get("height_m"))
    n_unresolved = int(np.sum(h_src == "unresolved"))
    if n_unresolved:
        log.warning("%d check point(s) without a trustworthy LiDAR height left out: %s",
                    n_unresolved, list(chk.ids[h_src == "unresolved"]))
        chk, h_chk = chk.subset(h_src != "unresolved"), h_chk[h_src != "unresolved"]
    if len(chk) == 0:
        raise InputError("no check point with a LiDAR height", path=inputs["check_points"])
    summary = {
        "model": res.model, "height_source": src, "mean_height_m": h0,
        "tie_points_total": len(tie), "check_points": len(chk),
        "check_points_without_height": n_unresolved,
        "manual": _result_entry(res),
    }
    final, auto_plot, combined = res, None, None
    if cfg.get("auto_tie_points", False):
        # plane masks need the LiDAR around the templates (a second streamed read), or the
        # whole LiDAR when the surface already holds it
        plane_lidar = None
        if src == "lidar" and "lidar" in surfaces:
            plane_lidar = surfaces["lidar"][0] if whole_lidar else inputs["lidar"]
        auto, auto_plot, auto_res = automatic(sar_img, opt_img, sar, opt, cfg, surfaces.get(src),
                                              h0, ls, cand, plane_lidar=plane_lidar)
        summary.update(auto)
        if cfg.get("auto_combine", True) and auto_res is not None and auto["auto_status"] == "ok":
            # manual and reliable automatic tie points in one adjustment, each group weighted
            # by its own a-posteriori sigma0
            mr, mc = tie.opt
            groups = [(mr - res.before_row_px, mc - res.before_col_px, mr, mc, res), auto_res]
            final, _ = combine_groups(groups, **ls)
            adjusted = final.adjusted(opt)
            combined = {"manual_sigma0_px": res.sigma0_px,
                        "auto_sigma0_px": auto_res[-1].sigma0_px,
                        "manual_used": res.n_used, "auto_used": auto_res[-1].n_used}
    before = check_point_residuals(sar, opt, *chk.sar, *chk.opt, h_chk)
    after = check_point_residuals(sar, adjusted, *chk.sar, *chk.opt, h_chk)
    summary.update({
        "estimate": "manual + automatic tie points" if combined else "manual tie points",
        "combined": combined,
        "bias_row_px": final.shift_row_px, "bias_col_px": final.shift_col_px,
        "bias_row_std_px": final.param("n0")[1], "bias_col_std_px": final.param("m0")[1],
        "sigma0_px": final.sigma0_px if combined is None else res.sigma0_px,
        "tie_points_used": final.n_used,
        "check_rmse_before_m": before.stats()["rmse_m"],
        "check_rmse_after_m": after.stats()["rmse_m"],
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
            summary["manual"]["bias_error_row_px"] = res.shift_row_px - float(truth["row"])
            summary["manual"]["bias_error_col_px"] = res.shift_col_px - float(truth["col"])
    # everything computed: now write
    write_rpc_json(outputs["rpc_json"], adjusted)
    write_rpb(outputs["rpb"], adjusted)
    write_text(outputs["table3"], rows_csv(table3_rows(final)))
    write_text(outputs["table4"], rows_csv(table4_rows(before, after)))
    plot_tie_point_residuals(outputs["figure"], opt_meta["shape"], tie.opt_row, tie.opt_col,
                             res.before_row_px, res.before_col_px,
                             *_manual_residuals(res, final, *tie.opt), res.used, auto=auto_plot,
                             title=f"{(area or {}).get('name', '')} {res.model} adjustment")
    write_json(outputs["summary"], {"adjustment": summary})
    log.info("adjustment summary: %s", summary)
    return summary


def automatic(sar_img, opt_img, sar, opt, cfg, surface, h0, ls, candidates=None, *,
              plane_lidar=None):
    """Automatic tie points and their robust adjustment: (summary entries, plot data).

    ``plane_lidar``: where the plane masks of census matching read the LiDAR: a LAS / LAZ
    path (only the points near the templates are read) or a surface holding the whole
    LiDAR; None turns the masks off.
    """
    surf, h_range = surface if surface else (None, (h0 - 30.0, h0 + 80.0))
    kw = _candidate_kwargs(cfg)
    similarity = cfg.get("auto_similarity", "census")
    tol = cfg.get("auto_plane_tol_m")
    hyps = plane = None
    if similarity == "census" and tol and plane_lidar is not None:
        hyps = height_hypotheses(sar, *candidates, surf, h_range)
        if isinstance(plane_lidar, PointSurface):
            plane = plane_lidar
        else:
            near = read_points_near(plane_lidar, lambda z0, z1: template_ground_points(
                sar, *candidates, hyps, kw["template_px"]), SURFACE_RADIUS_M + RAY_BUFFER_M)
            plane = PointSurface(near.xyz, near.crs, z_range=near.z_range)
    tp = find_tie_points(sar_img, opt_img, sar, opt, h_range=h_range, surface=surf,
                         similarity=similarity, candidates=candidates, hypotheses=hyps,
                         plane_surface=plane, plane_tol_m=float(tol) if plane else None,
                         min_score=float(cfg.get("auto_min_score", 0.2)), **kw)
    out = {"auto_candidates": tp.n_candidates, "auto_tie_points_found": len(tp),
           "auto_similarity": similarity, "auto_plane_masks": plane is not None}
    try:
        pr, pc, _, _ = predict_in_optical(sar, opt, tp.sar_row, tp.sar_col, tp.height_m)
        r = estimate_bias(pr, pc, tp.opt_row, tp.opt_col, robust_start=True,
                          **dict(ls, threshold_px=float(cfg.get("auto_threshold_px", 1.0))))
    except (InputError, ConvergenceError) as exc:
        log.warning("automatic tie points: no adjustment (%s)", exc)
        out["auto_status"] = f"failed: {exc}"
        return out, None, None
    u = r.used
    # a bias 'found' by a handful of survivors of many mismatches is not trustworthy
    reliable = r.n_used >= max(AUTO_MIN_POINTS, AUTO_MIN_FRACTION * len(tp))
    out.update({
        "auto_status": "ok" if reliable else
        f"unreliable: {r.n_used} of {len(tp)} matches consistent",
        "auto_tie_points_used": r.n_used,
        "auto_bias_row_px": r.shift_row_px, "auto_bias_col_px": r.shift_col_px,
        "auto_bias_row_std_px": r.param("n0")[1], "auto_bias_col_std_px": r.param("m0")[1],
        "auto_residual_rms_px": float(np.sqrt(np.mean(r.residual_row_px[u] ** 2 +
                                                      r.residual_col_px[u] ** 2))),
    })
    plot = {"before_row": r.before_row_px, "before_col": r.before_col_px,
            "after_row": r.residual_row_px, "after_col": r.residual_col_px, "used": u}
    return out, plot, (pr, pc, tp.opt_row, tp.opt_col, r)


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


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    inp, out = snakemake.input, snakemake.output
    inputs = {k: getattr(inp, k, None) for k in ("sar_rpc", "sar", "optical", "tie_points",
                                                 "check_points", "lidar", "srtm", "truth")}
    outputs = {k: getattr(out, k) for k in ("rpc_json", "rpb", "table3", "table4", "summary",
                                            "figure")}
    run(inputs, outputs, dict(snakemake.params.cfg), dict(snakemake.params.area))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
