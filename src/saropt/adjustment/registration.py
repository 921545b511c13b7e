"""Dense SAR-optical image registration: CFOG descriptors correlated by FFT, over the whole
image and then over large templates (issue 27).

Both images must already share one geometry up to a small residual misregistration (a few
pixels): here the optical image resampled into the SAR geometry through a DEM
(:mod:`saropt.adjustment.optical_in_sar`), or two images on one map grid (the real
Sentinel-1 / -2 pairs of the tests). The method is that of Ye, Bruzzone, Shan, Bovolo and Zhu,
"Fast and robust matching for multimodal remote sensing image registration", IEEE TGRS
57(11), 2019 (CFOG): a dense descriptor of oriented gradients for each image
(:func:`saropt.matching.structural.structural_descriptor`, ROEWA gradient for the SAR, a
derivative of Gaussian for the optical), and the similarity of a shift the mean dot product
of the two descriptors over the overlap, computed for every shift at once by FFT
(the sum over the channels of their cross-correlations, divided by the cross-correlation of
the validity masks: pixels without data count for nothing).

1. **Global.** The whole reference against the whole moving image, shifts within
   ``search_px``: the first estimate, and its ambiguity (the highest score farther than
   ``exclusion_px`` from the peak, over the peak).
2. **Templates.** A grid of templates of ``2 template_px + 1`` px (CFOG's published use is
   templates of 100 px and more), each searched within ``refine_px`` of the global shift;
   a template counts when it holds enough valid pixels (``min_valid``), its peak is inside
   the search (not on its border), and its ambiguity is below ``max_ambiguity``.

The subpixel peak is the vertex of a parabola through the peak and its two neighbours along
each axis. That estimate is biased toward whole pixels (peak locking), and the bias does not
average out over templates that share one fractional shift; callers therefore iterate: apply
the estimate, resample, measure again (the residual shift is then near zero, where the
parabola is unbiased).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import fft
from scipy.ndimage import map_coordinates, maximum_filter

from saropt.errors import InputError
from saropt.matching.structural import StructuralParams, structural_descriptor_channel_major

#: orientation channels of the descriptor [-] (CFOG: 9)
N_ORIENT = 9
#: a score map's entries this close to the peak are its peak, not a second peak [px]
EXCLUSION_PX = 3
#: smallest overlap of a shift, as a share of the template's valid pixels [-]
MIN_OVERLAP = 0.5


@dataclass(frozen=True)
class RegistrationParams:
    """Parameters of :func:`register_images` (module docstring).

    template_px : half size of a template [px]; spacing_px: distance of template centres [px].
    search_px : half size of the global search [px]; refine_px: of the template search
        around the global shift [px].
    sigma_px : spatial smoothing of the descriptor channels [px].
    roewa_alpha_px, dog_sigma_px : scales of the SAR and the optical gradient [px].
    min_valid : a template needs this share of valid pixels in both images [-].
    max_ambiguity : a template (or the global search) whose second peak reaches this share of
        its first is ambiguous [-].
    """

    template_px: int = 64
    spacing_px: int = 64
    search_px: int = 24
    refine_px: int = 4
    sigma_px: float = 2.0
    roewa_alpha_px: float = 2.0
    dog_sigma_px: float = 1.0
    min_valid: float = 0.7
    max_ambiguity: float = 0.9

    def validate(self) -> None:
        for name in ("template_px", "spacing_px", "search_px", "refine_px"):
            if int(getattr(self, name)) < 1:
                raise InputError(f"{name} must be at least 1 px, got {getattr(self, name)}",
                                 field=name)
        if self.refine_px < 2:
            raise InputError(f"refine_px must be at least 2 px (a peak needs neighbours), got "
                             f"{self.refine_px}", field="refine_px")
        for name in ("sigma_px", "roewa_alpha_px", "dog_sigma_px"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be positive, got {getattr(self, name)}",
                                 field=name)
        if not (0 < self.min_valid <= 1 and 0 < self.max_ambiguity <= 1):
            raise InputError("min_valid and max_ambiguity must lie in (0, 1]",
                             field="min_valid / max_ambiguity")


@dataclass(frozen=True)
class Peak:
    """The best shift of a score map: ``row``, ``col`` [px] (subpixel), its ``score`` (mean
    descriptor dot product [-1, 1]), ``ambiguity`` (second peak / first, 1 when the first is not
    positive) and ``inside`` (False when the peak lies on the border of the search)."""

    row: float
    col: float
    score: float
    ambiguity: float
    inside: bool


@dataclass(frozen=True)
class TemplateOffsets:
    """Offsets of the templates: the reference's pixel (row, col) is the moving image's pixel
    (row + d_row, col + d_col) [px]; ``ok`` marks the templates that count (module
    docstring); ``score``, ``ambiguity``, ``valid`` (share of valid pixels) per template."""

    row: np.ndarray
    col: np.ndarray
    d_row: np.ndarray
    d_col: np.ndarray
    score: np.ndarray
    ambiguity: np.ndarray
    valid: np.ndarray
    ok: np.ndarray

    def __len__(self) -> int:
        return int(self.row.size)


@dataclass(frozen=True)
class Registration:
    """Outcome of :func:`register_images`: the ``global_peak`` and the ``templates``."""

    global_peak: Peak
    templates: TemplateOffsets


def descriptor(image, valid, *, gradient: str, params: RegistrationParams) -> np.ndarray:
    """(n, H, W) float32 CFOG descriptor of ``image``, zero where ``valid`` is False."""
    sp = StructuralParams(ref_gradient="roewa", other_gradient="dog", n_orient=N_ORIENT,
                          roewa_alpha_px=params.roewa_alpha_px,
                          dog_sigma_px=params.dog_sigma_px, spatial_sigma_px=params.sigma_px)
    img = np.where(valid, np.asarray(image, np.float32), 0.0).astype(np.float32)
    d = structural_descriptor_channel_major(img, valid, gradient=gradient, params=sp)
    d = np.ascontiguousarray(d.transpose(1, 0, 2))
    d *= np.asarray(valid, np.float32)[None]
    return d


def _xcorr_valid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_k sum_p a[k, p] b[k, p + d] for every d with the template ``a`` (n, h, w) inside
    ``b`` (n, H, W): a (H - h + 1, W - w + 1) array (FFT; no wrap-around for these d)."""
    h, w = a.shape[-2:]
    big_h, big_w = b.shape[-2:]
    shape = (fft.next_fast_len(big_h, real=True), fft.next_fast_len(big_w, real=True))
    fa = fft.rfft2(a, s=shape, workers=-1)
    fb = fft.rfft2(b, s=shape, workers=-1)
    prod = np.conj(fa) * fb
    if prod.ndim == 3:
        prod = prod.sum(axis=0)
    return fft.irfft2(prod, s=shape, workers=-1)[:big_h - h + 1, :big_w - w + 1]


