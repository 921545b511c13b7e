"""Preprocessing: resampling / cropping carries the sensor models exactly; speckle filter."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.preprocess import resample as P

#: a model carried through a crop + resampling vs the image coordinates mapped by the grid
MODEL_TOL_PX = 1e-6
#: centroid of a resampled bright spot vs its mapped position [px]
SPOT_TOL_PX = 0.05

GRID = P.ResampleGrid(row_start=40.25, row_step=1.7, col_start=-3.5, col_step=0.8, shape=(60, 90))


def _rd_model():
    from saropt.sensors.sar_synthetic import synthetic_model

    return synthetic_model(11.56, 48.14, 570.0, off_nadir_deg=22.99, rows=201, cols=181,
                           line_interval=1.2e-4, range_pixel_spacing_m=0.45,
                           wavelength_m=0.031, ascending=False)


def test_resampled_range_doppler_model_is_exact():
    m = _rd_model()
    new = P.resampled_sar_model(m, GRID)
    lon, lat = m.localize(np.array([60.0, 100.0, 120.5]), np.array([10.0, 30.0, 60.0]), 575.0)
    r_old, c_old = m.project(lon, lat, 575.0)
    r_new, c_new = new.project(lon, lat, 575.0)
    er, ec = GRID.to_new(r_old, c_old)
    assert np.max(np.abs(r_new - er)) < MODEL_TOL_PX
    assert np.max(np.abs(c_new - ec)) < MODEL_TOL_PX
    assert new.shape == GRID.shape


def test_resampled_rpc_is_exact():
    from saropt.rpcfit import fit_rpc

    m = _rd_model()
    rpc, _ = fit_rpc(m, height_range=(500.0, 700.0), grid_size=8, layers=4)
    new = P.resampled_rpc(rpc, GRID)
    lon, lat = m.localize(np.array([60.0, 100.0]), np.array([10.0, 30.0]), 600.0)
    r_old, c_old = rpc.project(lon, lat, 600.0)
    r_new, c_new = new.project(lon, lat, 600.0)
    er, ec = GRID.to_new(r_old, c_old)
    assert np.max(np.abs(r_new - er)) < MODEL_TOL_PX and np.max(np.abs(c_new - ec)) < MODEL_TOL_PX


def test_resample_puts_a_spot_where_the_grid_maps_it():
    img = np.zeros((200, 120), np.float32)
    yy, xx = np.mgrid[0:200, 0:120]
    r0, c0 = 101.3, 40.7
    img += np.exp(-((yy - r0) ** 2 + (xx - c0) ** 2) / (2 * 3.0 ** 2)).astype(np.float32)
    out = P.resample(img, GRID)
    er, ec = GRID.to_new(r0, c0)
    w = out.astype(float)
    ry, rx = np.mgrid[0:60, 0:90]
    assert (w * ry).sum() / w.sum() == pytest.approx(float(er), abs=SPOT_TOL_PX)
    assert (w * rx).sum() / w.sum() == pytest.approx(float(ec), abs=SPOT_TOL_PX)


def test_nlmeans_reduces_speckle():
    from saropt.scene.sar_render import form_image

    amp = form_image(np.full((300, 300), 1.0, np.float32), np.zeros((300, 300), np.complex64),
                     np.random.default_rng(0))
    out = P.nlmeans_log_amplitude(amp, h=0.6, patch_px=5, search_px=15)
    assert P.speckle_cv(out) < 0.5 * P.speckle_cv(amp)
    assert P.speckle_cv(amp) == pytest.approx(np.sqrt(4 / np.pi - 1), abs=0.03)


def test_crop_outside_the_image_is_refused():
    grid = P.centred_grid((10.0, 10.0), (1.0, 1.0), (100, 100))
    with pytest.raises(InputError, match="optical image .* does not cover the study area"):
        P.check_inside(grid, (500, 500), "optical", "img.tif")
