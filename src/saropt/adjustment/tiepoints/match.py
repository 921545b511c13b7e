"""Automatic SAR-optical tie points (beyond the paper, 2.3 / 3.4).

The paper measured its tie points by hand. This module finds them:

1. candidates: corners of the SAR image (Shi-Tomasi on the smoothed log amplitude), the
   bright, stable structures (double-bounce lines, building corners) a person would pick;
2. heights: where the SAR "ray" of the candidate (its pixel localized over a height range)
   meets a reference surface (LiDAR points or SRTM),
   :func:`saropt.adjustment.surface_heights.ray_surface_heights`; several
   roots (layover) are all tried; without a surface, a grid over the height range;
3. search: for each height hypothesis the optical image is resampled around the candidate
   into the SAR geometry through the models (SAR localization at that height, optical
   projection), and the SAR template is searched there within +-``search_px`` (the
   uncertainty of the optical RPC);
4. similarity (:mod:`saropt.adjustment.tiepoints.similarity`): census (the matcher's cost), a gradient-orientation
   descriptor with normalised correlation, or Mutual Information of the intensities; with
   a LiDAR, census compares only the template pixels that lie on the hypothesis' plane;
5. consistency: the best score must beat the second-best peak by a ratio, and matching the
   optical patch back into the SAR must land on the candidate within ``consistency_px``.

The tie points then go through the same robust adjustment as manual ones
(:func:`saropt.adjustment.estimate.estimate_bias` with ``robust_start``).

The images may be arrays or readers of windows (:mod:`saropt.adjustment.tiepoints.windows`): then the
corners are found by blocks (:mod:`saropt.adjustment.tiepoints.corners`) and every candidate reads its own SAR
and optical windows, with the same result and memory bounded by the windows.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from saropt.adjustment.tiepoints.corners import CORNER_SIGMA_PX, block_corners
from saropt.epipolar import projection_kwargs
from saropt.adjustment.tiepoints.plane_masks import plane_weights, template_ground_points  # noqa: F401 (API)
from saropt.adjustment.tiepoints.similarity import (
    census_map,
    structural_map,
    mi_map,
    ncc_map,
    optical_features,
    smooth_log_amplitude,
)
from saropt.adjustment.surface_heights import ray_surface_heights
from saropt.adjustment.tiepoints.windows import is_reader, sources

log = logging.getLogger(__name__)

#: nodes per side of the coarse grid where the SAR -> optical patch mapping is exact [-]
PATCH_MAP_NODES = 5
#: sub-pixel refinement: resample-and-remeasure iterations, and their stop [px]
REFINE_ITER = 4
REFINE_TOL_PX = 0.01
#: a height hypothesis whose template has fewer pixels on its plane than this share is skipped [-]
MIN_PLANE_FRACTION = 0.25
#: defaults of the shipped run (config/config.yaml ``adjustment.auto_*``; tests/test_config.py
#: checks they agree): half size of the SAR template, half size of the search [px]
TEMPLATE_PX = 20
SEARCH_PX = 12


# ------------------------------------------------------------------------- candidates
def sar_corners(image, n: int, *, min_distance_px: float = 15.0, border_px: int = 0,
                quality: float = 0.01):
    """(rows, cols) of up to ``n`` Shi-Tomasi corners of a SAR amplitude image.

    Corners are found on the smoothed log amplitude (speckle is multiplicative), at least
    ``min_distance_px`` apart and ``border_px`` from the image edge.
    """
    img = np.log1p(np.maximum(np.nan_to_num(np.asarray(image, np.float64)), 0.0))
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), CORNER_SIGMA_PX)
    mask = np.zeros(img.shape, np.uint8)
    b = int(border_px)
    mask[b:img.shape[0] - b, b:img.shape[1] - b] = 1
    pts = cv2.goodFeaturesToTrack(img, maxCorners=int(n), qualityLevel=quality,
                                  minDistance=float(min_distance_px), mask=mask)
    if pts is None:
        return np.zeros(0), np.zeros(0)
    pts = pts.reshape(-1, 2)
    return pts[:, 1].astype(float), pts[:, 0].astype(float)


# ------------------------------------------------------------------------- matching
@dataclass(frozen=True)
class AutoTiePoints:
    """Automatic tie points (all arrays (n,)).

    sar_row, sar_col : the SAR candidates [px]; opt_row, opt_col : their optical match
    [px] (in the optical model's frame, bias included); height_m : the height hypothesis
    the match was found at [m]; score : the similarity at the peak; n_candidates : how
    many SAR corners were tried.
    """

    sar_row: np.ndarray
    sar_col: np.ndarray
    opt_row: np.ndarray
    opt_col: np.ndarray
    height_m: np.ndarray
    score: np.ndarray
    n_candidates: int

    def __len__(self) -> int:
        return int(self.sar_row.size)


def _peak(score, border_ok: bool = False):
    """(di, dj) sub-pixel peak offset from the map centre, best, second-best (3x3 masked)."""
    s = score.shape[0] // 2
    i, j = np.unravel_index(np.nanargmax(score), score.shape)
    best = float(score[i, j])
    if not border_ok and (i in (0, score.shape[0] - 1) or j in (0, score.shape[1] - 1)):
        return None
    masked = score.copy()
    masked[max(i - 2, 0):i + 3, max(j - 2, 0):j + 3] = -np.inf
    second = float(np.nanmax(masked)) if np.isfinite(masked).any() else -np.inf

    def sub(a, b, c):
        den = a - 2 * b + c
        return 0.0 if den >= 0 else 0.5 * (a - c) / den

    di = sub(score[i - 1, j], best, score[i + 1, j]) if 0 < i < score.shape[0] - 1 else 0.0
    dj = sub(score[i, j - 1], best, score[i, j + 1]) if 0 < j < score.shape[1] - 1 else 0.0
    return i - s + di, j - s + dj, best, second


#: similarities of :func:`match_tie_points`
SIMILARITIES = ("mi", "orientation", "census", "structural")


def _similarity_map(image, templ, similarity: str, weight=None):
    """Score of ``templ`` at every offset in ``image`` (both as _*_features give them);
    ``weight`` (census only) weighs the template's pixels."""
    if similarity == "orientation":
        return ncc_map(image, templ)
    if similarity == "census":
        return census_map(image, templ, weight=weight)
    if similarity == "structural":
        return structural_map(image, templ)
    return mi_map(image, templ)


def _score_map(sar_patch, opt_patch, similarity: str, w: int, s: int, weight=None):
    """Similarity of the SAR template (centre of sar_patch) at every offset in opt_patch."""
    return _similarity_map(opt_patch, sar_patch[s:s + 2 * w + 1, s:s + 2 * w + 1], similarity,
                           weight)


def match_tie_points(sar_image, opt_image, sar_model, opt_model, rows, cols, hypotheses, *,
                     similarity: str = "census", template_px: int = TEMPLATE_PX,
                     search_px: int = SEARCH_PX, min_score: float = 0.2, min_gap: float = 0.02,
                     consistency_px: float = 1.0, surface=None,
                     plane_tol_m: float | None = 2.0,
                     sar_smoothing_px: float = 0.0) -> AutoTiePoints:
    """Match SAR points into the optical image through the models (steps 3-5 above).

    Parameters
    ----------
    sar_image, opt_image : 2-D arrays (SAR amplitude, optical intensity), or readers
        (:mod:`saropt.adjustment.tiepoints.windows`): each candidate then reads its SAR patch and
        optical window alone, with the same result.
    sar_model, opt_model : their SensorModels (the optical one as delivered, biased).
    rows, cols : (n,) integer SAR candidate positions [px].
    hypotheses : list of n arrays of heights [m] to try per candidate.
    similarity : 'mi' (Mutual Information of the intensities; on the test pair of
        tests/adjustment/tiepoints/test_match.py it recovers the bias within 0.05 px), 'orientation'
        (gradient-orientation descriptor with NCC; more matches on weak texture but measured
        0.2 px less accurate there) or 'census' (mean Hamming distance of census codes, the
        matcher's cost; on the synthetic study areas the only one of the three whose
        adjustment recovers the bias, see README "Automatic tie points").
    template_px : half size of the SAR template [px]; search_px : half size of the search
        in the SAR geometry [px]; min_score, min_gap : acceptance of the peak (score and
        its lead over the second peak); consistency_px : tolerance of the reverse match.
    surface, plane_tol_m : census only: a surface (lon, lat) -> h [m] (the LiDAR) and a
        tolerance [m] (None: no plane masks). A template is then compared only on its
        pixels whose ground point at the hypothesis lies on the surface within the
        tolerance (the pixels the one-height mapping is right for: not a roof above, nor a
        wall), and the hypothesis becomes the median surface height of those pixels.
        Hypotheses with fewer than :data:`MIN_PLANE_FRACTION` of the template on their
        plane are skipped.
    sar_smoothing_px : with a SAR reader, :func:`smooth_log_amplitude`'s sigma applied to
        its windows [px] (an array is taken as smoothed already).

    The defaults of similarity, template_px, search_px, min_score, plane_tol_m and
    sar_smoothing_px are the shipped run's (``adjustment.auto_*`` in config/config.yaml).
    """
    if similarity not in SIMILARITIES:
        raise ValueError(f"similarity {similarity!r}; expected one of {SIMILARITIES}")
    w, s = int(template_px), int(search_px)
    half = w + s
    sar_src, opt_src = sources(sar_image, opt_image, similarity, smoothing_px=sar_smoothing_px)
    g = np.arange(-half - w, half + w + 1, dtype=float)  # patch with descriptor margin
    gr, gc = np.meshgrid(g, g, indexing="ij")
    cg = np.linspace(g[0], g[-1], PATCH_MAP_NODES)
    cr, cc = np.meshgrid(cg, cg, indexing="ij")

    def basis(r, c):
        r, c = np.ravel(r) / half, np.ravel(c) / half
        return np.column_stack([np.ones_like(r), r, c, r * r, r * c, c * c])

    coarse_basis = basis(cr, cc)

    # the exact SAR -> optical mapping on a coarse grid around every candidate at every
    # height hypothesis, in one batch; a quadratic polynomial in between (the models are
    # smooth over a patch) and evaluated at any sub-pixel shift of the patch
    rows_i, cols_i = np.asarray(rows, int), np.asarray(cols, int)
    hyps = [np.atleast_1d(np.asarray(hh, float)) for hh in hypotheses]
    cand = np.repeat(np.arange(rows_i.size), [hh.size for hh in hyps])
    hflat = np.concatenate(hyps) if hyps else np.zeros(0)
    weights = [None] * hflat.size
    if surface is not None and plane_tol_m is not None and similarity == "census":
        # the template pixels on the hypothesis' plane, and the plane's height from all of
        # them (a height error moves the match along the epipolar curve: about 2 px per m
        # on the synthetic areas, so one noisy LiDAR root is not precise enough)
        weights, hplane = plane_weights(sar_model, surface, rows_i[cand], cols_i[cand],
                                         hflat, w, plane_tol_m)
        hflat = np.where(np.isfinite(hplane), hplane, hflat)
    lon, lat = sar_model.localize(rows_i[cand, None] + cr.ravel(), cols_i[cand, None] +
                                  cc.ravel(), hflat[:, None], **projection_kwargs(sar_model.localize, True))
    er, ec = opt_model.project(lon, lat, hflat[:, None], **projection_kwargs(opt_model.project, True))
    pinv = np.linalg.pinv(coarse_basis)
    coefs = np.einsum("kn,mnj->mkj", pinv, np.stack([er, ec], -1))  # (M, 6, 2)
    first = np.concatenate([[0], np.cumsum([hh.size for hh in hyps])])

    def optical_patch(coef, dr=0.0, dc=0.0):
        """Optical image resampled onto the SAR grid of a candidate shifted by (dr, dc)."""
        qr, qc = (basis(gr + dr, gc + dc) @ coef).T.reshape(2, *gr.shape)
        pat = opt_src.remap(qr.astype(np.float32), qc.astype(np.float32))
        if not np.all(np.isfinite(pat)):
            return None
        return optical_features(pat, similarity)[w:-w, w:-w]

    # the optical pixels a candidate's resamplings reach: its patch mappings at every
    # hypothesis, shifted by up to the search and the refinement steps
    reach = s + REFINE_ITER + 1.0
    gb = np.arange(g[0] - reach, g[-1] + reach + 1.0, 2.0)
    box_basis = basis(*(a.ravel() for a in np.meshgrid(gb, gb, indexing="ij")))

    def optical_box(m0, m1):
        q = np.einsum("pk,mkj->mpj", box_basis, coefs[m0:m1])  # (hyps, points, 2)
        return q[..., 0].min(), q[..., 0].max(), q[..., 1].min(), q[..., 1].max()

    out = []
    for ci, (r0, c0) in enumerate(zip(rows_i, cols_i)):
        if not sar_src.inside(r0, c0, half):
            continue
        sar_patch = sar_src.patch(r0, c0, half)
        if first[ci + 1] > first[ci]:
            opt_src.prepare(*optical_box(first[ci], first[ci + 1]))
        best = None
        for m in range(first[ci], first[ci + 1]):
            opt_patch = optical_patch(coefs[m])
            if opt_patch is None:
                continue
            if weights[m] is not None and weights[m].mean() < MIN_PLANE_FRACTION:  # type: ignore[union-attr]
                continue
            pk = _peak(_score_map(sar_patch, opt_patch, similarity, w, s, weights[m]))
            if pk is None:
                continue
            di, dj, sc, second = pk
            if sc >= min_score and sc - second >= min_gap and (best is None or sc > best[2]):
                best = (di, dj, sc, m)
        if best is None:
            continue
        di, dj, sc, m = best
        # sub-pixel refinement without pixel locking: resample the optical patch at the
        # current match and re-measure the (now small) offset, a few times
        ok = True
        for _ in range(REFINE_ITER):
            opt_patch = optical_patch(coefs[m], di, dj)
            pk = None if opt_patch is None else _peak(_score_map(sar_patch, opt_patch,
                                                                 similarity, w, s, weights[m]))
            if pk is None or max(abs(pk[0]), abs(pk[1])) > 1.0:
                ok = False
                break
            di, dj, sc = di + pk[0], dj + pk[1], pk[2]
            if np.hypot(pk[0], pk[1]) < REFINE_TOL_PX:
                break
        if not ok or max(abs(di), abs(dj)) > s:
            continue
        # consistency: the optical template at the match, searched in the SAR around the
        # candidate, must come back to the candidate
        t_opt = opt_patch[s:s + 2 * w + 1, s:s + 2 * w + 1]
        rev = _similarity_map(sar_patch, t_opt, similarity, weights[m])
        # (the patch is resampled at the match, so its centre shows the candidate: the
        # reverse peak must sit at offset 0)
        pk = _peak(rev, border_ok=True)
        if pk is None or np.hypot(pk[0], pk[1]) > consistency_px:
            continue
        out.append((r0, c0, r0 + di, c0 + dj, hflat[m], sc))
    a = np.array(out, dtype=float).reshape(-1, 6)
    # the optical point: the matched SAR-grid position through the exact models
    lon, lat = sar_model.localize(a[:, 2], a[:, 3], a[:, 4], **projection_kwargs(sar_model.localize, True))
    a[:, 2], a[:, 3] = opt_model.project(lon, lat, a[:, 4], **projection_kwargs(opt_model.project, True))
    log.info("automatic tie points: %d of %d candidates matched", a.shape[0], len(rows))
    return AutoTiePoints(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], len(rows))


