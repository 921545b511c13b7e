"""Window matchability of SAR-optical pairs (saropt.matchability): the numba kernel against
its numpy reference, known answers on synthetic pairs, and bands on the real pairs."""

import json

import cv2
import numpy as np
import pytest

from saropt.errors import InputError
from saropt.io.raster import read_raster
from saropt.matchability_reference import (
    census_reference,
    structural_costs_reference,
    window_costs_reference,
)
from saropt.matchability import (
    MatchabilityParams,
    best_offsets,
    cost_volumes,
    stretch_to_uint8,
    structural_descriptors,
    structural_volume,
    summary,
    window_corners,
    window_matchability,
)
from saropt.matching.census import census_transform
from tests.conftest import shared_file

SEED = 36
#: kernel MI (k log2 k table) against the reference (p log2(p / p_a p_b)) [bits]: summation
#: order only, about 1e-14 measured
MI_ATOL_BITS = 1e-10
#: structural kernel against its reference (both float64 sums of the float32 descriptors'
#: products): summation order only, measured 2e-15 [-] (costs in [0, 1])
STRUCTURAL_ATOL = 1e-12
#: chance share of hits: 3 x 3 hit offsets among 17 x 17 searched [-]
CHANCE = 9 / 289
#: largest share of hits of independent images [-]: 121 windows, binomial mean 3.8 hits
#: (0.031), sd 1.9; 0.1 is 12 hits, more than 4 sd above
NOISE_SHARE_MAX = 0.1
#: s1s2 crops measured (384 x 384 px, centred, 196 windows): census 0.005-0.485, MI
#: 0.031-0.556, means 0.168 / 0.252; bands around them (hard pairs, far below the 1.0 of
#: identical images, mostly above the 0.031 chance)
S1S2_CROP_PX = 384
S1S2_CENSUS_MAX, S1S2_MI_MAX = 0.55, 0.65
S1S2_MEAN_CENSUS, S1S2_MEAN_MI = (0.08, 0.30), (0.15, 0.40)
#: spacenet6 Rotterdam, SAR band 1, 24 windows, measured census 0.0 (X-band speckle:
#: chance), MI 0.54
SPACENET_CENSUS_MAX, SPACENET_MI_MIN = 0.25, 0.35


def _texture(shape, seed, sigma_px=1.5):
    """Smooth random texture in [0, 1], float64."""
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), sigma_px)
    return ((t - t.min()) / np.ptp(t)).astype(np.float64)


def test_kernel_equals_numpy_reference_on_random_images():
    rng = np.random.default_rng(SEED)
    sar = _texture((112, 118), SEED)
    opt = np.exp(2.0 * np.roll(sar, (1, -2), axis=(0, 1))) + 0.3 * rng.random(sar.shape)
    mask = np.ones(sar.shape, bool)
    mask[20:50, 30:70] = False  # a hole: windows with partial masks
    sar[5, 5] = np.nan  # non-finite pixels leave the mask
    mask &= np.isfinite(sar)
    sar8, opt8 = stretch_to_uint8(sar, mask), stretch_to_uint8(opt, mask)
    assert np.array_equal(census_reference(sar8), census_transform(sar8, (7, 7)))
    corners = window_corners(mask)
    assert len(corners) >= 6 and np.all(corners % 24 == 8)
    census, mi = cost_volumes(sar8, opt8, mask, corners)
    assert census.shape == mi.shape == (len(corners), 17, 17)
    for k, corner in enumerate(corners):
        ref_census, ref_mi = window_costs_reference(sar8, opt8, mask, corner)
        np.testing.assert_array_equal(census[k], ref_census)  # integer sums / count: exact
        np.testing.assert_allclose(mi[k], ref_mi, rtol=0, atol=MI_ATOL_BITS)
        assert 0.0 <= ref_census.min() and ref_census.max() <= 48.0
    ref = np.stack([window_costs_reference(sar8, opt8, mask, c)[1] for c in corners])
    assert np.array_equal(best_offsets(mi, 8, maximum=True), best_offsets(ref, 8, maximum=True))


def test_structural_kernel_equals_numpy_reference():
    rng = np.random.default_rng(SEED)
    sar = _texture((112, 118), SEED)
    opt = np.exp(2.0 * np.roll(sar, (1, -2), axis=(0, 1))) + 0.3 * rng.random(sar.shape)
    mask = np.ones(sar.shape, bool)
    mask[20:50, 30:70] = False
    sar8, opt8 = stretch_to_uint8(sar, mask), stretch_to_uint8(opt, mask)
    dsar, dopt = structural_descriptors(sar8, opt8)
    assert dsar.shape == (112, 118, 9) and dopt.dtype == np.float32
    corners = window_corners(mask)
    vol = structural_volume(dsar, dopt, mask, corners)
    assert vol.shape == (len(corners), 17, 17)
    ref = np.stack([structural_costs_reference(dsar, dopt, mask, c) for c in corners])
    np.testing.assert_allclose(vol, ref, rtol=0, atol=STRUCTURAL_ATOL)
    assert 0.0 <= vol.min() and vol.max() <= 1.0
    assert np.array_equal(best_offsets(vol, 8, maximum=False), best_offsets(ref, 8, maximum=False))
    # the true shift (1, -2) is every window's best
    assert np.all(best_offsets(vol, 8, maximum=False) == [1, -2])


