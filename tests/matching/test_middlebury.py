"""Middlebury 2003 Cones (../shared/data/middlebury/cones, Scharstein & Szeliski CVPR 2003):
bad-pixel rates of census, MI, their mixture and the structural cost mixed with census in
non-occluded areas, and census with 8 paths against OpenCV's StereoSGBM MODE_HH with its
documented parameter ranges.

Ground truth is in pixels with quarter-pixel steps, 0 = unknown; Occlusion_LEFT.png is 255
where the left pixel is visible in the right image. A pixel counts as bad when its error
exceeds the threshold or when the matcher returned no value (invalid = bad), over the
non-occluded pixels with known truth.
"""

from __future__ import annotations

import itertools
import warnings

import cv2
import numpy as np
import pytest

from saropt.matching import match_rectified
from tests.conftest import SMALL_SGM, shared_file

pytestmark = pytest.mark.realdata

#: upper bounds on the bad-pixel share (> 1 px, invalid = bad) on Cones: regression
#: bounds about 1.4 x the rates measured when written (census 5.9 %, MI 8.8 %, mixture
#: 5.6 %, structural_census 7.5 %); pixel-wise MI has no window and is the weakest on this
#: small 450 x 375 pair. The structural cost alone (ROEWA left, DoG right, the SAR-optical
#: defaults) is no stereo cost here: 48.9 % bad > 1 px, 36.1 % > 2 px, density 71.8 %
BAD1_MAX = {"census": 0.08, "mi": 0.13, "mi_census": 0.08, "structural_census": 0.105}
#: Cones search range: 64 disparities 0..63 for both matchers (truth reaches 55 px)
DMIN, NDISP = 0, 64
DMAX = DMIN + NDISP - 1


def _load():
    import rasterio

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        left = rasterio.open(shared_file("middlebury", "cones", "Cones_LEFT.tif")).read(1)
        right = rasterio.open(shared_file("middlebury", "cones", "Cones_RIGHT.tif")).read(1)
        gt = rasterio.open(shared_file("middlebury", "cones", "Cones_LEFT_GT.tif")).read(1)
    occ = cv2.imread(str(shared_file("middlebury", "cones", "Occlusion_LEFT.png")),
                     cv2.IMREAD_GRAYSCALE)
    return left, right, gt, (gt > 0) & (occ > 0)


def bad_rates(disp, gt, sel):
    """(share > 1 px, share > 2 px) with invalid counted as bad; and over valid only."""
    err = np.where(np.isfinite(disp), np.abs(disp - gt), np.inf)[sel]
    ok = np.isfinite(err)
    return {"bad1": float((err > 1).mean()), "bad2": float((err > 2).mean()),
            "bad1_valid": float((err[ok] > 1).mean()), "density": float(ok.mean())}


def opencv_best(left, right, gt, sel):
    """Best StereoSGBM MODE_HH over OpenCV's documented ranges: blockSize 1-11 (odd),
    P1 = 8 blockSize^2, P2 = 32 blockSize^2, uniquenessRatio 0-15, speckle window 0 or 100
    with range 2, disp12MaxDiff 1 (its left-right check), preFilterCap 63."""
    best = None
    for bs, ur, sw in itertools.product((1, 3, 5, 7, 9, 11), (0, 5, 10, 15), (0, 100)):
        sgbm = cv2.StereoSGBM_create(minDisparity=DMIN, numDisparities=NDISP, blockSize=bs,
                                     P1=8 * bs * bs, P2=32 * bs * bs, disp12MaxDiff=1,
                                     uniquenessRatio=ur, speckleWindowSize=sw,
                                     speckleRange=2, preFilterCap=63,
                                     mode=cv2.STEREO_SGBM_MODE_HH)
        d = sgbm.compute(left, right).astype(np.float32) / 16.0
        d[d < DMIN] = np.nan
        rates = bad_rates(d, gt, sel)
        if best is None or rates["bad1"] < best["bad1"]:
            best = dict(rates, blockSize=bs, uniquenessRatio=ur, speckleWindowSize=sw)
    return best


@pytest.fixture(scope="module")
def cones():
    return _load()


@pytest.mark.parametrize("cost", ["census", "mi", "mi_census", "structural_census"])
def test_cones_bad_pixel_rates(cones, cost):
    left, right, gt, sel = cones
    levels = 4 if cost in ("mi", "mi_census") else 1   # the hierarchy serves MI's table
    disp = match_rectified(left, right, DMIN, DMAX,
                           **{**SMALL_SGM, "cost": cost, "levels": levels})
    rates = bad_rates(disp, gt, sel)
    print(f"Cones {cost}: {rates}")
    assert rates["bad1"] < BAD1_MAX[cost]
    assert rates["bad2"] <= rates["bad1"]


def test_census_at_least_as_good_as_opencv_hh(cones):
    left, right, gt, sel = cones
    ours = bad_rates(match_rectified(left, right, DMIN, DMAX, cost="census", **SMALL_SGM),
                     gt, sel)
    cv = opencv_best(left, right, gt, sel)
    print(f"Cones census 8 paths: {ours}; OpenCV MODE_HH best: {cv}")
    assert ours["bad1"] <= cv["bad1"]
    assert ours["bad2"] <= cv["bad2"]
    # also on the pixels each method kept, so that holes do not decide the comparison
    assert ours["bad1_valid"] <= cv["bad1_valid"]