def tie_point_candidates(sar_image, n_candidates: int, *, sar_smoothing_px: float = 0.0,
                         template_px: int = TEMPLATE_PX, search_px: int = SEARCH_PX):
    """SAR pixels that :func:`find_tie_points` tries: (rows, cols), integer-valued [px].

    Shi-Tomasi corners of the (optionally smoothed) SAR image, far enough from its edge for
    a template of ``template_px`` plus a search of ``search_px``, rounded to whole pixels.
    Known before any surface: the LiDAR near their rays can be read alone.
    ``sar_image`` may be a reader (:mod:`saropt.adjustment.tiepoints.windows`): the corners are then
    found by blocks (:func:`saropt.adjustment.tiepoints.corners.block_corners`, the same corners).
    """
    border = 2 * (template_px + search_px) + 1
    if is_reader(sar_image):
        rows, cols = block_corners(sar_image, sar_image.shape, n_candidates, border_px=border,
                                   smoothing_px=sar_smoothing_px)
        return np.round(rows), np.round(cols)
    return _candidates(smooth_log_amplitude(sar_image, sar_smoothing_px), n_candidates,
                       template_px, search_px)


def _candidates(smoothed, n_candidates, template_px, search_px):
    w = template_px + search_px
    rows, cols = sar_corners(smoothed, n_candidates, border_px=2 * w + 1)
    return np.round(rows), np.round(cols)