def shift_scores(tmpl, tmpl_valid, area, area_valid) -> np.ndarray:
    """Score of every shift of the template inside the search area: the mean descriptor dot
    product over the pixels valid in both, NaN where they overlap on fewer than
    :data:`MIN_OVERLAP` of the template's valid pixels.

    tmpl : (n, h, w) descriptor, zero where ``tmpl_valid`` (h, w) is False; area : (n, H, W)
    likewise with ``area_valid``. Entry [i, j] is the shift (i, j) of the template's origin
    inside the area."""
    num = _xcorr_valid(tmpl, area)
    den = _xcorr_valid(np.asarray(tmpl_valid, np.float64), np.asarray(area_valid, np.float64))
    need = MIN_OVERLAP * max(float(np.count_nonzero(tmpl_valid)), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den >= need, num / np.maximum(den, 1e-9), np.nan)


def _vertex(m: float, c: float, p: float) -> float:
    """Offset of the vertex of the parabola through (-1, m), (0, c), (1, p), within +-0.5."""
    den = m - 2.0 * c + p
    if not np.isfinite(den) or den >= 0:
        return 0.0
    return float(np.clip(0.5 * (m - p) / den, -0.5, 0.5))


def find_peak(scores: np.ndarray, exclusion_px: int = EXCLUSION_PX) -> Peak:
    """The best entry of a score map (module docstring); NaN entries never win."""
    s = np.asarray(scores, np.float64)
    if not np.any(np.isfinite(s)):
        return Peak(np.nan, np.nan, np.nan, 1.0, False)
    i, j = np.unravel_index(np.nanargmax(s), s.shape)
    best = float(s[i, j])
    # the second peak: the best other local maximum farther than exclusion_px (the
    # shoulder of a broad first peak is no second peak)
    filled = np.where(np.isfinite(s), s, -np.inf)
    local = (filled == maximum_filter(filled, size=3, mode="nearest")) & np.isfinite(s)
    rr, cc = np.ogrid[:s.shape[0], :s.shape[1]]
    far = local & (np.maximum(np.abs(rr - i), np.abs(cc - j)) > exclusion_px)
    second = float(np.max(s[far])) if np.any(far) else -np.inf
    ambiguity = float(max(second, 0.0) / best) if best > 0 else 1.0
    inside = 0 < i < s.shape[0] - 1 and 0 < j < s.shape[1] - 1
    di = dj = 0.0
    if inside:
        di = _vertex(s[i - 1, j], best, s[i + 1, j])
        dj = _vertex(s[i, j - 1], best, s[i, j + 1])
    return Peak(i + di, j + dj, best, ambiguity, bool(inside))


