"""Block adjustment: injected optical bias recovered from SAR-optical tie points (shift and
Eq. 33 affine), outlier removal, a-posteriori STDs, check points (Eq. 44), bad input."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.adjustment.estimate import (
    adjust_optical_rpc,
    check_point_residuals,
    estimate_bias,
    predict_in_optical,
)
from saropt.errors import ConvergenceError, InputError
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from tests.conftest import analytic_optical, analytic_sar

#: the issue's target: the estimated shift matches the injected bias within this [px]
SHIFT_TARGET_PX = 0.1
#: measurement noise of the simulated tie points [px] (sub-pixel, as hand measurements)
NOISE_PX = 0.1
#: the injected bias, Munich-like (paper Table 3: about -0.5 rows, -2.5 cols)
TRUE_SHIFT = (-0.5, -2.5)
SEED = 5


def _scene(n, bias, seed=SEED, noise=NOISE_PX):
    """n ground points seen by the SAR and by the *true* optical camera (= the delivered
    RPC corrected by ``bias``), both measured with noise."""
    rng = np.random.default_rng(seed)
    sar, opt = analytic_sar(), analytic_optical()
    truth = BiasCorrectedModel(opt, bias)
    lon = 11.57 + rng.uniform(-0.008, 0.008, n)
    lat = 48.14 + rng.uniform(-0.005, 0.005, n)
    h = 570.0 + rng.uniform(-20.0, 40.0, n)
    sr, sc = sar.project(lon, lat, h)
    orow, ocol = truth.project(lon, lat, h)
    e = rng.normal(0.0, noise, (4, n))
    return sar, opt, sr + e[0], sc + e[1], orow + e[2], ocol + e[3], h


def test_shift_recovered_with_std():
    sar, opt, sr, sc, orow, ocol, h = _scene(8, ImageBias.shift(*TRUE_SHIFT))
    model, res = adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h, model="shift")
    assert res.names == ("n0", "m0") and res.n_used == 8
    assert abs(res.shift_row_px - TRUE_SHIFT[0]) < SHIFT_TARGET_PX
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < SHIFT_TARGET_PX
    # a-posteriori STDs: positive, of the size noise / sqrt(n) (SAR noise adds through the
    # projection), and the error within 4 of them
    assert np.all(res.std > 0) and np.all(res.std < 3 * NOISE_PX)
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < 4 * res.std[1] + 0.02
    # the adjusted model reprojects the tie points better than the original
    before = np.hypot(res.before_row_px, res.before_col_px)
    after = np.hypot(res.residual_row_px, res.residual_col_px)
    assert np.sqrt(np.mean(after**2)) < 0.25 * np.sqrt(np.mean(before**2))
    # ... and exports as a plain RPC that agrees exactly (a shift folds into the offsets)
    rpc = model.to_rpc()
    lon, lat = sar.localize(sr, sc, h)
    np.testing.assert_allclose(np.array(rpc.project(lon, lat, h)),
                               np.array(model.project(lon, lat, h)), atol=1e-9)


def test_affine_recovered():
    bias = ImageBias.affine(-2.5, 2e-4, -1e-4, -0.5, 1e-4, 3e-4)
    sar, opt, sr, sc, orow, ocol, h = _scene(30, bias, noise=0.02)
    _, res = adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h, model="affine")
    assert res.names == ("m0", "m1", "m2", "n0", "n1", "n2")
    assert np.all(np.abs(res.params - bias.as_vector()) < 5 * res.std + 1e-12)
    # the correction it implies over the image agrees within a small fraction of a pixel
    rr, cc = np.meshgrid(np.linspace(0, 1000, 5), np.linspace(0, 1500, 5))
    d_est = np.array(res.bias.delta(rr, cc))
    d_true = np.array(bias.delta(rr, cc))
    assert np.max(np.abs(d_est - d_true)) < SHIFT_TARGET_PX


def test_outlier_dropped():
    sar, opt, sr, sc, orow, ocol, h = _scene(8, ImageBias.shift(*TRUE_SHIFT))
    ocol = ocol.copy()
    ocol[3] += 10.0  # a gross mismeasurement
    _, res = adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h, threshold_px=1.0)
    assert res.rejected_order == (3,) and not res.used[3] and res.n_used == 7
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < SHIFT_TARGET_PX
    assert abs(res.residual_col_px[3] - 10.0) < 0.5


def test_robust_start_survives_many_mismatches():
    sar, opt, sr, sc, orow, ocol, h = _scene(40, ImageBias.shift(*TRUE_SHIFT))
    rng = np.random.default_rng(1)
    bad = rng.choice(40, 15, replace=False)
    orow, ocol = orow.copy(), ocol.copy()
    orow[bad] += rng.uniform(-15, 15, bad.size)
    ocol[bad] += rng.uniform(-15, 15, bad.size)
    _, res = adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h, threshold_px=1.0,
                                robust_start=True)
    assert abs(res.shift_row_px - TRUE_SHIFT[0]) < SHIFT_TARGET_PX
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < SHIFT_TARGET_PX
    assert res.n_used >= 25


def test_check_points_rmse_halved():
    bias = ImageBias.shift(*TRUE_SHIFT)
    sar, opt, sr, sc, orow, ocol, h = _scene(8, bias)
    adjusted, _ = adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h)
    _, _, csr, csc, corow, cocol, ch = _scene(30, bias, seed=99)
    before = check_point_residuals(sar, opt, csr, csc, corow, cocol, ch).stats()
    after = check_point_residuals(sar, adjusted, csr, csc, corow, cocol, ch).stats()
    assert before["count"] == after["count"] == 30
    assert after["rmse_m"] <= 0.5 * before["rmse_m"]
    # before, the residual is the bias in metres: about 2.55 px of ~0.75 m columns here
    assert before["rmse_m"] > 1.0


def test_predict_is_localize_then_project():
    sar, opt = analytic_sar(), analytic_optical()
    r, c, lon, lat = predict_in_optical(sar, opt, [400.0], [700.0], [580.0])
    lo, la = sar.localize(400.0, 700.0, 580.0)
    assert np.allclose([lon[0], lat[0]], [lo, la])
    assert np.allclose([r[0], c[0]], np.array(opt.project(lo, la, 580.0)).ravel())


def test_too_few_tie_points():
    with pytest.raises(InputError, match="1 tie point.*shift model with 2 unknowns"):
        estimate_bias([1.0], [2.0], [1.5], [2.5])
    z = np.zeros(5)
    with pytest.raises(InputError, match="5 tie point.*affine model with 6 unknowns"):
        estimate_bias(z, z, z, z, model="affine")
    with pytest.raises(InputError, match="unknown bias model"):
        estimate_bias(z, z, z, z, model="projective")


def test_collinear_affine_is_singular():
    t = np.linspace(0, 100, 8)
    with pytest.raises(ConvergenceError, match="singular"):
        estimate_bias(t, t, t + 1, t - 1, model="affine")


def test_not_converging_says_so():
    sar, opt, sr, sc, orow, ocol, h = _scene(8, ImageBias.shift(*TRUE_SHIFT))
    with pytest.raises(ConvergenceError, match="did not converge in 1 iteration"):
        adjust_optical_rpc(sar, opt, sr, sc, orow, ocol, h, max_iter=1)


def test_rejection_leaving_too_few_says_so():
    z = np.zeros(3)
    with pytest.raises(ConvergenceError, match="threshold"):
        estimate_bias(z, z, np.array([0.0, 10.0, -10.0]), z, threshold_px=1.0)
