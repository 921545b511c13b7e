"""Automatic tie points and tie-point heights on a small rendered SAR-optical pair whose
optical RPC carries a known bias; the robust adjustment they drive recovers it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from saropt.adjustment.estimate import estimate_bias, predict_in_optical
from saropt.adjustment.tiepoints.similarity import mutual_information, orientation_descriptor
from saropt.adjustment.surface_heights import PointSurface, ray_surface_heights
from saropt.adjustment.tiepoints.match import find_tie_points, sar_corners
from tests.adjustment.conftest import AUTO_TARGET_PX, H0, LAT0, LON0, N_PX, TRUE_SHIFT, pair_models

#: the gradient-orientation descriptor is less accurate on this pair (measured 0.20 px in
#: rows against 0.05 px for MI), so it gets a looser bound
ORIENTATION_TARGET_PX = 0.3


def test_descriptor_is_contrast_invariant():
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.random((64, 64)).astype(np.float32), (0, 0), 2)
    d1, d2 = orientation_descriptor(img), orientation_descriptor(1.0 - img)
    assert d1.shape == (64, 64, 9)
    np.testing.assert_allclose(d1, d2, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(d1, axis=-1), 1.0, atol=1e-5)


def test_mutual_information_bounds():
    rng = np.random.default_rng(0)
    a = rng.random(4000)
    assert mutual_information(a, rng.random(4000)) < 0.1
    assert mutual_information(a, 1.0 - a) > 3.0  # a deterministic relation: ~log2(16) bits


def test_ray_surface_heights_flat_and_step():
    sar, _ = pair_models()
    flat = lambda lon, lat: np.full(np.shape(lon), H0 + 3.0)
    h, roots = ray_surface_heights(sar, [100.0, 50.0], [100.0, 80.0], flat, (H0 - 20, H0 + 40))
    np.testing.assert_allclose(h, H0 + 3.0, atol=1e-6)
    # a 'building': 20 m higher east of a line; the ray of a pixel meets ground and roof
    lon_edge = sar.localize(120.0, 120.0, H0)[0]
    step = lambda lon, lat: np.where(np.asarray(lon) > lon_edge, H0 + 20.0, H0)
    h, roots = ray_surface_heights(sar, [120.0], [120.0], step, (H0 - 10, H0 + 30),
                                   hint=[H0 + 1.0])
    assert abs(h[0] - H0) < 0.3 and roots[0].size >= 1


def test_point_surface_median_of_neighbours():
    from saropt.geodesy import lonlat_to_utm, utm_epsg

    epsg = utm_epsg(LON0, LAT0)
    x0, y0 = lonlat_to_utm(LON0, LAT0, epsg)
    g = np.arange(-10, 10.01, 0.5)
    xx, yy = np.meshgrid(x0 + g, y0 + g)
    xyz = np.column_stack([xx.ravel(), yy.ravel(), 500.0 + 0.1 * (xx.ravel() - x0)])
    s = PointSurface(xyz, epsg)
    assert abs(s(LON0, LAT0) - 500.0) < 0.06
    assert np.isnan(s(LON0 + 0.01, LAT0))  # far from every point


def test_corners_found(pair):
    _, _, sar_img, _ = pair
    r, c = sar_corners(sar_img, 50, border_px=20)
    assert 20 <= r.size <= 50 and c.size == r.size
    assert r.min() >= 20 and r.max() < N_PX - 20 and c.min() >= 20 and c.max() < N_PX - 20


@pytest.mark.parametrize("similarity, tol", [("mi", AUTO_TARGET_PX),
                                             ("orientation", ORIENTATION_TARGET_PX)])
def test_auto_tie_points_recover_bias(pair, similarity, tol):
    sar, opt, sar_img, opt_img = pair
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    tp = find_tie_points(sar_img, opt_img, sar, opt, n_candidates=60, h_range=(H0 - 10, H0 + 30),
                         surface=flat, template_px=15, search_px=8, similarity=similarity,
                         min_score=0.3)
    assert len(tp) >= 10, f"only {len(tp)} of {tp.n_candidates} matched"
    pr, pc, _, _ = predict_in_optical(sar, opt, tp.sar_row, tp.sar_col, tp.height_m)
    res = estimate_bias(pr, pc, tp.opt_row, tp.opt_col, threshold_px=1.0, robust_start=True)
    assert abs(res.shift_row_px - TRUE_SHIFT[0]) < tol
    assert abs(res.shift_col_px - TRUE_SHIFT[1]) < tol
    assert res.n_used >= 10


def test_point_heights_precedence_and_layover_choice():
    from saropt.adjustment.surface_heights import point_heights

    sar, opt = pair_models()
    # a 'building' 20 m high east of a line, seen by both sensors
    lon_edge = sar.localize(120.0, 120.0, H0)[0]
    step = lambda lon, lat: np.where(np.asarray(lon) > lon_edge, H0 + 20.0, H0)
    # one point on the roof, one on the ground, both measured exactly
    lon = np.array([lon_edge + 0.0003, lon_edge - 0.0003])
    lat = np.full(2, LAT0)
    h = np.array([H0 + 20.0, H0])
    sr, sc = sar.project(lon, lat, h)
    orow, ocol = opt.project(lon, lat, h)
    got, src = point_heights(sar, opt, sr, sc, orow, ocol, mean_height_m=H0, surface=step,
                             h_range=(H0 - 10, H0 + 40))
    np.testing.assert_allclose(got, h, atol=0.3)
    assert list(src) == ["surface", "surface"]
    given, src = point_heights(sar, opt, sr, sc, orow, ocol, mean_height_m=H0, surface=step,
                               h_range=(H0 - 10, H0 + 40), given=[np.nan, H0 + 1.0])
    assert list(src) == ["surface", "given"] and given[1] == H0 + 1.0
    none, src = point_heights(sar, opt, sr, sc, orow, ocol, mean_height_m=H0 + 5.0)
    assert list(src) == ["mean", "mean"] and np.all(none == H0 + 5.0)


def test_point_heights_untrusted_root_is_unresolved():
    from saropt.adjustment.surface_heights import point_heights

    sar, opt = pair_models()
    # the surface says 20 m lower than where the two rays meet: not trusted within 2 m
    lon, lat, h = np.array([LON0]), np.array([LAT0]), np.array([H0 + 20.0])
    sr, sc = sar.project(lon, lat, h)
    orow, ocol = opt.project(lon, lat, h)
    low = lambda lo, la: np.full(np.shape(lo), H0)
    got, src = point_heights(sar, opt, sr, sc, orow, ocol, mean_height_m=H0, surface=low,
                             h_range=(H0 - 10, H0 + 40), max_hint_diff_m=2.0)
    assert list(src) == ["unresolved"] and np.isnan(got[0])
    got, src = point_heights(sar, opt, sr, sc, orow, ocol, mean_height_m=H0, surface=low,
                             h_range=(H0 - 10, H0 + 40))
    assert list(src) == ["surface"] and abs(got[0] - H0) < 1e-6


def test_smooth_log_amplitude_multilooks_speckle_and_keeps_a_constant():
    from saropt.adjustment.tiepoints.match import smooth_log_amplitude

    rng = np.random.default_rng(3)
    const = np.full((64, 64), 5.0, np.float32)
    assert np.allclose(smooth_log_amplitude(const, 2.0), 5.0, rtol=1e-5)
    assert smooth_log_amplitude(const, 0.0) is not None
    # single-look amplitude (Rayleigh): CV 0.52; a sigma-2 px Gaussian of the log leaves
    # far less (about 1/(2 sqrt(pi) sigma) of the std of independent pixels)
    speckle = rng.rayleigh(1.0, (256, 256)).astype(np.float32)
    speckle[0, 0] = 0.0                      # a zero pixel (nodata) must not give -inf
    out = smooth_log_amplitude(speckle, 2.0)
    assert np.all(np.isfinite(out)) and np.all(out > 0)
    cv = lambda a: float(np.std(a[8:-8, 8:-8]) / np.mean(a[8:-8, 8:-8]))
    assert cv(speckle) > 0.5 and cv(out) < 0.2