def test_best_offsets_hand_made_volume():
    vol = np.full((2, 3, 3), 5.0)
    vol[0, 2, 0] = 1.0  # dr = +1, dc = -1
    vol[1, :, :] = 2.0  # flat: first in scan order, (-1, -1)
    assert best_offsets(vol, 1, maximum=False).tolist() == [[1, -1], [-1, -1]]


def test_identical_images_are_fully_matchable():
    img = _texture((160, 160), SEED + 1)
    res = window_matchability(img, img, structural=True)
    assert res.windows == 25  # corners 8, 32, ..., 104 on both axes
    assert res.census == 1.0 and res.mi == 1.0 and res.structural == 1.0
    assert np.all(res.census_offset == 0) and np.all(res.mi_offset == 0)
    # ROEWA on one side, DoG on the other: the same edges, the best at (0, 0) exactly
    assert np.all(res.structural_offset == 0)
    assert summary(res)["structural_matchability"] == 1.0
    plain = window_matchability(img, img)  # the structural cost only on request
    assert plain.structural is None and summary(plain)["structural_matchability"] is None
    assert "structural" not in summary(plain)["protocol"]


def test_independent_noise_is_near_chance():
    res = window_matchability(_texture((320, 320), SEED + 2), _texture((320, 320), SEED + 3),
                              structural=True)
    assert res.windows == 121
    assert res.census <= NOISE_SHARE_MAX and res.mi <= NOISE_SHARE_MAX
    assert res.structural <= NOISE_SHARE_MAX
    out = summary(res)
    json.dumps(out)  # JSON-ready
    assert out["protocol"]["chance_level"] == pytest.approx(CHANCE)


def test_known_shift_is_recognised():
    rng = np.random.default_rng(SEED)
    sar = _texture((200, 200), SEED + 4)
    # optical (r + 3, c - 2) shows SAR (r, c); another radiometry and a little noise
    opt = np.exp(2.0 * np.roll(sar, (3, -2), axis=(0, 1))) + 0.05 * rng.random(sar.shape)
    res = window_matchability(sar, opt, true_offset=(3, -2), structural=True)
    assert res.true_offset == (3, -2)
    assert res.census >= 0.9 and res.mi >= 0.9 and res.structural >= 0.9
    at_zero = window_matchability(sar, opt)
    assert at_zero.census == 0.0 and at_zero.mi <= 1.0 - res.mi


def test_mask_selects_windows_and_errors_name_the_problem():
    img = _texture((120, 120), SEED + 5)
    mask = np.ones(img.shape, bool)
    mask[:60] = False  # rows 8-55 out, rows 32-79: 20 of 48 in, rows 56-103: all in
    corners = window_corners(mask)
    assert sorted(set(corners[:, 0].tolist())) == [56]
    with pytest.raises(InputError, match="shape"):
        window_matchability(img, img[:, :-1])
    with pytest.raises(InputError, match="no 48 px window"):
        window_matchability(img[:60, :60], img[:60, :60])
    with pytest.raises(InputError, match="flat image"):
        window_matchability(np.ones_like(img), img)
    with pytest.raises(InputError, match="min_mask_fraction in"):
        MatchabilityParams(min_mask_fraction=0.0)


@pytest.mark.realdata
def test_s1s2_volkov_pairs_are_hard():
    census, mi = [], []
    for name in ("048", "088", "176", "177", "271", "282"):
        sar, _ = read_raster(shared_file("sar_optical", "s1s2_volkov", "sar", f"{name}.png"))
        rgb, _ = read_raster(shared_file("sar_optical", "s1s2_volkov", "opt", f"{name}.png"),
                             band=None)
        c0 = (sar.shape[0] - S1S2_CROP_PX) // 2
        crop = slice(c0, c0 + S1S2_CROP_PX)
        res = window_matchability(sar[crop, crop].astype(float),
                                  rgb[:3, crop, crop].astype(float).mean(axis=0))
        assert res.windows == 196
        assert res.census <= S1S2_CENSUS_MAX and res.mi <= S1S2_MI_MAX, name
        census.append(res.census)
        mi.append(res.mi)
    assert S1S2_MEAN_CENSUS[0] <= np.mean(census) <= S1S2_MEAN_CENSUS[1]
    assert S1S2_MEAN_MI[0] <= np.mean(mi) <= S1S2_MEAN_MI[1]


@pytest.mark.realdata
def test_spacenet6_rotterdam_mi_beats_census():
    sar, _ = read_raster(shared_file("sar_optical", "spacenet6_rotterdam", "sar_masked.tif"),
                         band=None)
    rgb, _ = read_raster(shared_file("sar_optical", "spacenet6_rotterdam", "rgb_unmasked.tif"),
                         band=None)
    mask = np.all(np.isfinite(sar), axis=0)
    res = window_matchability(sar[0].astype(float), rgb.astype(float).mean(axis=0), mask)
    assert res.windows == 24  # rows above about 76 masked: 4 of 6 grid rows left
    assert res.census <= SPACENET_CENSUS_MAX
    assert res.mi >= SPACENET_MI_MIN
