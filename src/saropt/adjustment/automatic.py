"""Automatic SAR-optical tie points in the adjustment: candidates at SAR corners, census
matching with plane masks (the LiDAR near the templates), and the robust estimate of the
bias from them alone, with the rule that says when they are reliable."""

from __future__ import annotations

import logging

import numpy as np

from saropt.adjustment.estimate import estimate_bias, predict_in_optical
from saropt.adjustment.surface_heights import SURFACE_RADIUS_M, PointSurface
from saropt.adjustment.surfaces import RAY_BUFFER_M
from saropt.adjustment.tiepoints.match import (
    find_tie_points,
    height_hypotheses,
    template_ground_points,
)
from saropt.errors import ConvergenceError, InputError
from saropt.io.las_subset import read_points_near

log = logging.getLogger(__name__)

#: automatic tie points count as reliable with at least this many consistent matches, and
#: this fraction of all matches [-]
AUTO_MIN_POINTS = 6
AUTO_MIN_FRACTION = 0.2

def auto_points_needed(n_matches: int) -> int:
    """Consistent matches that make ``n_matches`` automatic tie points reliable [-]."""
    return max(AUTO_MIN_POINTS, int(np.ceil(AUTO_MIN_FRACTION * n_matches)))


def candidate_kwargs(cfg):
    """Arguments of the automatic tie-point candidates, shared by query_pixels and automatic.

    ``cfg``: the validated ``adjustment`` config section (every key present)."""
    return {"n_candidates": int(cfg["auto_candidates"]),
            "sar_smoothing_px": float(cfg["auto_sar_smoothing_px"]),
            "template_px": int(cfg["auto_template_px"]),
            "search_px": int(cfg["auto_search_px"])}


def automatic(sar_img, opt_img, sar, opt, cfg, surface, h0, ls, candidates=None, *,
              plane_lidar=None, lidar_crs=None):
    """Automatic tie points and their robust adjustment: (summary entries, plot data).

    ``plane_lidar``: where the plane masks of census matching read the LiDAR: a LAS / LAZ
    path (only the points near the templates are read) or a surface holding the whole
    LiDAR; None turns the masks off. ``lidar_crs``: the CRS of a LiDAR file that declares
    none.
    """
    surf, h_range = surface if surface else (None, (h0 - 30.0, h0 + 80.0))
    kw = candidate_kwargs(cfg)
    similarity = cfg["auto_similarity"]
    tol = cfg["auto_plane_tol_m"]
    hyps = plane = None
    if similarity == "census" and tol and plane_lidar is not None:
        hyps = height_hypotheses(sar, *candidates, surf, h_range)
        if isinstance(plane_lidar, PointSurface):
            plane = plane_lidar
        else:
            near = read_points_near(plane_lidar, lambda z0, z1: template_ground_points(
                sar, *candidates, hyps, kw["template_px"]), SURFACE_RADIUS_M + RAY_BUFFER_M, crs=lidar_crs)
            plane = PointSurface(near.xyz, near.crs, z_range=near.z_range)
    tp = find_tie_points(sar_img, opt_img, sar, opt, h_range=h_range, surface=surf,
                         similarity=similarity, candidates=candidates, hypotheses=hyps,
                         plane_surface=plane, plane_tol_m=float(tol) if plane else None,
                         min_score=float(cfg["auto_min_score"]), **kw)
    out = {"auto_candidates": tp.n_candidates, "auto_tie_points_found": len(tp),
           "auto_tie_points_needed": auto_points_needed(len(tp)),
           "auto_similarity": similarity, "auto_plane_masks": plane is not None}
    try:
        pr, pc, _, _ = predict_in_optical(sar, opt, tp.sar_row, tp.sar_col, tp.height_m)
        r = estimate_bias(pr, pc, tp.opt_row, tp.opt_col, robust_start=True,
                          **dict(ls, threshold_px=float(cfg["auto_threshold_px"])))
    except (InputError, ConvergenceError) as exc:
        log.warning("automatic tie points: no adjustment (%s)", exc)
        out["auto_status"] = f"failed: {exc}"
        return out, None, None
    u = r.used
    # a bias 'found' by a handful of survivors of many mismatches is not trustworthy
    reliable = r.n_used >= auto_points_needed(len(tp))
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
