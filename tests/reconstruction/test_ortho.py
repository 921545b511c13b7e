"""Orthoimages and the phase-correlation shift (issue 17 item 1): an image linear in (row,
col) orthorectified exactly, and known sub-pixel shifts recovered."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter, shift

from saropt.errors import InputError
from saropt.reconstruction.ortho import bilinear, grid_lonlat, orthorectify, phase_correlation_shift
from saropt.reconstruction.ortho_files import _common_window, ortho_grid
from tests.conftest import analytic_optical

#: bilinear interpolation of a linear image is exact: rounding only [DN]
LINEAR_TOL = 1e-6
#: the phase correlation's refined peak (1/100 px steps, windowed, shifted back) [px]
SHIFT_TOL_PX = 0.02


def test_orthorectify_a_linear_image_exactly():
    model = analytic_optical()
    r, c = np.mgrid[0:1000, 0:1500]
    img = 2.0 * r + 3.0 * c
    gt = (691034.0, 5.0, 0.0, 5335155.0, 0.0, -5.0)  # around the box centre (691 184, 5 335 055)
    lon, lat = grid_lonlat(gt, (40, 60), 32632)
    h = np.full((40, 60), 600.0)
    h[0, 0] = np.nan
    ortho = orthorectify(model, img, lon, lat, h)
    row, col = model.project(lon, lat, h)
    ok = np.isfinite(ortho)
    assert not ok[0, 0] and ok.sum() > 0.9 * ok.size
    np.testing.assert_allclose(ortho[ok], (2 * row + 3 * col)[ok], atol=LINEAR_TOL)
    assert np.isnan(bilinear(img, np.array([-0.1, 999.5]), np.array([3.0, 2.0]))).all()


@pytest.mark.parametrize("true_shift", [(1.3, -0.45), (-0.12, 0.07), (0.0, 0.0), (3.7, 2.2)])
def test_phase_correlation_recovers_subpixel_shifts(true_shift):
    ref = gaussian_filter(np.random.default_rng(0).normal(size=(260, 360)), 2)
    moved = shift(ref, true_shift, order=3)[30:-30, 30:-30]
    drow, dcol, peak = phase_correlation_shift(moved, ref[30:-30, 30:-30])
    assert drow == pytest.approx(true_shift[0], abs=SHIFT_TOL_PX)
    assert dcol == pytest.approx(true_shift[1], abs=SHIFT_TOL_PX)
    assert 0 < peak <= 1 + 1e-9
    with pytest.raises(InputError):
        phase_correlation_shift(moved, moved[:-1])


def test_ortho_grid_and_common_window():
    gt, shape = ortho_grid((100.0, 1.0, 0.0, 500.0, 0.0, -1.0), (30, 40), 2.0)
    assert gt == (100.0, 2.0, 0.0, 500.0, 0.0, -2.0) and shape == (15, 20)
    m = np.ones((10, 12))
    m[:2] = np.nan
    m[:, :3] = np.nan
    m[9, 11] = np.nan
    assert _common_window(m, m) == (slice(2, 10), slice(3, 11))
