"""The streaming layer's window geometry (saropt.streaming.windows): blocks and strips
partition the image, a halo grows a window clipped to it, alignment helpers."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.streaming import windows as W


@pytest.mark.parametrize("shape, block", [((7, 5), 3), ((1024, 1000), 256), ((3, 3), 8)])
def test_blocks_partition_the_image_row_major(shape, block):
    seen = np.zeros(shape, np.int64)
    starts = []
    for r0, r1, c0, c1 in W.blocks(shape, block):
        seen[r0:r1, c0:c1] += 1
        starts.append((r0, c0))
        assert 0 < r1 - r0 <= block and 0 < c1 - c0 <= block
    assert np.all(seen == 1)
    assert starts == sorted(starts)


def test_blocks_refuse_an_empty_block():
    with pytest.raises(InputError, match="block size"):
        list(W.blocks((4, 4), 0))


def test_strips_cover_the_rows_in_order():
    assert W.strips(10, 4) == [(0, 4), (4, 8), (8, 10)]
    assert W.strips(3, 0) == [(0, 1), (1, 2), (2, 3)]  # at least one row per strip
    assert W.strips(0, 4) == []


def test_grow_clips_to_the_image_and_takes_per_side_halos():
    assert W.grow((10, 20, 30, 40), 5, (100, 100)) == (5, 25, 25, 45)
    assert W.grow((2, 98, 0, 100), 5, (100, 100)) == (0, 100, 0, 100)
    assert W.grow((10, 20, 30, 40), (1, 2, 3, 4), (100, 100)) == (9, 22, 27, 44)


def test_alignment_and_slices():
    assert (W.round_up(0, 64), W.round_up(1, 64), W.round_up(64, 64)) == (0, 64, 64)
    assert (W.align_down(63, 64), W.align_down(64, 64), W.align_down(130, 64)) == (0, 64, 128)
    full = np.arange(100).reshape(10, 10)
    outer, inner = (2, 8, 1, 9), (3, 5, 4, 6)
    assert W.contains(outer, inner) and not W.contains(inner, outer)
    assert W.window_shape(outer) == (6, 8)
    np.testing.assert_array_equal(full[W.slices(outer)][W.slices_within(inner, outer)],
                                  full[W.slices(inner)])
