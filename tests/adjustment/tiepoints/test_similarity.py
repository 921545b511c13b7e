"""Census similarity and the plane masks of automatic tie points (saropt.adjustment.tiepoints.similarity,
saropt.adjustment.tiepoints.match)."""

import cv2
import numpy as np
import pytest

from saropt.adjustment.estimate import estimate_bias, predict_in_optical
from saropt.adjustment.tiepoints.similarity import census_codes, census_map
from saropt.adjustment.tiepoints.match import find_tie_points, height_hypotheses, template_ground_points
from tests.adjustment.conftest import (
    AUTO_TARGET_PX,
    H0,
    TRUE_SHIFT,
    make_census_pair,
)


@pytest.fixture(scope="module")
def census_pair():
    return make_census_pair()


def _noise(seed, shape=(80, 80)):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), 1.5)


def test_census_map_peaks_at_the_shift_and_ignores_monotonic_radiometry():
    img = _noise(1)
    templ = census_codes(np.exp(3.0 * img))[30:51, 25:46]  # another radiometry, same order
    score = census_map(census_codes(img), templ)
    assert score.shape == (80 - 21 + 1, 80 - 21 + 1)
    assert np.unravel_index(np.argmax(score), score.shape) == (30, 25)
    assert score[30, 25] == pytest.approx(1.0)
    other = census_codes(_noise(2))[30:51, 25:46]
    assert abs(census_map(census_codes(img), other)).max() < 0.5  # unrelated: near 0
    # a reversed contrast flips every bit: census needs the same sense of contrast
    assert census_map(census_codes(1.0 - img), templ)[30, 25] == pytest.approx(-1.0)


def test_census_weights_ignore_masked_pixels():
    img = census_codes(_noise(3))
    templ = img[20:41, 20:41].copy()
    rng = np.random.default_rng(0)
    templ[:, :8] = rng.integers(0, 2**62, size=(21, 8), dtype=np.uint64)  # corrupted part
    weight = np.ones((21, 21))
    weight[:, :8] = 0.0
    masked = census_map(img, templ, weight=weight)
    assert masked[20, 20] == pytest.approx(1.0)
    assert census_map(img, templ)[20, 20] < 0.8
    # all-one weights give the plain score
    np.testing.assert_allclose(census_map(img, templ, weight=np.ones((21, 21))),
                               census_map(img, templ), atol=1e-6)


def test_auto_census_recovers_bias(census_pair):
    sar, opt, sar_img, opt_img = census_pair
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    tp = find_tie_points(sar_img, opt_img, sar, opt, n_candidates=60, h_range=(H0 - 10, H0 + 30),
                         surface=flat, template_px=15, search_px=8, similarity="census",
                         min_score=0.2, plane_tol_m=None)
    assert len(tp) >= 10, f"only {len(tp)} of {tp.n_candidates} matched"
    pr, pc, _, _ = predict_in_optical(sar, opt, tp.sar_row, tp.sar_col, tp.height_m)
    res = estimate_bias(pr, pc, tp.opt_row, tp.opt_col, threshold_px=1.0, robust_start=True)
    assert abs(res.shift_row_px - TRUE_SHIFT[0]) < AUTO_TARGET_PX
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < AUTO_TARGET_PX
    assert res.n_used >= 10


def test_plane_masks_refine_the_height_and_skip_off_plane_hypotheses(census_pair):
    sar, opt, sar_img, opt_img = census_pair
    kw = {"n_candidates": 30, "h_range": (H0 - 10, H0 + 30), "template_px": 15,
          "search_px": 8, "similarity": "census", "min_score": 0.2}
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    plain = find_tie_points(sar_img, opt_img, sar, opt, surface=flat, plane_tol_m=None, **kw)
    # hypotheses from the flat surface, a plane 0.4 m higher: every pixel is on the plane
    # within 2 m, and the plane's height replaces the hypothesis
    higher = lambda lon, lat: np.full(np.shape(lon), H0 + 0.4)
    masked = find_tie_points(sar_img, opt_img, sar, opt, surface=flat, plane_surface=higher,
                             plane_tol_m=2.0, **kw)
    assert len(masked) > 0
    np.testing.assert_allclose(masked.height_m, H0 + 0.4)
    assert len(plain) > 0 and np.all(plain.height_m == H0)
    # a plane 5 m away: no template pixel on it, every hypothesis skipped
    far = lambda lon, lat: np.full(np.shape(lon), H0 + 5.0)
    assert len(find_tie_points(sar_img, opt_img, sar, opt, surface=flat, plane_surface=far,
                               plane_tol_m=2.0, **kw)) == 0


def test_template_ground_points_are_the_template_at_each_hypothesis(census_pair):
    sar = census_pair[0]
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    hyps = height_hypotheses(sar, [100.0, 120.0], [90.0, 130.0], flat, (H0 - 10, H0 + 30))
    assert [len(h) for h in hyps] == [1, 1]
    lon, lat = template_ground_points(sar, [100.0, 120.0], [90.0, 130.0], hyps, 3)
    assert lon.shape == (2 * 7, 7)
    l0, b0 = sar.localize(np.array([97.0]), np.array([87.0]), np.array([hyps[0][0]]))
    assert lon[0, 0] == pytest.approx(l0[0]) and lat[0, 0] == pytest.approx(b0[0])


def test_structural_map_peaks_at_the_shift_under_contrast_reversal():
    """The structural similarity (the matcher's CFOG descriptor, mean correlation) finds a
    template cut from a speckled SAR-like image in its contrast-reversed, noisy optical-like
    counterpart at the true offset; census, comparing orders, does not."""
    from saropt.adjustment.tiepoints.similarity import optical_features, sar_features, structural_map

    rng = np.random.default_rng(3)
    scene = np.zeros((120, 120), np.float32)
    for _ in range(25):  # blocks of different brightness: edges both images share
        r, c = rng.integers(0, 100, 2)
        scene[r:r + rng.integers(8, 25), c:c + rng.integers(8, 25)] = rng.uniform(0.2, 1.0)
    sar = (0.05 + scene) * rng.exponential(1.0, scene.shape).astype(np.float32)  # speckle
    sar = cv2.blur(sar, (3, 3))
    w, shift = 20, (4, -3)
    opt = np.roll((1.0 - scene) + 0.05 * rng.standard_normal(scene.shape).astype(np.float32),
                  shift, axis=(0, 1))  # reversed contrast, the scene moved by ``shift``
    fs, fo = sar_features(sar, "structural"), optical_features(opt, "structural")
    r0, c0 = 50, 50
    templ = fs[r0 - w:r0 + w + 1, c0 - w:c0 + w + 1]
    s = 10
    win = fo[r0 + shift[0] - w - s:r0 + shift[0] + w + s + 1,
             c0 + shift[1] - w - s:c0 + shift[1] + w + s + 1]
    score = structural_map(win, templ)
    peak = np.unravel_index(np.argmax(score), score.shape)
    assert (peak[0] - s, peak[1] - s) == (0, 0)
    assert score.max() > 0.3
    # census on the same pair (log amplitude vs optical): orders reversed, no peak at the truth
    cs = census_map(census_codes(opt)[r0 + shift[0] - w - s:r0 + shift[0] + w + s + 1,
                                      c0 + shift[1] - w - s:c0 + shift[1] + w + s + 1],
                    census_codes(np.log(sar))[r0 - w:r0 + w + 1, c0 - w:c0 + w + 1])
    cpeak = np.unravel_index(np.argmax(cs), cs.shape)
    assert (cpeak[0] - s, cpeak[1] - s) != (0, 0)
