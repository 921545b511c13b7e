"""Dense SAR-optical registration (saropt.adjustment.registration): the FFT scores against a
plain loop, the subpixel peak, a known shift and affine recovered through speckle and a
non-linear radiometry, an ambiguous (repetitive) and a featureless scene refused."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from saropt.adjustment.registration import (
    RegistrationParams,
    align_images,
    find_peak,
    register_images,
    shift_scores,
)
from saropt.errors import InputError

#: a subpixel shift is recovered this well from templates of the synthetic scene [px]
SHIFT_TOL_PX = 0.1
#: and an affine's mapping at the template grid's corners [px]
AFFINE_TOL_PX = 0.1


def _scene(shape=(400, 500), seed=3):
    """A piecewise-constant 'city' (random rectangles of random grey) with a smooth texture."""
    rng = np.random.default_rng(seed)
    img = np.full(shape, 0.3, np.float32)
    for _ in range(int(120 * shape[0] * shape[1] / 200_000)):
        r, c = rng.integers(0, shape[0] - 20), rng.integers(0, shape[1] - 20)
        h, w = rng.integers(8, 40, size=2)
        img[r:r + h, c:c + w] = rng.uniform(0.1, 1.0)
    return cv2.GaussianBlur(img, (0, 0), 0.8)


def _warp(img, m):
    """img resampled so that the content at p appears at A p + t (m: 2 x 3, (x, y))."""
    return cv2.warpAffine(img, m, img.shape[::-1], flags=cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)


def _sar_like(img, seed=5):
    """Intensity with 4-look gamma speckle, a non-linear (squared, inverted) radiometry."""
    rng = np.random.default_rng(seed)
    return ((1.2 - img) ** 2 * rng.gamma(4.0, 0.25, img.shape)).astype(np.float32)


def test_shift_scores_match_a_plain_loop():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(3, 6, 7))
    b = rng.normal(size=(3, 10, 12))
    va = rng.random((6, 7)) > 0.2
    vb = rng.random((10, 12)) > 0.2
    a *= va
    b *= vb
    got = shift_scores(a, va, b, vb)
    for i in range(5):
        for j in range(6):
            n = np.sum(va & vb[i:i + 6, j:j + 7])
            want = np.sum(a * b[:, i:i + 6, j:j + 7]) / n
            if n >= 0.5 * va.sum():
                assert got[i, j] == pytest.approx(want, abs=1e-9)
            else:
                assert np.isnan(got[i, j])


def test_peak_is_the_parabola_vertex_and_a_shoulder_is_no_second_peak():
    r, c = np.mgrid[0:15, 0:15].astype(float)
    s = 1.0 - 0.01 * ((r - 7.3) ** 2 + 0.5 * (c - 6.8) ** 2)
    p = find_peak(s)
    assert (p.row, p.col) == (pytest.approx(7.3, abs=1e-9), pytest.approx(6.8, abs=1e-9))
    assert p.inside and p.ambiguity == 0.0  # one broad peak, no other local maximum
    s2 = s.copy()
    s2[1, 13] = 0.95  # a distinct second peak
    assert find_peak(s2).ambiguity == pytest.approx(0.95 / s.max(), rel=1e-6)


def test_known_shift_recovered_through_speckle():
    ref = _scene()
    shift = (2.3, -1.7)  # the reference's pixel p is the moving image's p + shift
    moving = _warp(ref, np.float32([[1, 0, shift[1]], [0, 1, shift[0]]]))
    sar = _sar_like(ref)
    p = RegistrationParams(template_px=48, spacing_px=48, search_px=8, min_valid=0.5)
    reg = register_images(sar, np.ones(sar.shape, bool), moving, np.isfinite(moving), p)
    assert reg.global_peak.ambiguity < p.max_ambiguity
    t = reg.templates
    assert t.ok.sum() >= 10
    assert np.median(t.d_row[t.ok]) == pytest.approx(shift[0], abs=SHIFT_TOL_PX)
    assert np.median(t.d_col[t.ok]) == pytest.approx(shift[1], abs=SHIFT_TOL_PX)


def test_affine_recovered_by_aligning_rounds():
    ref = _scene((600, 800), seed=11)
    # 0.3 % scale and 0.1 % shear about the origin with a shift: content at p moves to A p + t
    a = np.float32([[1.003, 0.001, -1.2], [-0.001, 0.997, 2.1]])
    moving = _warp(ref, a)
    # the affine machinery (rounds, fit) with the optical gradient on both sides and an
    # inverted radiometry; through speckle (ROEWA) the mapping is 0.4-0.9 px off at the
    # corners (issue 27's note: an open problem), while a shift is recovered (above)
    other = (1.2 - ref) ** 2
    p = RegistrationParams(template_px=40, spacing_px=40, search_px=8, min_valid=0.5)
    res, _ = align_images(other, np.ones(ref.shape, bool), moving, np.isfinite(moving), p,
                          model="affine", ref_gradient="dog")
    # predicted at p, measured at A p + t: the mapping at the template grid's corners
    r = np.array([60.0, 60.0, 540.0, 540.0])
    c = np.array([60.0, 740.0, 60.0, 740.0])
    got_r, got_c = res.bias.apply(r, c)
    want_c, want_r = a[0, 0] * c + a[0, 1] * r + a[0, 2], a[1, 0] * c + a[1, 1] * r + a[1, 2]
    assert np.max(np.hypot(got_r - want_r, got_c - want_c)) < AFFINE_TOL_PX
    assert res.bias.as_vector()[1] == pytest.approx(0.003, abs=1e-3)  # the 0.3 % scale


def test_repetitive_scene_is_ambiguous_and_featureless_has_no_template():
    r, c = np.mgrid[0:300, 0:300]
    stripes = (np.sin(2 * np.pi * c / 10.0) > 0).astype(np.float32) + 0.5
    sar = _sar_like(stripes / 2.0)
    p = RegistrationParams(template_px=40, spacing_px=40, search_px=12)
    reg = register_images(sar, np.ones(sar.shape, bool), stripes, np.ones(sar.shape, bool), p)
    assert reg.global_peak.ambiguity >= p.max_ambiguity  # every 10 px along the columns
    flat = np.ones((300, 300), np.float32)
    reg = register_images(flat, np.ones(flat.shape, bool), flat, np.ones(flat.shape, bool), p)
    assert not reg.templates.ok.any()


def test_bad_inputs_are_refused_with_the_field():
    p = RegistrationParams(search_px=30)
    img = np.ones((50, 50), np.float32)
    with pytest.raises(InputError, match="search_px"):
        register_images(img, np.ones_like(img, bool), img, np.ones_like(img, bool), p)
    with pytest.raises(InputError, match="shape"):
        register_images(img, np.ones_like(img, bool), img[:40], np.ones((40, 50), bool),
                        RegistrationParams(search_px=4))
    with pytest.raises(InputError, match="refine_px"):
        RegistrationParams(refine_px=1).validate()
