"""Confidence measures of the summed cost curve (saropt.matching.confidence), against curves
whose values are written as the arithmetic that makes them."""

import numpy as np
import pytest

from saropt.matching.confidence import (
    AMBIGUITY_ETA_MAX,
    PKRN_HALF,
    combined_score,
    curve_measures,
    curve_measures_reference,
)

#: float32 arithmetic of the kernel against float64 by hand [-]
TOL = 1e-5


def _one(curve):
    t = np.asarray(curve, np.uint16)[None, None, :]
    return t, np.argmin(t, 2).astype(np.int32)


def test_pkrn_skips_the_winners_neighbours():
    # winner 100 at k=2; its neighbours 110 / 105 are excluded; second minimum 150 at k=5
    t, idx = _one([300, 110, 100, 105, 400, 150, 500])
    pkrn, _ = curve_measures(t, idx)
    assert pkrn[0, 0] == pytest.approx((150 - 100) / 100, abs=TOL)


def test_ambiguity_closed_form():
    # min 100, max 500: normalised values (0.5, 0.025, 0, 0.0125, 1, 0.125, 1)... by hand
    curve = [300, 110, 100, 105, 500, 150, 500]
    t, idx = _one(curve)
    _, amb = curve_measures(t, idx)
    sn = [(v - 100) / 400 for v in curve]
    expected = sum(max(0.0, 1 - s / AMBIGUITY_ETA_MAX) for s in sn) / len(curve)
    assert amb[0, 0] == pytest.approx(expected, abs=TOL)


def test_flat_curve_is_fully_ambiguous_and_has_no_peak():
    t, idx = _one([200] * 9)
    pkrn, amb = curve_measures(t, idx)
    assert pkrn[0, 0] == 0.0 and amb[0, 0] == 1.0


def test_kernel_equals_reference():
    rng = np.random.default_rng(3)
    t = rng.integers(0, 4000, (17, 23, 31)).astype(np.uint16)
    t[3, 4, :] = 77                              # a flat curve
    idx = np.argmin(t, 2).astype(np.int32)
    for a, b in zip(curve_measures(t, idx), curve_measures_reference(t, idx)):
        np.testing.assert_allclose(a, b, atol=TOL)


def test_score_ranks_wrong_matches_below_right_ones():
    # right matches: one clear minimum; wrong ones: a second, almost equal minimum far away
    rng = np.random.default_rng(0)
    n, d = 200, 41
    t = rng.integers(800, 1000, (1, n, d)).astype(np.uint16)
    truth = rng.integers(5, d - 5, n)
    right = np.arange(n) % 2 == 0
    for i in range(n):
        t[0, i, truth[i]] = 300
        if not right[i]:
            t[0, i, (truth[i] + 15) % d] = 295   # the winner is the wrong one
    idx = np.argmin(t, 2).astype(np.int32)
    pkrn, amb = curve_measures(t, idx)
    score = combined_score(pkrn, amb, np.zeros_like(pkrn), 1.0)[0]
    assert (idx[0] == truth)[right].all() and not (idx[0] == truth)[~right].any()
    assert score[right].min() > score[~right].max()


def test_score_is_the_pkrn_factor_with_the_shipped_weights():
    p = np.array([0.0, PKRN_HALF, 1.0], np.float32)
    s = combined_score(p, np.full(3, 0.7, np.float32), np.full(3, np.nan, np.float32), 1.0)
    np.testing.assert_allclose(s, p / (p + PKRN_HALF), atol=TOL)
    # with weights, each measure lowers the score where it is worse
    s2 = combined_score(p, np.array([0, 0.5, 0.5], np.float32), np.array([0, 0, 2], np.float32),
                        1.0, ambiguity_weight=1.0, lr_weight=1.0)
    np.testing.assert_allclose(s2, [0.0, 0.5 * 0.5, 1 / (1 + PKRN_HALF) * 0.5 * 0.0], atol=TOL)
