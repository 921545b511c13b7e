"""match_rectified on synthetic pairs with known disparity, input types, masks, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from saropt.errors import InputError
from saropt.matching import match_rectified
from tests.conftest import SMALL_SGM

#: share of valid pixels that may miss the true disparity by more than 1 px (borders,
#: the occlusion strip at the disparity step)
BAD_SHARE = 0.03
#: pixel-wise MI (no window) on a 2400-pixel pair is noisier than a 5 x 5 census
BAD_SHARE_MI = 0.05
#: subpixel accuracy on a constant fractional shift [px]
SUBPIXEL_TOL_PX = 0.2
#: MI bins for these 2400-pixel images (256 bins would leave the histogram too sparse)
MI_BINS_SMALL = 32


def _match(left, right, min_disp, max_disp, **kw):
    """match_rectified with the small-image SGM parameters these tests were written for."""
    return match_rectified(left, right, min_disp, max_disp, **{**SMALL_SGM, **kw})


def _texture(shape, seed=0, sigma=1.2):
    rng = np.random.default_rng(seed)
    t = gaussian_filter(rng.random(shape), sigma)
    return (t - t.min()) / (t.max() - t.min())


def _pair(disp_left, seed=0):
    """Left and right images with left(r, x) = right(r, x - d(r, x)) for an integer d.

    Pixels with a larger disparity are in front: where two left pixels land on the same
    right pixel the right image shows the nearer one, so the other is occluded, as in a
    real pair."""
    h, w = disp_left.shape
    left = _texture((h, w), seed)
    right = _texture((h, w), seed + 100)      # seen only where no left pixel lands
    depth = np.full((h, w), -np.inf)
    for r in range(h):
        for x in range(w):
            xr = x - disp_left[r, x]
            if 0 <= xr < w and disp_left[r, x] > depth[r, xr]:
                right[r, xr] = left[r, x]
                depth[r, xr] = disp_left[r, x]
    return left, right


@pytest.fixture(scope="module")
def step_pair():
    d = np.full((40, 60), 3, np.int64)
    d[12:30, 20:42] = 9
    left, right = _pair(d)
    return d, left, right


@pytest.mark.parametrize("cost", ["census", "mi", "mi_census"])
def test_recovers_known_disparity(step_pair, cost):
    truth, left, right = step_pair
    img_l = np.rint(left * 255).astype(np.uint8)
    img_r = np.rint(right * 255).astype(np.uint8)
    disp = _match(img_l, img_r, 0, 15, cost=cost, levels=2 if cost != "census" else 1,
                           mi_bins=MI_BINS_SMALL)
    valid = np.isfinite(disp)
    assert disp.dtype == np.float32 and disp.shape == truth.shape
    assert valid.mean() > 0.8
    bad = np.abs(disp[valid] - truth[valid]) > 1
    assert bad.mean() < (BAD_SHARE_MI if cost == "mi" else BAD_SHARE)


@pytest.mark.parametrize("dtype,scale", [(np.uint16, 60000), (np.float32, 3.7),
                                         (np.float64, 1e-3)])
def test_16_bit_and_float_input(step_pair, dtype, scale):
    truth, left, right = step_pair
    disp = _match((left * scale).astype(dtype), (right * scale).astype(dtype), 0, 15,
                           cost="mi_census", levels=2, paths=16, mi_bins=MI_BINS_SMALL)
    valid = np.isfinite(disp)
    assert valid.mean() > 0.8
    assert (np.abs(disp[valid] - truth[valid]) > 1).mean() < BAD_SHARE


def test_negative_disparity_range():
    d = np.full((30, 50), -4, np.int64)
    left, right = _pair(d, seed=2)
    disp = _match(left, right, -8, 2)
    valid = np.isfinite(disp)
    assert valid.mean() > 0.8
    assert np.median(np.abs(disp[valid] + 4)) < SUBPIXEL_TOL_PX


def test_subpixel_fractional_shift():
    h, w, shift = 30, 60, 4.5
    base = _texture((h, w + 40), seed=3, sigma=2.0)
    xs = np.arange(w)
    right = base[:, 20:20 + w]
    left = np.stack([np.interp(20 + xs - shift, np.arange(w + 40), row) for row in base])
    disp = _match(left, right, 0, 10, subpixel=True)
    valid = np.isfinite(disp)
    assert abs(np.median(disp[valid]) - shift) < SUBPIXEL_TOL_PX
    no_sub = _match(left, right, 0, 10, subpixel=False)
    assert np.all(np.mod(no_sub[np.isfinite(no_sub)], 1) == 0)


def test_nodata_masks_and_nan(step_pair):
    truth, left, right = step_pair
    left = left.copy()
    left[:, :8] = np.nan
    mask = np.ones(right.shape, bool)
    mask[30:, :] = False
    disp = _match(left, right, 0, 15, right_valid=mask)
    assert np.isnan(disp[:, :8]).all()
    # right rows 30.. are nodata: those left rows have no match
    assert np.isnan(disp[30:]).all()
    valid = np.isfinite(disp)
    assert (np.abs(disp[valid] - truth[valid]) > 1).mean() < BAD_SHARE


def test_lr_check_removes_occlusions(step_pair):
    """The 6 background columns left of the raised square (disparity 9 over 3) are hidden
    in the right image; the left-right check rejects most of them."""
    truth, left, right = step_pair
    with_lr = _match(left, right, 0, 15, lr_check=True)
    without = _match(left, right, 0, 15, lr_check=False)
    strip = (slice(13, 29), slice(14, 20))
    assert np.isnan(with_lr[strip]).mean() > 0.7
    assert np.isfinite(without[strip]).mean() > 0.9
    assert np.isfinite(without).sum() > np.isfinite(with_lr).sum()


def test_nodata_value():
    img = np.arange(400, dtype=np.uint16).reshape(20, 20) % 37
    img[0, :] = 65535
    disp = _match(img, img, 0, 3, nodata=65535)
    assert np.isnan(disp[0]).all()


@pytest.mark.parametrize("kwargs,match", [
    (dict(right=np.zeros((10, 12))), "same shape"),
    (dict(min_disp=5, max_disp=2), "empty or inverted"),
    (dict(alpha=1.2, cost="mi_census"), "alpha"),
    (dict(cost="ssd"), "cost must be one of"),
    (dict(paths=6), "paths"),
    (dict(levels=5), "levels"),
    (dict(min_disp=0, max_disp=40), "exceed the image width"),
    (dict(min_disp=0.5, max_disp=3), "integers"),
    (dict(census_window=(4, 4)), "census window"),
    (dict(p_one=3), "unknown matching parameter"),
])
def test_bad_input(kwargs, match):
    left = np.random.default_rng(0).random((10, 20))
    args = dict(left=left, right=left.copy(), min_disp=0, max_disp=4)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        _match(args.pop("left"), args.pop("right"), args.pop("min_disp"),
                        args.pop("max_disp"), **args)


def test_all_nodata_tile():
    left = np.full((10, 20), np.nan)
    with pytest.raises(InputError, match="no valid pixel"):
        _match(left, np.ones((10, 20)), 0, 4)
