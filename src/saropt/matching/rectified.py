"""Semi-global matching of a rectified pair: `match_rectified`.

Hypothesis k of left pixel (r, x) is disparity d = min_disp + k; it matches right pixel
(r, x - d), the convention of OpenCV's StereoSGBM. The left-right check compares with the
right view's disparity taken from the same summed cost (Hirschmueller 2008, 3.4).
"""

from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import cv2
import numpy as np

from saropt.errors import InputError
from saropt.matching import mi
from saropt.matching.census import census_transform, check_census_window, hamming_lut
from saropt.matching.costs import COST_SCALE, rectified_cost_volume
from saropt.matching.structural import (
    StructuralParams,
    add_structural_cost,
    structural_descriptor,
)
from saropt.matching.hierarchy import LevelProblem, SGMParams, match_pyramid
from saropt.matching.postprocess import lr_consistent, rectified_finish, right_wta
from saropt.matching.sgm import guide_image

MatchParams = SGMParams


def valid_mask(image: np.ndarray, mask: np.ndarray | None, nodata, name: str) -> np.ndarray:
    """Validity of an input image: finite, not equal to nodata, and inside the user mask."""
    valid = np.isfinite(image) if image.dtype.kind == "f" else np.ones(image.shape, bool)
    if nodata is not None:
        valid &= image != nodata
    if mask is not None:
        mask = np.asarray(mask, bool)
        if mask.shape != image.shape:
            raise InputError(f"mask shape {mask.shape} != image shape {image.shape}",
                             field=f"{name}_valid")
        valid &= mask
    return valid