def template_centres(shape, params: RegistrationParams):
    """(rows, cols) of the template grid inside an image of ``shape`` [px]: centres
    ``spacing_px`` apart, templates and their search inside the image."""
    reach = params.template_px + params.search_px + params.refine_px
    h, w = shape
    rows = np.arange(reach, h - reach, params.spacing_px)
    cols = np.arange(reach, w - reach, params.spacing_px)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    return rr.ravel(), cc.ravel()


def register_images(ref, ref_valid, moving, moving_valid, params: RegistrationParams, *,
                    ref_gradient: str = "roewa", moving_gradient: str = "dog",
                    prior=(0.0, 0.0), ref_use=None) -> Registration:
    """Register ``moving`` to ``ref`` (two (H, W) images of one geometry): the global peak
    within ``search_px`` of ``prior`` (row, col) [px], then the template grid within
    ``refine_px`` of it. A reference pixel p shows what ``moving`` shows at p + offset.

    ``ref_valid``, ``moving_valid``: the pixels with data (the descriptors' gradients see
    only them); ``ref_use``: optional (H, W) bool, the reference pixels the similarity sums
    over (e.g. those where the common geometry is right), default every valid one."""
    params.validate()
    ref = np.asarray(ref)
    if np.shape(moving) != ref.shape:
        raise InputError(f"the images to register differ in shape: {ref.shape} and "
                         f"{np.shape(moving)}", field="shape")
    rv = np.asarray(ref_valid, bool) & np.isfinite(ref)
    mv = np.asarray(moving_valid, bool) & np.isfinite(moving)
    da = descriptor(ref, rv, gradient=ref_gradient, params=params)
    db = descriptor(moving, mv, gradient=moving_gradient, params=params)
    if ref_use is not None:
        rv = rv & np.asarray(ref_use, bool)
        da *= rv[None]
    s = params.search_px
    p0r, p0c = int(round(prior[0])), int(round(prior[1]))
    h, w = ref.shape
    # the reference without a border of s around the prior, against the whole moving image
    r0, r1 = s + max(-p0r, 0), h - s - max(p0r, 0)
    c0, c1 = s + max(-p0c, 0), w - s - max(p0c, 0)
    if r1 - r0 < 8 or c1 - c0 < 8:
        raise InputError(f"the images ({h} x {w} px) are too small for a search of {s} px "
                         f"around the prior shift ({p0r}, {p0c}) px", field="search_px")
    sc = shift_scores(da[:, r0:r1, c0:c1], rv[r0:r1, c0:c1],
                      db[:, r0 + p0r - s:r1 + p0r + s, c0 + p0c - s:c1 + p0c + s],
                      mv[r0 + p0r - s:r1 + p0r + s, c0 + p0c - s:c1 + p0c + s])
    g = find_peak(sc)
    g = Peak(g.row - s + p0r, g.col - s + p0c, g.score, g.ambiguity, g.inside)
    return Registration(g, template_offsets(da, rv, db, mv, params, g))