def height_hypotheses(sar_model, rows, cols, surface, h_range, *, max_hypotheses: int = 4,
                      height_step_m: float = 2.0) -> list[np.ndarray]:
    """Heights [m] to try per SAR candidate: where its ray meets ``surface`` (at most
    ``max_hypotheses``, the highest first; layover gives several), or without a surface a
    grid over ``h_range`` in ``height_step_m`` steps."""
    if surface is not None:
        _, roots = ray_surface_heights(sar_model, rows, cols, surface, h_range)
        return [r[::-1][:max_hypotheses] for r in roots]
    grid = np.arange(h_range[0], h_range[1] + 0.5 * height_step_m, height_step_m)
    return [grid] * np.size(rows)


def find_tie_points(sar_image, opt_image, sar_model, opt_model, *, n_candidates: int,
                    h_range, surface=None, height_step_m: float = 2.0,
                    max_hypotheses: int = 4, sar_smoothing_px: float = 0.0,
                    candidates=None, hypotheses=None, plane_surface=None,
                    **kwargs) -> AutoTiePoints:
    """Corners of the SAR image matched into the optical image (the whole pipeline).

    Parameters
    ----------
    n_candidates : SAR corners to try.
    h_range : (h_min, h_max) [m] of the scene.
    surface : callable (lon, lat) -> h [m] (LiDAR or SRTM); its ray intersections are the
        height hypotheses (at most ``max_hypotheses``, the highest first). Without it the
        hypotheses are a grid over ``h_range`` in ``height_step_m`` steps.
    sar_smoothing_px : Gaussian sigma on the SAR log amplitude before the similarity
        (:func:`smooth_log_amplitude`), for the corners and the similarity alike [px].
    candidates : (rows, cols) from :func:`tie_point_candidates` with the same image,
        ``n_candidates``, ``sar_smoothing_px``, ``template_px`` and ``search_px``, when the
        caller already has them (default: found here, the same way).
    hypotheses : the heights per candidate when the caller has them
        (:func:`height_hypotheses` with the same surface, range, ``max_hypotheses`` and
        ``height_step_m``; default: found here).
    plane_surface : the surface of the plane masks (``plane_tol_m``, census only), e.g. a
        LiDAR read near :func:`template_ground_points`; default ``surface``.
    kwargs : passed to :func:`match_tie_points`.

    ``sar_image`` and ``opt_image`` may be readers (:mod:`saropt.adjustment.tiepoints.windows`): the
    corners are then found by blocks and every candidate reads its own windows, with the
    same result as on the whole images and memory bounded by the windows.
    """
    # kwargs are match_tie_points' keywords: its defaults where they are not given
    tw = {"template_px": kwargs.get("template_px", TEMPLATE_PX),
          "search_px": kwargs.get("search_px", SEARCH_PX)}
    if is_reader(sar_image):
        kwargs["sar_smoothing_px"] = sar_smoothing_px
        if candidates is None:
            candidates = tie_point_candidates(sar_image, n_candidates,
                                              sar_smoothing_px=sar_smoothing_px, **tw)
    else:
        sar_image = smooth_log_amplitude(sar_image, sar_smoothing_px)
    if candidates is None:
        rows, cols = _candidates(sar_image, n_candidates, tw["template_px"], tw["search_px"])
    else:
        rows, cols = (np.asarray(a, float) for a in candidates)
    hyps = hypotheses if hypotheses is not None else height_hypotheses(
        sar_model, rows, cols, surface, h_range, max_hypotheses=max_hypotheses,
        height_step_m=height_step_m)
    return match_tie_points(sar_image, opt_image, sar_model, opt_model, rows, cols, hyps,
                            surface=plane_surface if plane_surface is not None else surface,
                            **kwargs)
