"""Hierarchical semi-global matching over a generic cost volume (Hirschmueller 2008,
section 3.1.2 "Hierarchical calculation of mutual information").

The matcher sees a pyramid of `LevelProblem` objects, finest first. Each level knows its
reference image, its number of hypotheses D and the affine map from hypothesis index k to
a level-independent value (disparity in full-resolution pixels, or height in metres):
``value = value0 + k * value_step``. It builds its own (H, W, D) cost volume (the geometry
lives there), returns the pixel pairs that a hypothesis map puts in correspondence (for
the MI joint histogram) and may apply a consistency check (left-right).

Matching runs coarse to fine. At the coarsest level MI starts from a random hypothesis
map and is re-estimated ``coarse_iterations`` times; each finer level computes its MI
table from the upsampled coarser result and, with ``band_margin`` set, restricts each
pixel to hypotheses between the local (3 x 3) minimum and maximum of the upsampled coarser
result widened by ``band_margin`` hypotheses (pixels without a coarse value keep the full
range).
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter, minimum_filter

from saropt.errors import InputError
from saropt.matching import mi
from saropt.matching.cost_filter import box_filter_costs
from saropt.matching.confidence import Confidence, combined_score, curve_measures
from saropt.matching.costs import COST_SCALE, apply_band, check_cost, cost_weights
from saropt.matching.postprocess import min_region_filter, subpixel_quadratic, wta
from saropt.matching.sgm import aggregate_paths
from saropt.matching.structural import StructuralParams

log = logging.getLogger(__name__)

#: largest number of pyramid levels
MAX_LEVELS = 4


@dataclass(frozen=True)
class SGMParams:
    """Parameters of the hierarchical matcher.

    cost : one of :data:`saropt.matching.costs.COSTS`; alpha : weight of MI in Eq. 43, in
    [0, 1]; structural_weight : weight of the structural cost in structural_census;
    structural : the descriptor's :class:`~saropt.matching.structural.StructuralParams`.
    p1, p2 : SGM penalties as fractions of the cost scale (1.0 = worst match cost).
    paths : 8 or 16; levels : 1..4 pyramid levels.
    adaptive_p2 : divide P2 by the guide-image intensity step (Eq. 13).
    census_window : (rows, cols); mi_bins : intensity bins of MI.
    coarse_iterations : MI re-estimations at the coarsest level from a random start.
    band_margin : hypotheses added around the coarser result (None: no narrowing).
    subpixel : quadratic refinement; lr_check : consistency check with lr_threshold_px.
    min_region : minimum region size [px] (0: off, as in the paper); seed : random start.
    cost_filter_px : side of the box mean of every cost slice before SGM [px of every
        level], odd, 0 off (:mod:`saropt.matching.cost_filter`; :func:`level_filter_px`).

    The defaults of the fields that are ``matching`` config keys are the shipped run's
    (config/config.yaml; tests/test_config.py checks they agree): a library caller
    matches as the workflow does. mi_bins, coarse_iterations and band_margin are no config
    keys.
    """

    cost: str = "census"
    alpha: float = 0.5
    p1: float = 0.6
    p2: float = 2.8
    paths: int = 16
    levels: int = 4
    adaptive_p2: bool = False
    census_window: tuple[int, int] = (7, 9)
    mi_bins: int = mi.DEFAULT_BINS
    coarse_iterations: int = 3
    band_margin: int | None = None
    subpixel: bool = True
    lr_check: bool = True
    lr_threshold_px: float = 1.0
    min_region: int = 0
    seed: int = 2018
    structural_weight: float = 0.5
    structural: StructuralParams = StructuralParams()
    cost_filter_px: int = 21

    def validate(self) -> None:
        cost_weights(self.cost, self.alpha, self.structural_weight)
        self.structural.validate()
        if self.paths not in (8, 16):
            raise InputError(f"paths must be 8 or 16, got {self.paths!r}", field="paths")
        if not (1 <= int(self.levels) <= MAX_LEVELS):
            raise InputError(f"levels must be 1..{MAX_LEVELS}, got {self.levels!r}",
                             field="levels")
        if not (0 <= self.p1 <= self.p2):
            raise InputError(f"need 0 <= p1 <= p2, got p1={self.p1}, p2={self.p2}", field="p2")
        if self.cost_filter_px < 0 or (self.cost_filter_px > 1 and self.cost_filter_px % 2 == 0):
            raise InputError(f"cost_filter_px must be 0 (off) or odd, got {self.cost_filter_px!r}",
                             field="cost_filter_px")
        if self.mi_bins < 2 or self.mi_bins > 4096:
            raise InputError(f"mi_bins must be in [2, 4096], got {self.mi_bins}",
                             field="mi_bins")

    @property
    def weights(self) -> tuple[float, float]:
        """(weight of MI, weight of Census)."""
        return check_cost(self.cost, self.alpha, self.structural_weight)

    @property
    def w_struct(self) -> float:
        """Weight of the structural cost."""
        return cost_weights(self.cost, self.alpha, self.structural_weight)[2]


class LevelProblem(ABC):
    """One pyramid level of a matching problem (see module docstring)."""

    #: (H, W) of the reference at this level
    shape: tuple[int, int]
    #: number of hypotheses D
    n_hyp: int
    #: value of hypothesis 0 and value step per hypothesis (level-independent units)
    value0: float
    value_step: float
    #: (H, W) bool, reference pixels with data
    ref_valid: np.ndarray
    #: (H, W) float32 guide image in 8-bit grey levels (for adaptive P2)
    guide: np.ndarray
    #: the finest level's per-pixel confidence, set by :func:`match_level` (``finest``)
    confidence: Confidence | None = None
    #: (H, W) float32 left-right distance [hypothesis steps] of the last consistency
    #: check, where the geometry measures it (else None)
    lr_distance: np.ndarray | None = None
    #: (H, W) float true hypothesis index (NaN none), set by a caller that knows the truth:
    #: the finest level then measures the oracle rates (:func:`oracle_rates`)
    truth_index: np.ndarray | None = None
    #: the finest level's oracle rates, set by :func:`match_level`
    oracle: dict | None = None

    @abstractmethod
    def cost_volume(self, w_mi: float, w_census: float, table: np.ndarray | None,
                    census_window, out: np.ndarray | None = None, *, w_struct: float = 0.0,
                    structural: StructuralParams | None = None) -> np.ndarray:
        """(H, W, D) uint16 cost volume (written into ``out`` when given); table the
        uint16 MI table when w_mi > 0; w_struct the weight of the structural cost with
        the descriptor's ``structural`` parameters."""

    @abstractmethod
    def mi_pairs(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference and matched MI bins (1-D, same length) of the correspondences given by
        a (H, W) float hypothesis map (NaN = none)."""

    def consistency(self, total: np.ndarray, index: np.ndarray, threshold_px: float):
        """(H, W) bool of pixels passing a left-right check, or None when not available."""
        return None

    def winner_inside(self, index: np.ndarray) -> np.ndarray | None:
        """(H, W) bool: the pixels whose match at hypothesis ``index`` (int, (H, W)) lies
        inside the other image on valid data, or None when the geometry does not tell
        (the raw cost's COST_SCALE then marks it; needed once the costs are filtered)."""
        return None

    def finish(self, total: np.ndarray, cost: np.ndarray, params: "SGMParams"):
        """Optional fused WTA + subpixel + checks for this geometry: (H, W) float32 index
        with NaN invalid, or None to use the generic steps."""
        return None

    def index_of(self, value: np.ndarray) -> np.ndarray:
        return (value - self.value0) / self.value_step

    def value_of(self, index: np.ndarray) -> np.ndarray:
        return self.value0 + index * self.value_step


def upsample_nearest(a: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour upsampling of a coarse (h, w) map to ``shape`` (factor ~2)."""
    rows = np.minimum(np.arange(shape[0]) * a.shape[0] // shape[0], a.shape[0] - 1)
    cols = np.minimum(np.arange(shape[1]) * a.shape[1] // shape[1], a.shape[1] - 1)
    return a[rows[:, None], cols[None, :]]


def _mi_table(level: LevelProblem, index: np.ndarray, nbins: int) -> np.ndarray:
    a, b = level.mi_pairs(index)
    if a.size == 0:
        raise InputError("no valid correspondence to estimate mutual information from "
                         "(all-nodata tile, or no overlap in the search range)", field="image")
    hist = np.bincount(a.astype(np.int64) * nbins + b.astype(np.int64),
                       minlength=nbins * nbins).astype(np.float64).reshape(nbins, nbins)
    return mi.normalise_mi_table(mi.mi_cost_table(hist), hist, COST_SCALE)


def _band(prior_index: np.ndarray, n_hyp: int, margin: int):
    finite = np.isfinite(prior_index)
    hi_src = np.where(finite, prior_index, -np.inf)
    lo_src = np.where(finite, prior_index, np.inf)
    lo = minimum_filter(lo_src, size=3, mode="nearest")
    hi = maximum_filter(hi_src, size=3, mode="nearest")
    none = ~np.isfinite(lo)
    lo = np.where(none, 0, np.floor(np.where(none, 0, lo)) - margin)
    hi = np.where(none, n_hyp - 1, np.ceil(np.where(none, 0, hi)) + margin)
    return (np.clip(lo, 0, n_hyp - 1).astype(np.int32),
            np.clip(hi, 0, n_hyp - 1).astype(np.int32))


#: a winner within this many hypotheses of the true one counts as found [-]
ORACLE_TOLERANCE = 1


def winner_near_truth(volume: np.ndarray, truth_index: np.ndarray,
                      tolerance: int = ORACLE_TOLERANCE) -> tuple[int, int]:
    """(pixels with a true hypothesis inside the range, those among them whose lowest
    ``volume`` hypothesis is within ``tolerance`` of it)."""
    idx, _ = wta(volume)
    t = np.asarray(truth_index, np.float64)
    has = np.isfinite(t) & (t > -0.5) & (t < volume.shape[2] - 0.5)
    near = has & (np.abs(idx - np.rint(np.where(has, t, 0))) <= tolerance)
    return int(has.sum()), int(near.sum())


def level_filter_px(size_px: int, level: int) -> int:
    """The cost filter's window at pyramid ``level`` [px of that level]: ``size_px`` at every
    level (0 = off).

    The same pixels at every level, so a coarser level pools 4**level times more ground.
    Chosen on the parameter areas (param, param2; docs/studies/matching-error-budget.md):
    a window scaled to the same ground at each level kept worse heights with mi_census on
    both (median error of the kept points 2.62 / 2.10 m against 2.30 / 2.04 m at 21 px).
    """
    del level  # the same at every level: see the docstring
    return int(size_px) if size_px > 1 else 0


def match_level(level: LevelProblem, params: SGMParams, table, prior_index, workspace=None,
                *, finest: bool = False, level_index: int = 0):
    """Cost volume, SGM, WTA, subpixel and checks at one level.

    workspace : optional `saropt.matching.sgm.Workspace` whose volumes are reused.
    finest : also set ``level.confidence`` (:mod:`saropt.matching.confidence`) from the
        summed cost curve (generic WTA path only).
    Returns (H, W) float32 hypothesis index, NaN where invalid.
    """
    w_mi, w_cen = params.weights
    vshape = level.shape + (level.n_hyp,)
    cost = level.cost_volume(w_mi, w_cen, table, params.census_window,
                             out=None if workspace is None else
                             workspace.array("cost", vshape, np.uint16),
                             w_struct=params.w_struct, structural=params.structural)
    filter_px = level_filter_px(params.cost_filter_px, level_index)
    filtered = filter_px > 1
    truth = level.truth_index if finest else None
    if truth is not None:
        n_truth, raw_hits = winner_near_truth(cost, truth)
    if filtered:
        box_filter_costs(cost, filter_px)
    if truth is not None:
        filt_hits = winner_near_truth(cost, truth)[1] if filtered else raw_hits
    if prior_index is not None and params.band_margin is not None:
        lo, hi = _band(prior_index, level.n_hyp, int(params.band_margin))
        apply_band(cost, lo, hi)
    p1 = int(round(params.p1 * COST_SCALE))
    p2 = int(round(params.p2 * COST_SCALE))
    total = aggregate_paths(cost, p1, p2, paths=params.paths,
                            guide=level.guide if params.adaptive_p2 else None,
                            out=None if workspace is None else
                            workspace.array("total", vshape, np.uint16))
    if truth is not None:
        agg_hits = winner_near_truth(total, truth)[1]
        level.oracle = {"pixels_with_truth": n_truth, "tolerance_hypotheses": ORACLE_TOLERANCE,
                        "chance": min(1.0, (2 * ORACLE_TOLERANCE + 1) / level.n_hyp),
                        "raw_cost": raw_hits / max(n_truth, 1),
                        "filtered_cost": filt_hits / max(n_truth, 1),
                        "aggregated_cost": agg_hits / max(n_truth, 1)}
    index = level.finish(total, cost, params)
    if index is None:
        idx, best = wta(total)
        # a winner whose own match is outside the other image or on nodata is no match
        inside = level.winner_inside(idx) if filtered else None
        if inside is None:
            inside = np.take_along_axis(cost, idx[..., None], 2)[..., 0] < COST_SCALE
        valid = level.ref_valid & inside
        del cost
        index = subpixel_quadratic(total, idx) if params.subpixel else idx.astype(np.float32)
        level.lr_distance = None
        if params.lr_check:
            ok = level.consistency(total, index, params.lr_threshold_px)
            if ok is not None:
                valid &= ok
        index[~valid] = np.nan
        if finest:
            pkrn, amb = curve_measures(total, idx)
            lr = (np.zeros(index.shape, np.float32) if level.lr_distance is None
                  else level.lr_distance)
            score = combined_score(pkrn, amb, lr, params.lr_threshold_px)
            level.confidence = Confidence(pkrn, amb, lr, score).masked(valid)
    if params.min_region > 0:
        index = min_region_filter(index, params.min_region, max_diff=1.0)
    return index


def match_pyramid(levels: Sequence[LevelProblem], params: SGMParams, workspace=None) -> np.ndarray:
    """Coarse-to-fine matching over a pyramid (finest first, as many levels as given).

    workspace : optional `saropt.matching.sgm.Workspace` (volumes reused across calls).

    Returns the finest level's (H, W) float32 hypothesis index (NaN invalid).
    """
    params.validate()
    if not levels[0].ref_valid.any():
        raise InputError("the reference image has no valid pixel (all nodata)", field="image")
    w_mi, _ = params.weights
    rng = np.random.default_rng(params.seed)
    prior = None
    for li in range(len(levels) - 1, -1, -1):
        level = levels[li]
        if prior is not None:
            value = upsample_nearest(levels[li + 1].value_of(prior), level.shape)
            prior = level.index_of(value).astype(np.float32)
        table = None
        iterations = 1
        if w_mi > 0 and prior is None:
            iterations = max(1, int(params.coarse_iterations))
            prior = rng.integers(0, level.n_hyp, size=level.shape).astype(np.float32)
            start = prior
        for it in range(iterations):
            if w_mi > 0:
                table = _mi_table(level, prior, params.mi_bins)  # type: ignore[arg-type]  # set above
            band_prior = None if (li == len(levels) - 1) else prior
            index = match_level(level, params, table, band_prior, workspace, finest=li == 0,
                                level_index=li)
            log.debug("level %d iteration %d: %.1f%% valid", li, it,
                      100.0 * np.isfinite(index).mean())
            prior = index
        # prior is set: every level runs at least one iteration
        if w_mi > 0 and li == len(levels) - 1 and not np.isfinite(prior).any():  # type: ignore[arg-type]
            prior = start
    return prior  # type: ignore[return-value]
