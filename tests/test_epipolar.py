"""Epipolar curves: tracing, linear / quadratic fits, conjugacy and Eq. 32, on models
whose curves are known in closed form, and on real RPCs from ../shared/data."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.epipolar import (
    PAPER_HEIGHTS_M,
    conjugacy,
    fit_curve,
    fit_eq32,
    trace_epipolar_curve,
)
from saropt.errors import InputError
from saropt.io.rpc_readers import read_rpc
from tests.conftest import ANALYTIC_D as D
from tests.conftest import ANALYTIC_K as K
from tests.conftest import ANALYTIC_Q as Q
from tests.conftest import analytic_optical, analytic_rpc, analytic_sar, shared_file

#: round-off level of RPC localization (its acceptance is 1e-6 px) and of the fits [px]
ROUND_OFF_PX = 1e-5
#: a curve from the closed-form models below must be reproduced to this [px]
EXACT_PX = 1e-6

def test_trace_shapes_and_definition():
    sar, opt = analytic_sar(), analytic_optical()
    h = np.linspace(0.0, 1000.0, 11)
    c = trace_epipolar_curve(sar, opt, np.array([400.0, 600.0]), 700.0, h)
    assert c.row.shape == c.col.shape == c.lon.shape == (2, 11)
    # every curve point is the SAR pixel localized at that height and projected
    lon, lat = sar.localize(400.0, 700.0, h[3])
    r, col = opt.project(lon, lat, h[3])
    assert abs(c.row[0, 3] - r) < EXACT_PX and abs(c.col[0, 3] - col) < EXACT_PX
    # and it projects back onto the SAR pixel
    br, bc = sar.project(c.lon[1], c.lat[1], h)
    assert np.max(np.abs(br - 600.0)) < ROUND_OFF_PX and np.max(np.abs(bc - 700.0)) < ROUND_OFF_PX
    with pytest.raises(InputError):
        trace_epipolar_curve(sar, opt, 1.0, 1.0, [5.0])


def test_linear_residual_is_the_sagitta_and_quadratic_vanishes():
    sar, opt = analytic_sar(), analytic_optical()
    # heights symmetric about HEIGHT_OFF, so the principal direction is the column axis
    h = 570.0 + np.linspace(-600.0, 600.0, 121)
    c = trace_epipolar_curve(sar, opt, 500.0, 750.0, h)
    H = (h - 570.0) / 700.0
    # optical row = LINE_OFF + LINE_SCALE * (rn - Q H^2): the line fit leaves the parabola
    # minus its mean, as the arithmetic of a least-squares line on symmetric samples says
    expected = -500.0 * Q * (H**2 - np.mean(H**2))
    lin = fit_curve(c.row, c.col, 1)
    quad = fit_curve(c.row, c.col, 2)
    sign = np.sign(lin.residual_px[0] * expected[0])
    np.testing.assert_allclose(sign * lin.residual_px, expected, atol=1e-6)
    assert quad.max_abs_px < ROUND_OFF_PX
    assert lin.max_abs_px > 100 * quad.max_abs_px


def test_conjugacy_difference_and_slope_in_closed_form():
    sar, opt = analytic_sar(), analytic_optical()
    h = 570.0 + np.linspace(-600.0, 600.0, 121)
    h1, h2 = 570.0 - 300.0, 570.0 + 300.0
    cj = conjugacy(sar, opt, 500.0, 750.0, h, (h1, h2))
    assert cj.axis == "col" and cj.cross_axis == "row"
    H1, H2 = -300.0 / 700.0, 300.0 / 700.0
    # back curve k: row_n = rn + Q (s^2 - 2 H_k s), s = (col_n - cn) / (K + D)
    s = (cj.along - 750.0) / 750.0 / (K + D)
    expected = 500.0 * (-2.0 * Q * (H2 - H1) * s)
    np.testing.assert_allclose(cj.cross_diff_px, expected, atol=1e-5)
    slope = 500.0 / 750.0 * (-2.0 * Q * (H2 - H1) / (K + D))
    np.testing.assert_allclose(cj.slope_diff, slope, atol=1e-6)
    # both back curves pass through the SAR pixel (at the height of their optical point)
    for k, hk in enumerate((h1, h2)):
        i = np.argmin(np.abs(h - hk))
        assert np.hypot(cj.back.row[k, i] - 500.0, cj.back.col[k, i] - 750.0) < ROUND_OFF_PX


def test_eq32_recovers_a_hyperbola():
    # y = sqrt(a (x - x0)^2 + b (x - x0) + c) - d, with range-like numbers [px]
    x = np.linspace(100.0, 106.0, 121)
    a, b, c, d = 0.8, 3.0e4, 6.0e11, 7.5e5
    y = np.sqrt(a * (x - x.mean()) ** 2 + b * (x - x.mean()) + c) - d
    fit = fit_eq32(x, y, r0_px=d)
    assert fit.max_abs_px < ROUND_OFF_PX
    free = fit_eq32(x, y)
    assert free.max_abs_px < 1e-3 and not free.r0_known
    # a curve that is no hyperbola leaves a residual
    bent = y + 0.5 * np.sin(np.linspace(0, 3 * np.pi, x.size))
    assert fit_eq32(x, bent, r0_px=d).max_abs_px > 0.1


def test_paper_heights():
    assert PAPER_HEIGHTS_M[0] == 0 and PAPER_HEIGHTS_M[-1] == 1200 and PAPER_HEIGHTS_M.size == 121


def test_real_pleiades_pair_curve_is_nearly_straight():
    """Two real Pleiades views (CNES/shareloc P1BP RPCs): optical-optical curve over the
    validity height range is straight to well below a pixel; quadratic residual tiny."""
    a = read_rpc(shared_file("rpc", "RPC_P1BP--2017092838284574CP.XML"))
    b = read_rpc(shared_file("rpc", "RPC_P1BP--2017092838319324CP.XML"))
    h = np.linspace(*a.height_range, 61)
    r0, _, c0, _ = a.image_box()
    c = trace_epipolar_curve(a, b, r0 + 2000.0, c0 + 2000.0, h)
    lin, quad = fit_curve(c.row, c.col, 1), fit_curve(c.row, c.col, 2)
    assert np.hypot(np.ptp(c.row), np.ptp(c.col)) > 10.0  # a real parallax
    assert lin.max_abs_px < 1.0
    assert quad.max_abs_px < 0.01


#: the paper's findings (3.3) that a SAR-optical pair must reproduce [px]
QUADRATIC_MAX_PX = 0.01  # quadratic fit residual over 0-1200 m
CURVATURE_MAX_PX = 1.0  # linear fit residual ("curvature below a pixel")
CONJUGACY_MAX_PX = 1.0  # the two back-traced SAR curves agree within a pixel
EQ32_MAX_PX = 0.01  # Eq. 32 describes the rigorous SAR curve of an optical ray


@pytest.fixture(scope="module")
def munich_like():
    """A rigorous TerraSAR-X-like SAR (22.99 deg off-nadir, real orbit mechanics) and a
    5.2 deg off-nadir optical RPC over the same ground, 0-1200 m heights (paper 3.3)."""
    from saropt.sensors.sar_synthetic import synthetic_model

    sar = synthetic_model(11.57, 48.14, 570.0, off_nadir_deg=22.99, rows=1000, cols=1500,
                          line_interval=1 / 7000.0, range_pixel_spacing_m=0.9,
                          wavelength_m=0.031)
    parallax = np.tan(np.radians(5.2)) * 700.0 / (0.01 * 111_320 * np.cos(np.radians(48.14)))
    opt = analytic_rpc({"P": -1.0}, {"L": 1.0, "H": parallax})
    return sar, opt


def test_rigorous_sar_curve_is_nearly_straight(munich_like):
    sar, opt = munich_like
    c = trace_epipolar_curve(sar, opt, 500.0, 750.0, PAPER_HEIGHTS_M, extrapolate=True)
    lin, quad = fit_curve(c.row, c.col, 1), fit_curve(c.row, c.col, 2)
    # a real curve: not a straight line, yet curved by less than a pixel
    assert 0.01 < lin.max_abs_px < CURVATURE_MAX_PX
    assert quad.max_abs_px < QUADRATIC_MAX_PX
    cj = conjugacy(sar, opt, 500.0, 750.0, PAPER_HEIGHTS_M, extrapolate=True)
    assert cj.max_abs_diff_px < CONJUGACY_MAX_PX
    # the SAR curve of an optical pixel runs along range (col), as Eq. 32 has it
    b = trace_epipolar_curve(opt, sar, 500.0, 750.0, PAPER_HEIGHTS_M, extrapolate=True)
    assert np.ptp(b.col) > 10 * np.ptp(b.row)
    fit = fit_eq32(b.row, b.col, r0_px=sar.near_range_m / sar.range_pixel_spacing_m)
    assert fit.max_abs_px < EQ32_MAX_PX
    # a straight line in place of Eq. 32 does markedly worse on the same curve
    assert fit_curve(b.row, b.col, 1).max_abs_px > 10 * fit.max_abs_normal_px
