"""SAR-optical dense matching along epipolar curves, without normal images (paper 2.4).

The reference image (the SAR) keeps its geometry. Hypothesis k of reference pixel p is a
height h_k(p) = h0(p) + k * step over the search range (the area's mean height +- 20 m,
or per pixel around an SRTM height); its match is the other image (the optical) sampled
bilinearly where p at h_k projects: ``other.project(*ref.localize(p, h_k), h_k)``, i.e. a
step along p's epipolar curve. The height step is chosen so one step moves about
``step_px`` (1) pixel of the other image along the curve. Positions come from a coarse
projection grid whose interpolation error is measured and kept below 0.05 px
(`saropt.matching.projection_grid`).

The generic kernels then do the rest: for each hypothesis the other image is warped into
reference geometry, its census (in the reference pixel neighbourhood) and MI bins give a
cost slice; SGM, WTA, subpixel refinement and the hierarchy are those of
`saropt.matching.hierarchy`. The left-right check uses the same summed cost S: every
(p, k) votes for the other-image pixel it lands on, the other pixel keeps the height of
its lowest S (the "right-view" winner, as Hirschmueller 2008 3.4 reads the right
disparity off the left volume), and p is kept where its own height agrees with that of
the pixel it lands on within ``lr_threshold_px`` height steps.

Written against `SensorModel` only: SAR-optical, optical-optical (Pleiades) and SAR-SAR
pairs go through the same code.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from saropt.errors import InputError
from saropt.matching import mi
from saropt.matching.confidence import Confidence
from saropt.matching.census import census_transform, check_census_window, hamming_lut
from saropt.matching.costs import COST_SCALE
from saropt.matching.epipolar_kernels import (
    left_right_distance,
    other_view_heights,
    epipolar_cost_volume,
    warp_slice,
)
from saropt.matching.height_summary import (  # noqa: F401  (re-exported: match.py, tests)
    SUMMARY_CHUNK_PX,
    height_map_summary,
)
from saropt.matching.hierarchy import LevelProblem, SGMParams, match_pyramid
from saropt.matching.projection_grid import (
    GRID_TOLERANCE_PX,
    ProjectionGrid,
    fit_projection_grid,
)
from saropt.matching.rectified import downsample, valid_mask
from saropt.matching.sgm import guide_image
from saropt.matching.structural import (
    StructuralParams,
    add_structural_cost_of_image,
    structural_descriptor_channel_major,
)
from saropt.sensors.base import SensorModel

log = logging.getLogger(__name__)

#: paper's height search half-range [m]
DEFAULT_HALFRANGE_M = 20.0
#: movement along the epipolar curve per height step [px of the other image]
DEFAULT_STEP_PX = 1.0
#: below this sensitivity [px/m] the pair has no usable parallax (10 km per pixel)
MIN_PX_PER_M = 1e-4


class EpipolarLevel(LevelProblem):
    """One pyramid level: reference and other image at 1 / 2**level, positions in that
    level's pixels of the other image, height step 2**level times the finest."""

    def __init__(self, ref, ref_valid, other, other_valid, coef, h0, step, n_hyp, h_mid,
                 h_half, quant_ref, quant_other, nbins):
        self.ref, self.ref_valid = ref, ref_valid
        self.other, self.other_valid = other, other_valid
        self.coef, self.h0, self.step = coef, h0, float(step)
        self.h_mid, self.h_half = float(h_mid), float(h_half)
        self.shape = ref.shape
        self.n_hyp = int(n_hyp)
        self.value0, self.value_step = 0.0, self.step     # per pixel: see value_of
        self.nbins = nbins
        self.quant_ref, self.quant_other = quant_ref, quant_other
        self._census_ref = {}
        self._descriptor = {}

    @cached_property
    def guide(self):
        return guide_image(self.ref, self.ref_valid)

    @cached_property
    def bref(self):
        return mi.quantise(self.ref, *self.quant_ref, nbins=self.nbins)

    def value_of(self, index):
        return self.h0 + index * self.step

    def index_of(self, value):
        return (value - self.h0) / self.step

    def warped(self, k):
        out = np.empty(self.shape, np.float32)
        ok = np.empty(self.shape, np.bool_)
        warp_slice(self.coef, self.h0, float(k), self.step, self.h_mid, self.h_half,
                   self.other, self.other_valid, out, ok)
        return out, ok

    def ref_descriptor_channel_major(self, structural: StructuralParams):
        """The reference's structural descriptor at this level, (H, n, W) (cached per
        parameters)."""
        if structural not in self._descriptor:
            self._descriptor[structural] = structural_descriptor_channel_major(
                self.ref, self.ref_valid, gradient=structural.ref_gradient, params=structural)
        return self._descriptor[structural]

    def ref_descriptor(self, structural: StructuralParams):
        """The reference's (H, W, n) structural descriptor at this level (a view)."""
        return self.ref_descriptor_channel_major(structural).transpose(0, 2, 1)

    def cost_volume(self, w_mi, w_census, table, census_window, out=None, *, w_struct=0.0,
                    structural=None):
        rows, cols = check_census_window(census_window)
        h, w = self.shape
        cost = np.empty((h, w, self.n_hyp), np.uint16) if out is None else out
        lut = hamming_lut(rows * cols - 1, COST_SCALE)
        if w_census > 0 and (rows, cols) not in self._census_ref:
            self._census_ref[(rows, cols)] = census_transform(self.ref, (rows, cols))
        cref = self._census_ref.get((rows, cols), np.zeros((h, w), np.uint64))
        table = np.zeros((1, 1), np.uint16) if table is None else table
        bref = self.bref if w_mi > 0 else np.zeros((h, w), np.uint16)
        epipolar_cost_volume(self.coef, self.h0, self.step, self.h_mid, self.h_half,
                             self.other, self.other_valid, cref, bref, self.ref_valid,
                             rows, cols, lut, table, float(w_mi), float(w_census),
                             float(self.quant_other[0]), float(self.quant_other[1]),
                             int(self.nbins), cost)
        if w_struct > 0:
            # the other image resampled into the reference geometry at each hypothesis, so
            # that both descriptors' orientations are the reference's axes
            sp = StructuralParams() if structural is None else structural
            dref = self.ref_descriptor_channel_major(sp)
            for k in range(self.n_hyp):
                img, ok = self.warped(k)
                add_structural_cost_of_image(cost, k, dref, img, ok, self.ref_valid,
                                             float(w_struct), sp, sp.other_gradient,
                                             float(COST_SCALE))
        return cost

    def winner_inside(self, index):
        out = np.empty(self.shape, np.float32)
        ok = np.empty(self.shape, np.bool_)
        warp_slice(self.coef, self.h0 + index.astype(np.float64) * self.step, 0.0, self.step,
                   self.h_mid, self.h_half, self.other, self.other_valid, out, ok)
        return ok

    def mi_pairs(self, index):
        k = np.where(np.isfinite(index), index, 0.0)
        out = np.empty(self.shape, np.float32)
        ok = np.empty(self.shape, np.bool_)
        # per-pixel hypothesis: warp with h0 shifted by the pixel's own index
        warp_slice(self.coef, self.h0 + k * self.step, 0.0, self.step, self.h_mid,
                   self.h_half, self.other, self.other_valid, out, ok)
        sel = ok & self.ref_valid & np.isfinite(index)
        return self.bref[sel], mi.quantise(out[sel], *self.quant_other, nbins=self.nbins)

    def consistency(self, total, index, threshold_px):
        ho, wo = self.other.shape
        other_h = other_view_heights(total, self.coef, self.h0, self.step, self.h_mid,
                                      self.h_half, ho, wo)
        self.lr_distance = left_right_distance(index, self.coef, self.h0, self.step, self.h_mid,
                                               self.h_half, other_h)
        with np.errstate(invalid="ignore"):
            return self.lr_distance <= float(threshold_px)


