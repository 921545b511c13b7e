"""Automatic tie points of a SAR-optical pair by dense registration (issue 27): the optical
image resampled into the SAR geometry through the DEM (:mod:`saropt.adjustment.optical_in_sar`),
registered to the SAR image by CFOG over the whole image and a grid of large templates
(:mod:`saropt.adjustment.registration`), each template's offset turned into a tie point, and
the optical bias estimated robustly from them (:func:`saropt.adjustment.estimate.estimate_bias`).

A template at SAR pixel p (height h(p) on the DEM) whose content the resampled optical image
shows at p + d gives the tie point: SAR p at h(p), measured in the optical image where the
resampling took pixel p + d from. The estimate is applied, the optical image resampled with
the adjusted model, and the templates measured again, until the bias settles: the residual
offsets are then near zero, where the subpixel peak is unbiased.

The estimate is refused (``auto_status`` names the figures) when the whole-image correlation
is ambiguous (its second peak close to its first), or too few templates agree.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from saropt.adjustment.ground_mask import clean_ground
from saropt.adjustment.optical_in_sar import HeightGrid, resample_optical, sar_ground
from saropt.adjustment.registration import RegistrationParams, refine_mapping
from saropt.epipolar import projection_kwargs
from saropt.errors import InputError
from saropt.streaming.readers import is_reader

log = logging.getLogger(__name__)

#: the estimate is reliable with at least this many templates used and this share of the
#: templates that count [-]
MIN_TEMPLATES = 6
MIN_SHARE = 0.3


def registration_params(cfg) -> RegistrationParams:
    """The registration's parameters from the validated ``adjustment`` config section."""
    return RegistrationParams(template_px=int(cfg["registration_template_px"]),
                              spacing_px=int(cfg["registration_spacing_px"]),
                              search_px=int(cfg["registration_search_px"]),
                              sigma_px=float(cfg["registration_sigma_px"]),
                              max_ambiguity=float(cfg["registration_max_ambiguity"]),
                              min_valid=float(cfg["registration_min_valid"]))


def register_pair(sar_img, opt_img, sar, opt, surface: HeightGrid, h0: float, cfg, ls, *,
                  surface_name: str = "dem", surface_path=None):
    """Automatic tie points by registration and their robust adjustment: (summary entries,
    plot data, (pred_row, pred_col, meas_row, meas_col, result) or None), as
    :func:`saropt.adjustment.automatic.automatic`.

    surface : the surface model the optical image is resampled through (``surface_name``
    "lidar": the LiDAR's, and the templates then sum only over the pixels where it says both
    sensors see one point, :func:`saropt.adjustment.ground_mask.clean_ground`; "dem": a
    terrain DEM, every pixel), read from ``surface_path``; h0 : the mean height [m].
    cfg : the validated ``adjustment`` section; ls : the least-squares keywords
    (``model``, ``max_iter``, ``tol_px``; the threshold is ``auto_threshold_px``)."""
    params = registration_params(cfg)
    fit_kw: dict[str, Any] = dict(ls)
    fit_kw["threshold_px"] = float(cfg["auto_threshold_px"])
    sar_arr = np.asarray(sar_img(0, sar_img.shape[0], 0, sar_img.shape[1])
                         if is_reader(sar_img) else sar_img, np.float32)
    sar_ok = np.isfinite(sar_arr) & (sar_arr > 0)
    maps = sar_ground(sar, opt, sar_arr.shape, surface, h0, source=surface_path)
    use = None
    out = {"auto_method": "registration", "auto_similarity": "structural (CFOG)",
           "auto_plane_masks": False, "registration_surface": surface_name}
    if surface_name == "lidar":
        mask = clean_ground(maps, surface, opt)
        use = mask["clean"]
        out["registration_pixel_shares"] = mask["shares"]
    centre = (np.array([np.nanmedian(maps.opt_row)]), np.array([np.nanmedian(maps.opt_col)]))
    al = refine_mapping(sar_arr, sar_ok, lambda r, c: resample_optical(opt_img, r, c),
                        maps.opt_row, maps.opt_col, params, fit_kw=fit_kw, probe=centre,
                        ref_use=use)
    t, g = al.registration.templates, al.registration.global_peak
    out.update({"auto_candidates": len(t), "auto_tie_points_found": int(t.ok.sum()),
                "auto_tie_points_needed": _needed(int(t.ok.sum())),
                "registration_rounds": al.rounds,
                "registration_global_shift_px": [float(g.row), float(g.col)],
                "registration_global_score": float(g.score),
                "registration_global_ambiguity": float(g.ambiguity),
                "registration_templates_ambiguous": int(np.sum(
                    t.ambiguity >= params.max_ambiguity)),
                "registration_templates_sparse": int(np.sum(~(t.valid >= params.min_valid)))})
    if al.error is not None:
        log.warning("automatic registration: no adjustment (%s)", al.error)
        out["auto_status"] = f"failed: {al.error}"
        return out, None, None
    res = al.result
    out.update(_figures(res, out, params))
    plot = {"before_row": res.before_row_px, "before_col": res.before_col_px,
            "after_row": res.residual_row_px, "after_col": res.residual_col_px, "used": res.used}
    return out, plot, (al.pred_row, al.pred_col, al.meas_row, al.meas_col, res)