def template_offsets(da, rv, db, mv, params: RegistrationParams, around: Peak) -> TemplateOffsets:
    """The template grid's offsets (module docstring, step 2), searched within ``refine_px``
    of the shift ``around`` (a global peak)."""
    t, q = params.template_px, params.refine_px
    rows, cols = template_centres(rv.shape, params)
    n = rows.size
    out = {k: np.full(n, np.nan) for k in ("d_row", "d_col", "score", "ambiguity", "valid")}
    ok = np.zeros(n, bool)
    if not np.isfinite(around.row):
        return TemplateOffsets(rows, cols, **out, ok=ok)
    gr, gc = int(round(around.row)), int(round(around.col))
    h, w = rv.shape
    for k, (r, c) in enumerate(zip(rows, cols)):
        a0, a1, b0, b1 = r - t, r + t + 1, c - t, c + t + 1
        s0, s1, u0, u1 = a0 + gr - q, a1 + gr + q, b0 + gc - q, b1 + gc + q
        if s0 < 0 or u0 < 0 or s1 > h or u1 > w:
            continue
        tv, av = rv[a0:a1, b0:b1], mv[s0:s1, u0:u1]
        valid = min(float(tv.mean()), float(mv[a0 + gr:a1 + gr, b0 + gc:b1 + gc].mean()))
        out["valid"][k] = valid
        if valid < params.min_valid:
            continue
        p = find_peak(shift_scores(da[:, a0:a1, b0:b1], tv, db[:, s0:s1, u0:u1], av))
        out["d_row"][k] = p.row - q + gr
        out["d_col"][k] = p.col - q + gc
        out["score"][k], out["ambiguity"][k] = p.score, p.ambiguity
        ok[k] = p.inside and p.score > 0 and p.ambiguity < params.max_ambiguity
    return TemplateOffsets(rows, cols, **out, ok=ok)


#: rounds of (resample with the current estimate, measure, estimate) at most, and their stop
#: (the largest change of the mapping at the image corners) [px]
ALIGN_ROUNDS = 4
ALIGN_TOL_PX = 0.02
#: the first round's rejection threshold, in units of the final one [-]: before the first
#: estimate an affine's offsets spread around their median by more than the final threshold
#: (0.3 % over 1000 px is 3 px), and a tight first cut would keep only the centre
FIRST_ROUND_FACTOR = 3.0


def first_round_threshold(threshold_px: float, round_index: int) -> float:
    """The rejection threshold of round ``round_index`` (0 first) [px]."""
    return float(threshold_px) * (FIRST_ROUND_FACTOR if round_index == 0 else 1.0)


@dataclass
class Alignment:
    """Outcome of :func:`refine_mapping`: the ``result`` (an
    :class:`saropt.adjustment.estimate.AdjustmentResult`, None when the last estimate
    failed, ``error`` its exception), the ``registration`` of the last round, the
    ``rounds`` run and the last round's tie points ``pred_row``, ``pred_col``,
    ``meas_row``, ``meas_col`` [px]."""

    result: Any
    registration: Registration
    rounds: int
    pred_row: np.ndarray
    pred_col: np.ndarray
    meas_row: np.ndarray
    meas_col: np.ndarray
    error: Exception | None = None


def _sample_map(a, r, c):
    """Bilinear samples of the (H, W) map ``a`` at (r, c), NaN outside it or next to NaN."""
    h, w = a.shape
    inside = np.isfinite(r) & np.isfinite(c) & (r >= 0) & (r <= h - 1) & (c >= 0) & (c <= w - 1)
    v = map_coordinates(a, [np.where(inside, r, 0.0), np.where(inside, c, 0.0)], order=1,
                        mode="nearest")
    return np.where(inside, v, np.nan)


