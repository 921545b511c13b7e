"""Matching along epipolar curves (saropt.matching.epipolar_volume) with two synthetic
sensor models whose epipolar curves are known: the reference image is the other image
sampled at a known height map, so the matcher must give those heights back."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.matching.epipolar_volume import (match_epipolar, params_from_config,
                                             warp_slice, _level_coef)
from saropt.matching.hierarchy import SGMParams
from tests.conftest import SMALL_SGM, config_section
from tests.matching.conftest import DEG_PER_M, TiltedCamera, texture
from saropt.matching.projection_grid import (GRID_TOLERANCE_PX, base_height_map,
                                             exact_positions, fit_projection_grid)

#: matched height accuracy on a noise-free pair [m] (well below one step of ~0.5 m)
HEIGHT_TOL_M = 0.25
#: share of valid pixels allowed to miss the truth by more than 1 m (box edges)
BAD_SHARE = 0.05


@pytest.fixture(scope="module")
def scene():
    ref = TiltedCamera(1.0, 0.0, 0.0, shape=(60, 80))                 # looks straight down
    other = TiltedCamera(0.5, -1.0, 0.3, q=1e-4, shape=(180, 300), x0=-10.0, y0=10.0)
    truth = np.full(ref.shape, 20.0)
    truth[20:40, 30:55] = 28.0                                        # a building
    other_img = texture(other.shape, 1)
    grid = fit_projection_grid(ref, other, ref.shape, 0.0, 50.0)
    coef = _level_coef(grid, ref.shape, 1)
    out = np.empty(ref.shape, np.float32)
    ok = np.empty(ref.shape, np.bool_)
    warp_slice(coef, truth, 0.0, 1.0, grid.h_mid, grid.h_half, other_img.astype(np.float32),
               np.ones(other.shape, bool), out, ok)
    assert ok.all()
    return ref, other, truth, out, other_img


def test_projection_grid_error_is_measured_and_small():
    ref = TiltedCamera(1.0, 0.0, 0.0, shape=(200, 300))
    other = TiltedCamera(0.5, -1.0, 0.3, q=2e-3, shape=(400, 600))
    grid = fit_projection_grid(ref, other, ref.shape, 0.0, 60.0)
    assert grid.max_error_px < GRID_TOLERANCE_PX
    rng = np.random.default_rng(0)
    r, c, h = rng.uniform(0, 199, 50), rng.uniform(0, 299, 50), rng.uniform(0, 60, 50)
    ir, ic = grid.positions(r, c, h)
    er, ec = exact_positions(ref, other, r, c, h)
    assert np.hypot(ir - er, ic - ec).max() < GRID_TOLERANCE_PX
    # the curve: from 30 to 31 m the column moves (1 - q (31^2 - 30^2)) / 0.5 px and the
    # row 0.3 / 0.5 px
    r0, c0 = exact_positions(ref, other, 10.0, 10.0, 30.0)
    r1, c1 = exact_positions(ref, other, 10.0, 10.0, 31.0)
    assert np.hypot(r1 - r0, c1 - c0) == pytest.approx(
        np.hypot(0.3, 1.0 - 2e-3 * 61) / 0.5, rel=1e-6)


@pytest.mark.parametrize("cost", ["census", "mi", "mi_census"])
def test_recovers_known_heights(scene, cost):
    ref, other, truth, ref_img, other_img = scene
    params = SGMParams(**{**SMALL_SGM, "cost": cost, "levels": 2 if cost != "census" else 1,
                          "mi_bins": 32})
    m = match_epipolar(ref_img, other_img, ref, other, base_height=24.0, halfrange_m=8.0,
                       params=params)
    assert m.height.shape == ref.shape and m.height.dtype == np.float32
    assert m.valid.mean() > 0.8
    err = np.abs(m.height - truth)[m.valid]
    assert np.median(err) < HEIGHT_TOL_M
    assert (err > 1.0).mean() < BAD_SHARE
    # one step moves about one pixel of the other image along the curve
    assert m.step_m * m.px_per_m == pytest.approx(1.0)
    assert m.grid.max_error_px < GRID_TOLERANCE_PX
    # disparity is the signed step from the base height, in other-image pixels
    np.testing.assert_allclose(m.disparity[m.valid],
                               (m.height[m.valid] - 24.0) * m.px_per_m, atol=0.6)


def test_per_pixel_base_heights(scene):
    ref, other, truth, ref_img, other_img = scene
    base = np.full(ref.shape, 21.0)
    base[:, 40:] = 25.0                     # a coarse "SRTM" map, 16 steps narrower search
    m = match_epipolar(ref_img, other_img, ref, other, base_height=base, halfrange_m=5.0,
                       params=SGMParams(**SMALL_SGM))
    err = np.abs(m.height - truth)[m.valid]
    assert m.valid.mean() > 0.7 and np.median(err) < HEIGHT_TOL_M
    lo = base - 5.0 - m.step_m
    hi = base + 5.0 + m.step_m
    assert np.all((m.height[m.valid] >= lo[m.valid]) & (m.height[m.valid] <= hi[m.valid]))


def test_base_height_map_from_dem():
    ref = TiltedCamera(1.0, 0.8, 0.0, shape=(30, 40))      # tilted: ground moves with h
    dem = lambda lon, lat: 10.0 + 0.1 * lon / DEG_PER_M    # noqa: E731 - slope along x
    h = base_height_map(ref, ref.shape, dem, 0.0, spacing=8)
    # fixed point h = 10 + 0.1 (col + 0.8 h)  ->  h = (10 + 0.1 col) / 0.92
    cols = np.arange(40)
    np.testing.assert_allclose(h[5], (10 + 0.1 * cols) / 0.92, atol=1e-3)


def test_lr_check_rejects_unseen_pixels(scene):
    """Reference pixels whose texture does not exist in the other image (replaced by noise)
    are mostly rejected by the check, and kept without it."""
    ref, other, truth, ref_img, other_img = scene
    img = ref_img.copy()
    img[5:15, 5:25] = texture((10, 20), 7).astype(np.float32)
    kw = dict(base_height=24.0, halfrange_m=8.0)
    p = dict(SMALL_SGM)
    on = match_epipolar(img, other_img, ref, other, params=SGMParams(lr_check=True, **p), **kw)
    off = match_epipolar(img, other_img, ref, other, params=SGMParams(lr_check=False, **p),
                         **kw)
    patch = (slice(7, 13), slice(7, 23))
    wrong_on = (np.abs(on.height - truth) > 1)[patch] & on.valid[patch]
    wrong_off = (np.abs(off.height - truth) > 1)[patch] & off.valid[patch]
    assert wrong_on.sum() < wrong_off.sum()


def test_bad_inputs(scene):
    ref, other, truth, ref_img, other_img = scene
    with pytest.raises(InputError, match="no valid pixel"):
        match_epipolar(np.full(ref.shape, np.nan), other_img, ref, other, base_height=24.0)
    with pytest.raises(InputError, match="alpha"):
        match_epipolar(ref_img, other_img, ref, other, base_height=24.0,
                       params=SGMParams(cost="mi_census", alpha=2.0))
    with pytest.raises(InputError, match="positive"):
        match_epipolar(ref_img, other_img, ref, other, base_height=24.0, halfrange_m=0.0)
    with pytest.raises(InputError, match="do not move"):
        match_epipolar(ref_img, other_img, ref, ref, base_height=24.0)


def test_params_from_config():
    """The validated matching section, census_window (rows, cols) as SGMParams'."""
    cfg = config_section("matching", alpha=0.3, census_window=[5, 7], p2_adaptive=True,
                         lr_threshold=1.5)
    p = params_from_config(cfg, "mi_census")
    assert p.cost == "mi_census" and p.census_window == (5, 7) and p.alpha == 0.3
    assert p.paths == 16 and p.levels == 4 and (p.p1, p.p2) == (0.6, 2.8)
    assert p.adaptive_p2 and p.lr_threshold_px == 1.5 and p.seed == 2018
    assert p.cost_filter_px == 21