def _zero_invalid(image: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """float32 copy of an image with 0 where it is not valid."""
    out = image.astype(np.float32)
    if not valid.all():
        out[~valid] = 0.0
    return out


def downsample(image: np.ndarray, valid: np.ndarray):
    """2 x 2 mean over valid pixels; a coarse pixel is valid where half its area is."""
    h, w = (image.shape[0] + 1) // 2, (image.shape[1] + 1) // 2
    v = valid.astype(np.float32)
    num = cv2.resize(np.where(valid, image, 0).astype(np.float32), (w, h),
                     interpolation=cv2.INTER_AREA)
    den = cv2.resize(v, (w, h), interpolation=cv2.INTER_AREA)
    out = np.where(den > 0, num / np.maximum(den, 1e-6), 0).astype(np.float32)
    return out, den >= 0.5


class RectifiedLevel(LevelProblem):
    """One pyramid level of a rectified pair (images already at the level's resolution)."""

    def __init__(self, left, right, lvalid, rvalid, min_disp, max_disp, factor, quant, nbins,
                 quant_right=None, left_q=None, right_q=None):
        self.left, self.right = left, right
        self.ref_valid, self.rvalid = lvalid, rvalid
        self.shape = left.shape
        self.min_disp = int(min_disp)
        self.n_hyp = int(max_disp) - int(min_disp) + 1
        self.value0 = float(min_disp * factor)
        self.value_step = float(factor)
        self.nbins = nbins
        self.quant = quant
        self.quant_right = quant if quant_right is None else quant_right
        # images whose grey levels give the MI bins (the original 8-bit ones at level 0)
        self._left_q = left if left_q is None else left_q
        self._right_q = right if right_q is None else right_q
        self._census = {}
        self._descriptors = {}

    @cached_property
    def guide(self):
        return guide_image(self.left, self.ref_valid)

    @cached_property
    def bl(self):
        return mi.quantise(self._left_q, *self.quant, nbins=self.nbins)

    @cached_property
    def br(self):
        return mi.quantise(self._right_q, *self.quant_right, nbins=self.nbins)

    def census(self, window):
        if window not in self._census:
            self._census[window] = (census_transform(self.left, window),
                                    census_transform(self.right, window))
        return self._census[window]

    def descriptors(self, structural: StructuralParams):
        """Both images' structural descriptors at this level (rectified: the same axes)."""
        if structural not in self._descriptors:
            self._descriptors[structural] = (
                structural_descriptor(self.left, self.ref_valid,
                                      gradient=structural.ref_gradient, params=structural),
                structural_descriptor(self.right, self.rvalid,
                                      gradient=structural.other_gradient, params=structural))
        return self._descriptors[structural]

    def cost_volume(self, w_mi, w_census, table, census_window, out=None, *, w_struct=0.0,
                    structural=None):
        rows, cols = check_census_window(census_window)
        h, w = self.shape
        if out is None:
            out = np.empty((h, w, self.n_hyp), np.uint16)
        lut = hamming_lut(rows * cols - 1, COST_SCALE)
        if w_census > 0:
            cl, cr = self.census((rows, cols))
        else:
            cl = cr = np.zeros((h, w), np.uint64)
        if table is None:
            table = np.zeros((1, 1), np.uint16)
        bl, br = (self.bl, self.br) if w_mi > 0 else (np.zeros((h, w), np.uint16),) * 2
        rectified_cost_volume(cl, cr, bl, br, self.ref_valid, self.rvalid,
                              self.min_disp, self.n_hyp, lut, table, float(w_mi),
                              float(w_census), out)
        if w_struct > 0:
            sp = StructuralParams() if structural is None else structural
            dl, dr = self.descriptors(sp)
            for k in range(self.n_hyp):
                d = self.min_disp + k  # left column x matches right column x - d
                if abs(d) >= w:
                    continue  # no column of the right image: the kernel's COST_SCALE stays
                shifted = np.zeros_like(dr)
                ok = np.zeros((h, w), np.bool_)
                if d >= 0:
                    shifted[:, d:] = dr[:, :w - d]
                    ok[:, d:] = self.rvalid[:, :w - d]
                else:
                    shifted[:, :w + d] = dr[:, -d:]
                    ok[:, :w + d] = self.rvalid[:, -d:]
                add_structural_cost(out, k, dl, shifted, ok, self.ref_valid, float(w_struct),
                                    float(COST_SCALE))
        return out

    def mi_pairs(self, index):
        h, w = self.shape
        rr, cc = np.nonzero(np.isfinite(index) & self.ref_valid)
        x = np.rint(cc - (self.min_disp + index[rr, cc])).astype(np.int64)
        ok = (x >= 0) & (x < w)
        rr, cc, x = rr[ok], cc[ok], x[ok]
        ok = self.rvalid[rr, x]
        return self.bl[rr[ok], cc[ok]], self.br[rr[ok], x[ok]]

    def finish(self, total, cost, params):
        return rectified_finish(total, cost, self.ref_valid, self.min_disp,
                                bool(params.subpixel), bool(params.lr_check),
                                float(params.lr_threshold_px), COST_SCALE)

    def consistency(self, total, index, threshold_px):
        disp_right = right_wta(total, self.min_disp)
        return lr_consistent((self.min_disp + index).astype(np.float32), disp_right,
                             float(threshold_px))


def _check_inputs(left, right, min_disp, max_disp):
    left = np.asarray(left)
    right = np.asarray(right)
    for name, img in (("left", left), ("right", right)):
        if img.ndim != 2 or img.dtype.kind not in "uif":
            raise InputError(f"{name} image must be a 2-D 8-bit, 16-bit or float array, got "
                             f"shape {img.shape} dtype {img.dtype}", field=name)
    if left.shape != right.shape:
        raise InputError(f"left and right images must have the same shape for rectified "
                         f"matching, got {left.shape} and {right.shape}", field="right")
    if int(min_disp) != min_disp or int(max_disp) != max_disp:
        raise InputError(f"disparity bounds must be integers, got [{min_disp}, {max_disp}]",
                         field="max_disp")
    if max_disp < min_disp:
        raise InputError(f"disparity range [{min_disp}, {max_disp}] is empty or inverted; "
                         f"expected min_disp <= max_disp", field="max_disp")
    if max_disp - min_disp + 1 > left.shape[1]:
        raise InputError(f"{max_disp - min_disp + 1} disparities exceed the image width "
                         f"{left.shape[1]}", field="max_disp")
    return left, right


def match_rectified(left, right, min_disp: int, max_disp: int, *, cost: str = SGMParams.cost,
                    paths: int = SGMParams.paths, levels: int = SGMParams.levels,
                    alpha: float = SGMParams.alpha, lr_check: bool = SGMParams.lr_check,
                    subpixel: bool = SGMParams.subpixel,
                    left_valid=None, right_valid=None, nodata=None, workspace=None,
                    **params) -> np.ndarray:
    """Semi-global matching of a rectified pair.

    Parameters
    ----------
    left, right : (H, W) images of the same shape, uint8, uint16 or float (NaN = nodata).
    min_disp, max_disp : inclusive integer disparity range [px]; left column x matches
        right column x - d.
    cost : "census", "mi" (hierarchical MI) or "mi_census" (alpha*MI + (1-alpha)*Census,
        paper Eq. 43).
    paths : 8 or 16 aggregation paths; levels : pyramid levels (1..4).
    lr_check, subpixel : left-right check and quadratic refinement.
    left_valid, right_valid : optional (H, W) bool masks, True where the pixel has data.
    nodata : optional pixel value meaning no data.
    workspace : optional `saropt.matching.sgm.Workspace` keeping the volumes between
        calls on same-sized pairs (saves their page faults).
    **params : any other `SGMParams` field (p1, p2, census_window, adaptive_p2,
        lr_threshold_px, min_region, mi_bins, coarse_iterations, band_margin, seed).
        Every default is SGMParams' (the shipped run's matching config).

    Returns
    -------
    (H, W) float32 disparity [px], NaN where invalid.
    """
    left, right = _check_inputs(left, right, min_disp, max_disp)
    fields = {f.name for f in dataclasses.fields(SGMParams)}
    unknown = set(params) - fields
    if unknown:
        raise InputError(f"unknown matching parameter(s) {sorted(unknown)}; expected some of "
                         f"{sorted(fields)}", field=sorted(unknown)[0])
    # an optical pair's per-pixel cost needs no cost-volume filter (the SAR-optical default)
    sp = SGMParams(cost=cost, alpha=alpha, paths=paths, levels=levels, lr_check=lr_check,
                   subpixel=subpixel, **{"cost_filter_px": 0, **params})
    sp.validate()
    lvalid = valid_mask(left, left_valid, nodata, "left")
    rvalid = valid_mask(right, right_valid, nodata, "right")
    if not lvalid.any() or not rvalid.any():
        raise InputError("left or right image has no valid pixel (all nodata)",
                         field="left" if not lvalid.any() else "right")
    # each image its own intensity scale: MI relates any two radiometries
    use_mi = sp.weights[0] > 0
    quant = mi.quantisation(left, lvalid, sp.mi_bins) if use_mi else (0.0, 1.0)
    quant_r = mi.quantisation(right, rvalid, sp.mi_bins) if use_mi else (0.0, 1.0)
    lf = _zero_invalid(left, lvalid)
    rf = _zero_invalid(right, rvalid)
    if left.dtype == np.uint8:
        lf_q, rf_q = left, right
    else:
        lf_q, rf_q = lf, rf
    pyramid = []
    for lev in range(int(sp.levels)):
        f = 2 ** lev
        if lev > 0:
            lf, lvalid = downsample(lf, lvalid)
            rf, rvalid = downsample(rf, rvalid)
            lf_q, rf_q = lf, rf
        dmin = math.floor(min_disp / f)
        dmax = math.ceil(max_disp / f)
        level = RectifiedLevel(lf, rf, lvalid, rvalid, dmin, dmax, f, quant, sp.mi_bins, quant_r,
                               left_q=lf_q, right_q=rf_q)
        pyramid.append(level)
    index = match_pyramid(pyramid, sp, workspace).astype(np.float32, copy=False)
    index += np.float32(pyramid[0].min_disp)     # in place: index is a fresh array
    return index