@dataclass
class EpipolarMatch:
    """Result of `match_epipolar`, all (H, W) in reference geometry.

    height : float32 matched height [m above the ellipsoid], NaN invalid.
    disparity : float32 signed position along the epipolar curve relative to the search
        centre (base height) [px of the other image, about step_px per hypothesis].
    valid : bool.
    base_height : float64 search centre [m]; step_m : height step [m]; n_hyp : hypotheses.
    grid : the projection grid (its measured max_error_px, spacing).
    confidence : the finest level's :class:`~saropt.matching.confidence.Confidence`
        (NaN where no height), None where the finest level did not compute it.
    oracle : the finest level's oracle rates when ``truth_height`` was given, else None.
    """

    height: np.ndarray
    disparity: np.ndarray
    valid: np.ndarray
    base_height: np.ndarray
    step_m: float
    n_hyp: int
    px_per_m: float
    grid: ProjectionGrid
    confidence: Confidence | None = None
    oracle: dict | None = None

    def info(self) -> dict:
        return {"step_m": self.step_m, "hypotheses": self.n_hyp,
                "px_per_m": self.px_per_m, "grid_spacing_px": int(self.grid.spacing),
                "grid_max_error_px": float(self.grid.max_error_px),
                "grid_p99_error_px": float(self.grid.p99_error_px),
                "valid_fraction": float(self.valid.mean())}