def refine_mapping(ref, ref_valid, sample, row_map, col_map, params: RegistrationParams, *,
                   fit_kw: dict, probe, ref_use=None, ref_gradient: str = "roewa",
                   moving_gradient: str = "dog") -> Alignment:
    """The bias b of a mapping into the moving image, by rounds of (resample, register,
    estimate) (module docstring).

    ``row_map``, ``col_map`` (H, W): where each reference pixel lies in the moving image
    before the bias; ``sample(rows, cols)``: the moving image sampled there, (H, W), NaN
    without data. A template at p with offset d is the tie point predicted at the maps at p,
    measured at the bias-corrected maps at p + d. ``fit_kw``: keywords of
    :func:`saropt.adjustment.estimate.estimate_bias` (``threshold_px`` the final rejection
    threshold; the first round's is :func:`first_round_threshold`). Rounds stop when the
    corrected mapping moves less than :data:`ALIGN_TOL_PX` at the ``probe`` (rows, cols)."""
    from saropt.adjustment.estimate import estimate_bias
    from saropt.errors import ConvergenceError
    from saropt.sensors.bias import ImageBias

    bias, res = ImageBias(), None
    for k in range(ALIGN_ROUNDS):
        cr, cc = bias.apply(row_map, col_map)
        moving = sample(cr, cc)
        reg = register_images(ref, ref_valid, moving, np.isfinite(moving), params,
                              ref_gradient=ref_gradient, moving_gradient=moving_gradient,
                              ref_use=ref_use)
        t = reg.templates
        r, c = t.row[t.ok].astype(np.float64), t.col[t.ok].astype(np.float64)
        pts = [_sample_map(row_map, r, c), _sample_map(col_map, r, c),
               _sample_map(cr, r + t.d_row[t.ok], c + t.d_col[t.ok]),
               _sample_map(cc, r + t.d_row[t.ok], c + t.d_col[t.ok])]
        fin = np.logical_and.reduce([np.isfinite(v) for v in pts])
        pr, pc, mr, mc = (v[fin] for v in pts)
        kw: dict[str, Any] = dict(fit_kw)
        kw["threshold_px"] = first_round_threshold(fit_kw["threshold_px"], k)
        try:
            res = estimate_bias(pr, pc, mr, mc, robust_start=True, **kw)
        except (InputError, ConvergenceError) as exc:
            return Alignment(None, reg, k + 1, pr, pc, mr, mc, error=exc)
        before = np.array(bias.apply(*probe))
        bias = res.bias
        if np.max(np.abs(np.array(bias.apply(*probe)) - before)) < ALIGN_TOL_PX:
            break
    return Alignment(res, reg, k + 1, pr, pc, mr, mc)


def align_images(ref, ref_valid, moving, moving_valid, params: RegistrationParams, *,
                 model: str = "shift", threshold_px: float = 1.0, ref_gradient: str = "roewa",
                 moving_gradient: str = "dog", ref_use=None):
    """The mapping of two images on one grid: (result, registration of the last round).

    ``result`` (:class:`saropt.adjustment.estimate.AdjustmentResult`) holds the bias b with
    ref pixel p showing what ``moving`` shows at b.apply(p) (``model`` "shift" or "affine",
    a robust fit with ``threshold_px``): :func:`refine_mapping` with the identity maps,
    stopped at the image corners. Raises what the last estimate raised."""
    import cv2

    h, w = np.shape(ref)
    rr, cc = np.mgrid[0:h, 0:w].astype(np.float64)
    corners = (np.array([0.0, 0.0, h - 1.0, h - 1.0]), np.array([0.0, w - 1.0, 0.0, w - 1.0]))
    mov = np.where(moving_valid, np.asarray(moving, np.float32), np.nan).astype(np.float32)

    def sample(rows, cols):
        return cv2.remap(mov, cols.astype(np.float32), rows.astype(np.float32), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)

    al = refine_mapping(ref, ref_valid, sample, rr, cc, params,
                        fit_kw={"model": model, "threshold_px": float(threshold_px)},
                        probe=corners, ref_use=ref_use, ref_gradient=ref_gradient,
                        moving_gradient=moving_gradient)
    if al.error is not None:
        raise al.error
    return al.result, al.registration
