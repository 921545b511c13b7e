"""The filled DSM (issue 17 item 2): measured cells kept, gaps by inverse distance written
as the arithmetic that makes them, the fallback beyond the fill distance, point counts."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.reconstruction.fill import (
    SOURCE_FALLBACK,
    SOURCE_INTERPOLATED,
    SOURCE_MEASURED,
    SOURCE_NONE,
    cell_counts,
    fill_dsm,
)

#: FFT convolution against the hand-made weighted mean: rounding only [m]
FILL_TOL_M = 1e-9


def test_inverse_distance_fill_by_hand():
    dsm = np.full((1, 12), np.nan)
    dsm[0, 0], dsm[0, 4] = 10.0, 20.0
    fb = np.full((1, 12), 500.0)
    filled, source = fill_dsm(dsm, resolution_m=1.0, max_distance_m=3.0, fallback=fb)
    # cell 1: distances 1 and 3 -> weights 1 and 1/9
    assert filled[0, 1] == pytest.approx((10 + 20 / 9) / (1 + 1 / 9), abs=FILL_TOL_M)
    # cell 2: distances 2 and 2 -> the mean
    assert filled[0, 2] == pytest.approx(15.0, abs=FILL_TOL_M)
    # cell 6: only cell 4 within 3 m
    assert filled[0, 6] == pytest.approx(20.0, abs=FILL_TOL_M)
    assert filled[0, 0] == 10.0 and filled[0, 4] == 20.0  # measured cells kept
    # cells 8.. are more than 3 m from any measured cell: the fallback
    np.testing.assert_array_equal(filled[0, 8:], 500.0)
    assert list(source[0]) == [SOURCE_MEASURED, *[SOURCE_INTERPOLATED] * 3, SOURCE_MEASURED,
                               *[SOURCE_INTERPOLATED] * 3, *[SOURCE_FALLBACK] * 4]


def test_fill_distance_is_in_metres_and_nothing_without_a_fallback():
    dsm = np.full((5, 5), np.nan)
    dsm[2, 2] = 1.0
    filled, source = fill_dsm(dsm, resolution_m=2.0, max_distance_m=2.9)  # 1.45 cells
    assert np.sum(source == SOURCE_INTERPOLATED) == 8  # the 8 neighbours (<= 1.414 cells)
    assert np.isnan(filled[0, 0]) and source[0, 0] == SOURCE_NONE
    with pytest.raises(InputError, match="fallback"):
        fill_dsm(dsm, resolution_m=1.0, max_distance_m=1.0, fallback=np.zeros((2, 2)))


def test_cell_counts():
    counts = cell_counts(np.array([0, 0, 1, 5, -1]), np.array([0, 0, 2, 0, 0]), (2, 3))
    np.testing.assert_array_equal(counts, [[2, 0, 0], [0, 0, 1]])