def _level_coef(grid: ProjectionGrid, shape_l, factor: int) -> np.ndarray:
    off = (factor - 1) / 2.0
    rows = factor * np.arange(shape_l[0]) + off
    cols = factor * np.arange(shape_l[1]) + off
    coef = grid.pixel_coefficients(rows, cols)
    coef[:, :, 0, :] = (coef[:, :, 0, :] - off) / factor
    coef[:, :, 1:, :] /= factor
    return coef


def height_sensitivity(grid: ProjectionGrid, base: np.ndarray) -> float:
    """Median |d position / d h| at the nodes [px of the other image per metre]."""
    t = (np.nanmedian(base) - grid.h_mid) / grid.h_half
    m = grid.coef.shape[2]
    deriv = sum(a * grid.coef[:, :, a, :] * t ** (a - 1) for a in range(1, m)) / grid.h_half
    speed = np.hypot(deriv[..., 0], deriv[..., 1])  # type: ignore[index]  # sum() of arrays
    speed = speed[np.isfinite(speed)]
    if speed.size == 0 or not np.median(speed) > MIN_PX_PER_M:
        raise InputError("the epipolar curves do not move with height (same viewing "
                         "geometry, or no projection succeeded)", field="models")
    return float(np.median(speed))


def search_grid(ref_model: SensorModel, other_model: SensorModel, shape, base,
                halfrange_m: float, *, grid_tolerance_px: float = GRID_TOLERANCE_PX):
    """The projection grid over the search range: base heights +- halfrange_m, 1 m beyond."""
    lo, hi = float(np.min(base)) - halfrange_m, float(np.max(base)) + halfrange_m
    return fit_projection_grid(ref_model, other_model, shape, lo - 1.0, hi + 1.0,
                               tolerance_px=grid_tolerance_px)


def hypotheses(halfrange_m: float, px_per_m: float, step_px: float = DEFAULT_STEP_PX):
    """(height step [m], hypotheses either side of the centre, hypotheses in all) of a
    search range when the match moves ``px_per_m`` along the curve per metre of height."""
    step = step_px / float(px_per_m)
    half_n = int(math.ceil(halfrange_m / step - 1e-9))
    return step, half_n, 2 * half_n + 1


