"""Census transform, Hamming costs, MI tables and the Eq. 43 mixture on tiny inputs."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.matching import mi
from saropt.matching.census import (census_transform, check_census_window, hamming_lut)
from saropt.matching.costs import COST_SCALE, check_cost, rectified_cost_volume
from saropt.matching.reference import (census_cost_ref, census_transform_ref,
                                       mi_cost_table_ref)


def test_census_3x3_by_hand():
    img = np.array([[5, 1, 7],
                    [2, 4, 9],
                    [4, 3, 0]], np.uint8)
    code = census_transform(img, (3, 3))[1, 1]
    # neighbours of the centre 4 in row-major order, bit = neighbour < 4
    bits = [5 < 4, 1 < 4, 7 < 4, 2 < 4, 9 < 4, 4 < 4, 3 < 4, 0 < 4]
    assert code == int("".join("1" if b else "0" for b in bits), 2)  # 0b01010011


def test_census_border_replicates():
    img = np.array([[1, 2], [3, 4]], np.uint16)
    # pixel (0, 0) = 1, 3 x 3 window replicates: neighbours 1 1 2 / 1 . 2 / 3 3 4 -> none < 1
    assert census_transform(img, (3, 3))[0, 0] == 0
    # pixel (1, 1) = 4: neighbours 1 2 2 / 3 . 4 / 3 4 4 -> bits 1 1 1 1 0 1 0 0
    assert census_transform(img, (3, 3))[1, 1] == 0b11110100


@pytest.mark.parametrize("window", [(3, 3), (5, 5), (7, 9), (9, 7), (1, 3)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_census_matches_reference(window, dtype):
    rng = np.random.default_rng(1)
    img = (rng.random((9, 11)) * 200).astype(dtype)
    np.testing.assert_array_equal(census_transform(img, window),
                                  census_transform_ref(img, window))


@pytest.mark.parametrize("window", [(4, 5), (9, 9), (0, 3), (1, 1), "ab"])
def test_census_bad_window(window):
    with pytest.raises(InputError, match="census window"):
        check_census_window(window)


def test_rectified_census_cost_matches_reference():
    rng = np.random.default_rng(2)
    left = rng.integers(0, 255, (6, 10)).astype(np.uint8)
    right = rng.integers(0, 255, (6, 10)).astype(np.uint8)
    cl, cr = census_transform(left, (3, 5)), census_transform(right, (3, 5))
    nbits = 14
    lut = np.arange(nbits + 1, dtype=np.uint16)       # raw Hamming distances
    valid = np.ones(left.shape, bool)
    for min_disp, nd in [(0, 4), (-2, 5), (3, 3)]:
        out = np.empty((6, 10, nd), np.uint16)
        rectified_cost_volume(cl, cr, left.astype(np.uint16), right.astype(np.uint16), valid,
                              valid, min_disp, nd, lut, np.zeros((1, 1), np.uint16), 0.0, 1.0,
                              out)
        ref = census_cost_ref(cl, cr, min_disp, nd, invalid=COST_SCALE)
        np.testing.assert_array_equal(out, ref)


@pytest.mark.parametrize("table", ["normalised", "non_linear"])
def test_rectified_census_cost_fast_path_and_lut_fallback(table):
    """The census-only kernel replaces the LUT by a multiply-shift when that reproduces it
    (the normalised table) and looks the table up otherwise: both equal lut[Hamming]."""
    rng = np.random.default_rng(5)
    left = rng.integers(0, 255, (5, 40)).astype(np.uint8)
    right = rng.integers(0, 255, (5, 40)).astype(np.uint8)
    cl, cr = census_transform(left, (5, 5)), census_transform(right, (5, 5))
    lut = hamming_lut(24, COST_SCALE)
    if table == "non_linear":
        lut = (np.arange(25, dtype=np.uint16) ** 2)        # no multiplier reproduces it
    valid = np.ones(left.shape, bool)
    for min_disp, nd in [(0, 16), (-3, 9), (30, 12)]:
        out = np.empty((5, 40, nd), np.uint16)
        rectified_cost_volume(cl, cr, left.astype(np.uint16), right.astype(np.uint16), valid,
                              valid, min_disp, nd, lut, np.zeros((1, 1), np.uint16), 0.0, 1.0,
                              out)
        raw = census_cost_ref(cl, cr, min_disp, nd, invalid=65535)
        ref = np.where(raw == 65535, COST_SCALE, lut[np.minimum(raw, 24)])
        np.testing.assert_array_equal(out, ref)


def test_rectified_cost_nodata():
    left = np.arange(12, dtype=np.uint8).reshape(2, 6)
    cl = census_transform(left, (1, 3))
    lvalid = np.ones(left.shape, bool)
    lvalid[0, 4] = False
    rvalid = np.ones(left.shape, bool)
    rvalid[1, 2] = False
    out = np.empty((2, 6, 2), np.uint16)
    lut = hamming_lut(2, COST_SCALE)
    rectified_cost_volume(cl, cl, left.astype(np.uint16), left.astype(np.uint16), lvalid,
                          rvalid, 0, 2, lut, np.zeros((1, 1), np.uint16), 0.0, 1.0, out)
    assert out[0, 4].tolist() == [0, 0]                     # left nodata: neutral
    assert out[1, 2, 0] == COST_SCALE and out[1, 3, 1] == COST_SCALE  # right (1, 2) nodata
    assert out[0, 0, 1] == COST_SCALE                        # right column -1: outside


def test_hamming_lut_normalised():
    lut = hamming_lut(24, COST_SCALE)
    assert lut[0] == 0 and lut[24] == COST_SCALE and lut[12] == COST_SCALE // 2


def test_mi_table_without_parzen_is_log_ratio():
    hist = np.array([[6.0, 1.0, 1.0], [1.0, 5.0, 2.0], [1.0, 1.0, 7.0]])
    got = mi.mi_cost_table(hist, sigma=0.0)
    np.testing.assert_allclose(got, mi_cost_table_ref(hist), rtol=1e-12)
    # by hand for (0, 0): P = 6/25, P1 = 8/25, P2 = 8/25 -> -log(6*25/64)
    assert got[0, 0] == pytest.approx(-np.log(6 * 25 / 64))


def test_mi_table_prefers_the_diagonal_of_identical_images():
    rng = np.random.default_rng(4)
    img = rng.integers(0, 32, 4000)
    hist = mi.joint_histogram(img, img, np.ones(img.shape, bool), nbins=32)
    table = mi.normalise_mi_table(mi.mi_cost_table(hist), hist, COST_SCALE)
    diag = np.diag(table).astype(float)
    off = table[np.abs(np.subtract.outer(np.arange(32), np.arange(32))) > 4].astype(float)
    assert diag.max() < off.mean()
    # the normalisation sends the correspondences' own mean cost to 0 and the unrelated
    # mean to half the scale
    assert diag.mean() < 0.1 * COST_SCALE


def test_mi_inverted_contrast_is_learned():
    """MI matches a negative image: the table is low on the anti-diagonal."""
    rng = np.random.default_rng(5)
    img = rng.integers(0, 16, 3000)
    hist = mi.joint_histogram(img, 15 - img, np.ones(img.shape, bool), nbins=16)
    table = mi.normalise_mi_table(mi.mi_cost_table(hist), hist, COST_SCALE)
    assert all(table[i, 15 - i] < table[i, i] for i in range(16) if abs(15 - 2 * i) > 3)


def test_mi_empty_histogram():
    with pytest.raises(InputError, match="empty"):
        mi.mi_cost_table(np.zeros((4, 4)))


def test_quantise_16_bit_and_float():
    img = np.linspace(0, 60000, 1000).astype(np.uint16).reshape(20, 50)
    off, scale = mi.quantisation(img, np.ones(img.shape, bool), 128)
    b = mi.quantise(img, off, scale, 128)
    assert b.min() == 0 and b.max() == 127 and b.dtype == np.uint16
    bf = mi.quantise(img.astype(np.float32) / 7.0, *mi.quantisation(
        img.astype(np.float32) / 7.0, np.ones(img.shape, bool), 128), nbins=128)
    np.testing.assert_array_equal(b, bf)


@pytest.mark.parametrize("cost,alpha,weights", [("census", 0.3, (0.0, 1.0)),
                                                ("mi", 0.3, (1.0, 0.0)),
                                                ("mi_census", 0.3, (0.3, 0.7))])
def test_cost_weights(cost, alpha, weights):
    assert check_cost(cost, alpha) == pytest.approx(weights)


@pytest.mark.parametrize("alpha", [-0.1, 1.5])
def test_alpha_outside_unit_interval(alpha):
    with pytest.raises(InputError, match="alpha"):
        check_cost("mi_census", alpha)


def test_mixture_is_weighted_sum():
    rng = np.random.default_rng(6)
    left = rng.integers(0, 8, (3, 6)).astype(np.uint16)
    right = rng.integers(0, 8, (3, 6)).astype(np.uint16)
    cl, cr = census_transform(left, (3, 3)), census_transform(right, (3, 3))
    table = rng.integers(0, COST_SCALE, (8, 8)).astype(np.uint16)
    lut = hamming_lut(8, COST_SCALE)
    valid = np.ones(left.shape, bool)
    vols = []
    for wm, wc in [(1.0, 0.0), (0.0, 1.0), (0.25, 0.75)]:
        out = np.empty((3, 6, 3), np.uint16)
        rectified_cost_volume(cl, cr, left, right, valid, valid, 0, 3, lut, table, wm, wc, out)
        vols.append(out.astype(float))
    # Eq. 43 up to the rounding to integer cost units
    np.testing.assert_allclose(vols[2], 0.25 * vols[0] + 0.75 * vols[1], atol=0.5 + 1e-9)
