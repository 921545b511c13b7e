"""Cost-volume box filter (saropt.matching.cost_filter): kernel against the reference and a
hand-computed case."""

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.matching.cost_filter import box_filter_costs, box_filter_reference


def test_hand_computed_3x3():
    c = np.zeros((3, 3, 1), np.uint16)
    c[1, 1, 0] = 90
    out = box_filter_costs(c.copy(), 3)
    # centre: 90 / 9 = 10; corner: its window holds 4 pixels, 90 / 4 = 22.5 -> 23 (rounded
    # half up); edge middle: 6 pixels, 90 / 6 = 15. Row pass first: row 1 becomes
    # (45, 30, 45), (90/2=45, 90/3=30); then columns: (45 / 2 = 22.5 -> 23; 30 / 3 = 10)
    assert out[1, 1, 0] == 10
    assert out[0, 0, 0] == 23
    assert out[0, 1, 0] == 15


@pytest.mark.parametrize("size", [3, 5, 9, 21, 41])
def test_kernel_equals_reference(size):
    rng = np.random.default_rng(size)
    c = rng.integers(0, 1025, (29, 37, 11)).astype(np.uint16)
    np.testing.assert_array_equal(box_filter_costs(c.copy(), size), box_filter_reference(c, size))


def test_off_and_bad_sizes():
    c = np.arange(24, dtype=np.uint16).reshape(2, 3, 4)
    np.testing.assert_array_equal(box_filter_costs(c.copy(), 0), c)
    np.testing.assert_array_equal(box_filter_costs(c.copy(), 1), c)
    with pytest.raises(InputError, match="odd"):
        box_filter_costs(c.copy(), 4)


def test_a_constant_volume_stays_constant():
    c = np.full((10, 12, 5), 512, np.uint16)
    np.testing.assert_array_equal(box_filter_costs(c.copy(), 7), c)