def match_epipolar(ref_image, other_image, ref_model: SensorModel, other_model: SensorModel,
                   *, base_height, halfrange_m: float = DEFAULT_HALFRANGE_M,
                   params: SGMParams = SGMParams(), ref_valid=None, other_valid=None,
                   nodata=None, step_px: float = DEFAULT_STEP_PX,
                   grid_tolerance_px: float = GRID_TOLERANCE_PX,
                   px_per_m: float | None = None,
                   truth_height=None) -> EpipolarMatch:
    """Dense matching of a reference image against another along epipolar curves.

    Parameters
    ----------
    ref_image : (H, W) reference (SAR) image, any real dtype; other_image : (Ho, Wo).
    ref_model, other_model : their sensor models (RPC or rigorous).
    base_height : search centre [m above the ellipsoid]: a scalar (area mean height) or an
        (H, W) map (e.g. SRTM in reference geometry, `projection_grid.base_height_map`).
    halfrange_m : the search covers base_height +- halfrange_m (paper: 20 m).
    params : SGM and cost parameters (`SGMParams`: cost, alpha, paths, levels, ...).
    ref_valid, other_valid : optional bool masks; nodata : optional nodata value of both.
    step_px : movement along the curve per height step [px of the other image].
    grid_tolerance_px : largest interpolation error of the projection grid [px].
    px_per_m : movement along the curve per metre of height [px/m] that sets the height
        step; None estimates it from this image (median over the projection grid). Tiles of
        one scene pass the whole scene's value so their hypotheses coincide.
    truth_height : optional (H, W) true heights [m] (synthetic areas, NaN unknown): the
        result's ``oracle`` then holds how often the true height's hypothesis has the lowest
        raw, filtered and aggregated cost (:func:`saropt.matching.hierarchy.winner_near_truth`).

    Returns
    -------
    EpipolarMatch with height, disparity and validity maps in reference geometry.
    """
    ref = np.asarray(ref_image)
    other = np.asarray(other_image)
    for name, img in (("reference", ref), ("other", other)):
        if img.ndim != 2 or img.dtype.kind not in "uif" or min(img.shape) < 2:
            raise InputError(f"{name} image must be a 2-D real array of at least 2 x 2, got "
                             f"shape {img.shape} dtype {img.dtype}", field=name)
    if not (halfrange_m > 0 and step_px > 0):
        raise InputError(f"halfrange_m and step_px must be positive, got {halfrange_m}, "
                         f"{step_px}", field="halfrange_m")
    params.validate()
    rvalid = valid_mask(ref, ref_valid, nodata, "ref")
    ovalid = valid_mask(other, other_valid, nodata, "other")
    if not rvalid.any() or not ovalid.any():
        raise InputError("reference or other image has no valid pixel (all nodata)",
                         field="reference" if not rvalid.any() else "other")
    base = np.broadcast_to(np.asarray(base_height, np.float64), ref.shape).copy()
    if not np.isfinite(base).all():
        raise InputError("base height map must be finite everywhere", field="base_height")
    grid = search_grid(ref_model, other_model, ref.shape, base, halfrange_m,
                       grid_tolerance_px=grid_tolerance_px)
    if px_per_m is None:
        px_per_m = height_sensitivity(grid, base)
    elif not (np.isfinite(px_per_m) and px_per_m > 0):
        raise InputError(f"px_per_m must be a positive number, got {px_per_m}", field="px_per_m")
    px_per_m = float(px_per_m)
    step, half_n, n_hyp = hypotheses(halfrange_m, px_per_m, step_px)
    h0 = base - half_n * step
    log.info("height step %.3f m (%.2f px/m), %d hypotheses, grid %d px, max error %.4f px",
             step, px_per_m, n_hyp, grid.spacing, grid.max_error_px)
    quant_ref = mi.quantisation(ref, rvalid, params.mi_bins)
    quant_other = mi.quantisation(other, ovalid, params.mi_bins)
    rf = np.where(rvalid, ref, 0).astype(np.float32)
    of = np.where(ovalid, other, 0).astype(np.float32)
    rv, ov, hl = rvalid, ovalid, h0.astype(np.float32)
    levels = []
    for lev in range(int(params.levels)):
        f = 2 ** lev
        if lev > 0:
            rf, rv = downsample(rf, rv)
            of, ov = downsample(of, ov)
            hl = cv2.resize(hl, (rf.shape[1], rf.shape[0]), interpolation=cv2.INTER_AREA)
        levels.append(EpipolarLevel(
            rf, rv, of, ov, _level_coef(grid, rf.shape, f), hl.astype(np.float64), step * f,
            int(math.ceil((n_hyp - 1) / f)) + 1, grid.h_mid, grid.h_half, quant_ref,
            quant_other, params.mi_bins))
    if truth_height is not None:
        levels[0].truth_index = (np.asarray(truth_height, np.float64) - h0) / step
    index = match_pyramid(levels, params)
    valid = np.isfinite(index)
    height = np.where(valid, h0 + index * step, np.nan).astype(np.float32)
    disparity = np.where(valid, (index - half_n) * step_px, np.nan).astype(np.float32)
    return EpipolarMatch(height, disparity, valid, base, float(step), n_hyp, px_per_m, grid,
                         levels[0].confidence, levels[0].oracle)


def params_from_config(cfg: dict, cost: str) -> SGMParams:
    """`SGMParams` from the workflow's validated ``matching`` config section and a cost name.

    Every key is read from ``cfg`` (the schema fills the missing ones with the shipped
    values at start-up; pass a validated section, e.g. ``validate_config(...)["matching"]``).
    census_window is (rows, cols) [px] in the config as in SGMParams. mi_bins,
    coarse_iterations and band_margin are no config keys: SGMParams' defaults. The
    structural descriptor's scales are ``structural_sigma_px``, ``structural_roewa_alpha_px``
    and ``structural_dog_sigma_px`` (its gradients and orientations: StructuralParams').
    """
    rows, cols = cfg["census_window"]
    return SGMParams(cost=cost, alpha=cfg["alpha"], p1=cfg["p1"], p2=cfg["p2"],
                     paths=cfg["paths"], levels=cfg["levels"],
                     census_window=(int(rows), int(cols)),
                     adaptive_p2=bool(cfg["p2_adaptive"]), lr_check=bool(cfg["lr_check"]),
                     lr_threshold_px=float(cfg["lr_threshold"]), subpixel=bool(cfg["subpixel"]),
                     min_region=int(cfg["min_region_px"]), seed=int(cfg["seed"]),
                     cost_filter_px=int(cfg["cost_filter_px"]),
                     structural_weight=float(cfg["structural_weight"]),
                     structural=StructuralParams(
                         spatial_sigma_px=float(cfg["structural_sigma_px"]),
                         roewa_alpha_px=float(cfg["structural_roewa_alpha_px"]),
                         dog_sigma_px=float(cfg["structural_dog_sigma_px"])))

