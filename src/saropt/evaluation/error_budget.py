"""The matcher's error budget against the truth (synthetic areas), and the
accuracy-completeness curve of its confidence (issue 26).

Everything is in SAR geometry, per matched pixel, against the truth height of the scene
(``scene/truth_optical_in_sar.tif``: band 2 seen by both sensors, band 3 the truth height
the SAR sees, band 4 the surface crossings of the pixel's range-Doppler locus).

Classes of a pixel, two independent splits:

- visibility: ``seen_by_both`` (one crossing, visible to the optical camera), ``layover``
  (several crossings: the SAR pixel mixes surfaces), ``hidden_from_optical`` (one crossing,
  occluded for the optical camera), ``no_truth`` (no truth height: radar shadow or outside).
- surface: ``ground`` (truth height within :data:`ELEVATED_M` of the local ground, the
  morphological opening of the truth heights over :data:`GROUND_WINDOW_PX`), ``elevated``
  (roofs and tree crowns: the scene's truth does not tell them apart in SAR geometry),
  ``edge`` (a step of more than :data:`EDGE_STEP_M` to a 3 x 3 neighbour: facades and roof
  outlines; an edge pixel is not counted as ground or elevated).

Per class: the share of the matched points, their median absolute height error, the share
within 1 m, and the class's contribution to the median: the share of all points worse than
the overall median error that fall in the class. Where the truth DSM is given, also the
share of points on a surface: the matched 3D point within :data:`GOOD_M` vertically of the
truth DSM's height span within :data:`SURFACE_RADIUS_M` of it (:func:`surface_distance`).
The truth height is the highest crossing the SAR sees; a layover pixel mixes several, and a
match on another of them (the ground under a facade) is a right 3D point with a large
"height error": this share tells those apart from wrong matches.

The accuracy-completeness curve sorts the consistent matches by confidence (best first) and
gives, for growing shares kept, the median error and the share within 1 m; its area under
the curve (AUC) is the mean error rate (share worse than 1 m) over the curve, Hu and Mordohai
(TPAMI 2012), beside the optimal AUC of a perfect ranking, e + (1 - e) ln(1 - e).
Changes between the dates are not a class here: the scene's change map is not written in SAR
geometry (noted in the output).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.ndimage import grey_opening, maximum_filter, minimum_filter

#: height above the local ground from which a pixel is elevated [m]
ELEVATED_M = 2.5
#: window of the morphological opening that estimates the ground [px] (wider than the
#: largest building of the synthetic cities, 60 m at 1 m pixels)
GROUND_WINDOW_PX = 61
#: height step to a 3 x 3 neighbour that makes a pixel an edge [m]
EDGE_STEP_M = 2.0
#: error tolerance of the "within" shares and of the AUC's error rate [m]
GOOD_M = 1.0
#: shares of the consistent matches at which the accuracy-completeness curve is sampled [-]
CURVE_SHARES = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)

#: horizontal radius of the truth surface's height span in :func:`surface_distance` [m]
SURFACE_RADIUS_M = 1.0

VISIBILITY = ("seen_by_both", "layover", "hidden_from_optical", "no_truth")
SURFACE = ("ground", "elevated", "edge")


def visibility_classes(seen: np.ndarray, crossings: np.ndarray,
                       truth_height: np.ndarray) -> np.ndarray:
    """(H, W) uint8 index into :data:`VISIBILITY`."""
    out = np.full(truth_height.shape, VISIBILITY.index("no_truth"), np.uint8)
    has = np.isfinite(truth_height)
    cr = np.nan_to_num(crossings, nan=0.0)
    out[has & (cr > 1)] = VISIBILITY.index("layover")
    single = has & (cr <= 1)
    vis = np.nan_to_num(seen, nan=0.0) > 0
    out[single & vis] = VISIBILITY.index("seen_by_both")
    out[single & ~vis] = VISIBILITY.index("hidden_from_optical")
    return out


def surface_classes(truth_height: np.ndarray) -> np.ndarray:
    """(H, W) uint8 index into :data:`SURFACE` (255 where no truth height)."""
    h = np.asarray(truth_height, np.float64)
    has = np.isfinite(h)
    fill = float(np.nanmedian(h)) if has.any() else 0.0
    hf = np.where(has, h, fill)
    ground = grey_opening(hf, size=GROUND_WINDOW_PX, mode="nearest")
    step = np.maximum(maximum_filter(hf, 3, mode="nearest") - hf,
                      hf - minimum_filter(hf, 3, mode="nearest"))
    out = np.full(h.shape, 255, np.uint8)
    out[has] = SURFACE.index("ground")
    out[has & (hf - ground > ELEVATED_M)] = SURFACE.index("elevated")
    out[has & (step > EDGE_STEP_M)] = SURFACE.index("edge")
    return out


def surface_span(dsm):
    """The truth surface's height span within :data:`SURFACE_RADIUS_M` of every post: two
    :class:`saropt.io.dem.DEM` (lowest, highest), voids NaN, for :func:`surface_distance`."""
    post_m = abs(float(dsm.transform.a))
    if dsm.crs.is_geographic:
        post_m *= 111_320.0  # [m per degree of latitude], about
    k = 2 * int(np.ceil(SURFACE_RADIUS_M / max(post_m, 1e-6))) + 1
    z = np.asarray(dsm.heights, np.float32)
    void = ~np.isfinite(z)
    lo = minimum_filter(np.where(void, np.inf, z), size=k).astype(np.float64)
    hi = maximum_filter(np.where(void, -np.inf, z), size=k).astype(np.float64)
    lo[~np.isfinite(lo)] = np.nan
    hi[~np.isfinite(hi)] = np.nan
    return dsm._replace(heights=lo), dsm._replace(heights=hi)


def surface_distance(sar_rpc, height: np.ndarray, span) -> np.ndarray:
    """Vertical distance [m] of each matched 3D point to the truth surface: 0 inside the
    span (lowest..highest) of the truth DSM within :data:`SURFACE_RADIUS_M` of its ground
    position, else the distance to the nearer end; NaN where ``height`` is NaN or off the DSM.

    sar_rpc : the SAR image's RPC (the point of pixel (r, c) at height h is its localisation);
    height : (H, W) matched heights [m]; span : :func:`surface_span` of the truth DSM.
    """
    from saropt.io.dem import sample_dem

    out = np.full(height.shape, np.nan)
    r, c = np.nonzero(np.isfinite(height))
    if r.size == 0:
        return out
    h = height[r, c].astype(np.float64)
    lon, lat = sar_rpc.localize(r.astype(np.float64), c.astype(np.float64), h,
                                check_validity=False)
    lo, hi = sample_dem(span[0], lon, lat), sample_dem(span[1], lon, lat)
    with np.errstate(invalid="ignore"):
        d = np.maximum(np.maximum(lo - h, h - hi), 0.0)
    d[~(np.isfinite(lo) & np.isfinite(hi))] = np.nan
    out[r, c] = d
    return out


def class_table(err: np.ndarray, cls: np.ndarray, names, surface_err=None) -> dict:
    """Per class of ``names`` (``cls`` indexes them) over the points with an error ``err``
    (1-D, finite): share, median error, within 1 m, contribution to the median, and with
    ``surface_err`` (:func:`surface_distance` of the same points) the share on a surface."""
    n = err.size
    out = {}
    if n == 0:
        return {name: {"points": 0} for name in names}
    worse = err > np.median(err)
    n_worse = max(int(worse.sum()), 1)
    for i, name in enumerate(names):
        sel = cls == i
        k = int(sel.sum())
        e = err[sel]
        out[name] = {
            "points": k,
            "share_of_points": k / n,
            "median_abs_height_error_m": float(np.median(e)) if k else None,
            "within_1m": float(np.mean(e <= GOOD_M)) if k else None,
            "share_of_points_worse_than_median": float(np.sum(worse & sel) / n_worse),
        }
        if surface_err is not None:
            out[name]["on_surface_1m"] = _on_surface(surface_err[sel]) if k else None
    return out


def _on_surface(d: np.ndarray):
    """Share of points within :data:`GOOD_M` of a truth surface (NaN distances: none)."""
    ok = np.isfinite(d)
    return float(np.mean(d[ok] <= GOOD_M)) if ok.any() else None


def accuracy_completeness(err: np.ndarray, confidence: np.ndarray, n_pixels: int,
                          shares=CURVE_SHARES) -> dict:
    """The curve (module docstring) of matches with errors ``err`` and scores ``confidence``
    (1-D, same length, NaN scores last), ``n_pixels`` the SAR pixels of the scene."""
    n = err.size
    if n == 0:
        return {"points": [], "auc": None, "optimal_auc": None}
    order = np.argsort(-np.nan_to_num(confidence, nan=-np.inf), kind="stable")
    e = err[order]
    c = confidence[order]
    bad_rate = np.cumsum(e > GOOD_M) / np.arange(1, n + 1)
    rate = float(bad_rate[-1])
    optimal = rate + (1.0 - rate) * np.log(1.0 - rate) if rate < 1.0 else 1.0
    pts = []
    for s in shares:
        k = max(1, int(round(s * n)))
        pts.append({"share_of_matches": float(s), "share_of_sar_pixels": k / float(n_pixels),
                    "confidence_at_least": float(c[k - 1]) if np.isfinite(c[k - 1]) else None,
                    "median_abs_height_error_m": float(np.median(e[:k])),
                    "within_1m": float(np.mean(e[:k] <= GOOD_M))})
    return {"points": pts, "auc": float(bad_rate.mean()), "optimal_auc": float(optimal),
            "random_auc": rate}


def error_budget(height: np.ndarray, kept: np.ndarray, confidence: np.ndarray,
                 truth: np.ndarray, surface_err: np.ndarray | None = None) -> dict:
    """The budget of one cost's match.

    Parameters
    ----------
    height : (H, W) matched heights [m], NaN none (every consistent match).
    kept : (H, W) bool, the matches kept by the confidence threshold (valid.tif).
    confidence : (H, W) combined confidence [0..1], NaN none.
    truth : (4, H, W) scene/truth_optical_in_sar.tif.
    surface_err : optional (H, W) :func:`surface_distance` of the matched points [m].

    Returns
    -------
    dict: ``kept`` (class tables of the kept points, visibility and surface), ``all_consistent``
    (the same before the threshold), ``curve`` (:func:`accuracy_completeness` over the
    consistent matches), and the pixel shares.
    """
    th = np.asarray(truth[2], np.float64)
    vis = visibility_classes(truth[1], truth[3], th)
    surf = surface_classes(th)
    err_all = np.abs(np.asarray(height, np.float64) - th)
    has = np.isfinite(err_all)
    out: dict[str, Any] = {"sar_pixels": int(th.size),
           "class_shares_of_sar_pixels": {
               "visibility": {n: float(np.mean(vis == i)) for i, n in enumerate(VISIBILITY)},
               "surface": {n: float(np.mean(surf == i)) for i, n in enumerate(SURFACE)}},
           "not_classified": "changes between the dates (no change map in SAR geometry)"}
    for key, sel in (("all_consistent", has), ("kept", has & np.asarray(kept, bool))):
        e = err_all[sel]
        d = None if surface_err is None else np.asarray(surface_err, np.float64)[sel]
        out[key] = {"points": int(sel.sum()), "share_of_sar_pixels": float(sel.mean()),
                    "median_abs_height_error_m": float(np.median(e)) if e.size else None,
                    "within_1m": float(np.mean(e <= GOOD_M)) if e.size else None,
                    "visibility": class_table(e, vis[sel], VISIBILITY, d),
                    "surface": class_table(e, surf[sel], SURFACE, d)}
        if d is not None:
            out[key]["on_surface_1m"] = _on_surface(d) if e.size else None
    out["curve"] = accuracy_completeness(err_all[has], np.asarray(confidence)[has], th.size)
    return out