def registration_surface(inputs: dict, sar, sar_shape, h0: float, area: dict):
    """The surface the registration resamples through: (HeightGrid, "lidar") from the whole
    LiDAR (its highest point per 1 m cell), else (HeightGrid, "dem") from the DEM
    (``inputs["srtm"]``) over the SAR image's footprint."""
    from saropt.adjustment.ground_mask import surface_grid
    from saropt.adjustment.optical_in_sar import dem_grid, utm_crs
    from saropt.io.dem import read_dem, sample_dem
    from saropt.io.las import read_points as read_las

    if inputs.get("lidar"):
        xyz, crs, _ = read_las(inputs["lidar"], crs=area.get("lidar_crs"))
        if len(xyz) == 0:
            raise InputError("the LiDAR holds no point", path=inputs["lidar"])
        return surface_grid(xyz, crs), "lidar"
    if not inputs.get("srtm"):
        raise InputError("the automatic registration needs a LiDAR or a DEM (products.srtm)",
                         field="srtm")
    dem = read_dem(inputs["srtm"])
    h, w = sar_shape
    r = np.array([0.0, 0.0, h - 1.0, h - 1.0, (h - 1) / 2.0])
    c = np.array([0.0, w - 1.0, 0.0, w - 1.0, (w - 1) / 2.0])
    lon, lat = sar.localize(r, c, np.full(5, float(h0)),
                            **projection_kwargs(sar.localize, True))
    return (dem_grid(lambda a, b: sample_dem(dem, a, b), lon, lat,
                     utm_crs(float(lon[-1]), float(lat[-1]))), "dem")


def _needed(found: int) -> int:
    return max(MIN_TEMPLATES, int(np.ceil(MIN_SHARE * found)))


def _figures(res, out, params) -> dict:
    """The estimate's summary entries and its status (reliable, or why not)."""
    u = res.used
    amb = out["registration_global_ambiguity"]
    needed = out["auto_tie_points_needed"]
    if not amb < params.max_ambiguity:
        status = (f"ambiguous: the whole-image correlation's second peak is {amb:.2f} of its "
                  f"first (at most {params.max_ambiguity:.2f})")
    elif res.n_used < needed:
        status = (f"unreliable: {res.n_used} of {out['auto_tie_points_found']} templates "
                  f"consistent, {needed} needed")
    else:
        status = "ok"
    return {"auto_status": status, "auto_tie_points_used": res.n_used,
            "auto_bias_row_px": res.shift_row_px, "auto_bias_col_px": res.shift_col_px,
            "auto_bias_row_std_px": res.param("n0")[1], "auto_bias_col_std_px": res.param("m0")[1],
            "auto_residual_rms_px": float(np.sqrt(np.mean(res.residual_row_px[u] ** 2 +
                                                          res.residual_col_px[u] ** 2)))}
