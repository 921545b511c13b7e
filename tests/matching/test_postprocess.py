"""WTA, quadratic subpixel, right-view disparity, left-right check, min-region filter."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.matching.postprocess import (lr_consistent, min_region_filter, right_wta,
                                         subpixel_quadratic, wta)
from saropt.matching.reference import lr_check_ref, right_wta_ref, subpixel_ref, wta_ref


def test_wta_by_hand():
    total = np.array([[[9, 3, 5, 3], [1, 2, 3, 4], [7, 7, 7, 6]]], np.uint16)
    idx, best = wta(total)
    assert idx.tolist() == [[1, 0, 3]]     # first minimum on ties
    assert best.tolist() == [[3, 1, 6]]


def test_subpixel_by_hand():
    total = np.array([[[10, 4, 6, 9], [3, 5, 8, 9], [9, 8, 6, 2]]], np.uint16)
    idx, _ = wta(total)
    sub = subpixel_quadratic(total, idx)
    # pixel 0: k = 1, S = 10, 4, 6: 1 + (10 - 6) / (2 (10 - 8 + 6)) = 1 + 4 / 16
    assert sub[0, 0] == pytest.approx(1 + 4 / 16)
    # pixels 1 and 2: minimum at the range ends, no refinement
    assert sub[0, 1] == 0.0 and sub[0, 2] == 3.0


def test_subpixel_recovers_a_parabola_vertex():
    ks = np.arange(7, dtype=float)
    vertex = 3.3
    total = np.rint(100 + 40 * (ks - vertex) ** 2).astype(np.uint16)[None, None, :]
    idx, _ = wta(total)
    sub = subpixel_quadratic(total, idx)
    # integer rounding of the costs moves the vertex by well under 0.01 px
    assert sub[0, 0] == pytest.approx(vertex, abs=0.01)


def test_subpixel_matches_reference():
    rng = np.random.default_rng(0)
    total = rng.integers(0, 500, (5, 6, 7)).astype(np.uint16)
    idx, _ = wta(total)
    np.testing.assert_array_equal(idx, wta_ref(total))
    np.testing.assert_allclose(subpixel_quadratic(total, idx), subpixel_ref(total, idx),
                               atol=1e-6)


def test_right_wta_by_hand():
    # 1 row, 3 columns, disparities 0 and 1; right x sees left x (d=0) and x+1 (d=1)
    total = np.array([[[5, 9], [7, 2], [1, 8]]], np.uint16)
    got = right_wta(total, 0)
    # x=0: S(0,0)=5 vs S(1,1)=2 -> 1; x=1: S(1,0)=7 vs S(2,1)=8 -> 0; x=2: only S(2,0) -> 0
    assert got.tolist() == [[1.0, 0.0, 0.0]]
    np.testing.assert_array_equal(got, right_wta_ref(total, 0))
    rng = np.random.default_rng(1)
    big = rng.integers(0, 100, (3, 8, 4)).astype(np.uint16)
    np.testing.assert_array_equal(right_wta(big, -1), right_wta_ref(big, -1))


def test_lr_check_by_hand():
    dl = np.array([[0.0, 1.0, 1.0, 2.0, np.nan]], np.float32)
    dr = np.array([[0.0, 0.0, 3.0, 2.0, 2.0]], np.float32)
    ok = lr_consistent(dl, dr, 1.0)
    # x=0: right 0 -> |0-0| ok; x=1: right 0 -> |1-0| = 1 ok; x=2: right 1 -> |1-0| ok;
    # x=3: right 1 -> |2-0| = 2 fails; x=4: NaN
    assert ok.tolist() == [[True, True, True, False, False]]
    np.testing.assert_array_equal(lr_consistent(dl, dr, 0.5), lr_check_ref(dl, dr, 0.5))


def test_min_region_filter():
    d = np.full((6, 6), 5.0, np.float32)
    d[2, 2] = 20.0                    # an isolated speckle
    d[0, 5] = np.nan
    out = min_region_filter(d, 4, 1.0)
    assert np.isnan(out[2, 2]) and np.isnan(out[0, 5])
    assert np.isfinite(out).sum() == 34
    assert np.isfinite(min_region_filter(d, 1, 1.0)[2, 2])
