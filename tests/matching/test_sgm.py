"""SGM aggregation: hand-computed path recursions (in the style of CNES/Pandora's
tests/test_aggregation.py) and the numba kernels against the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.matching.reference import aggregate_path_ref, aggregate_ref
from saropt.matching.sgm import PATHS_8, PATHS_16, aggregate_direction, aggregate_paths

P1, P2 = 1, 4
#: one scan line of 3 pixels x 3 hypotheses
LINE = np.array([[1, 5, 9], [4, 2, 6], [7, 3, 1]], np.uint16)


def _line_forward():
    """L along the line in its own order, written out as Eq. 13's arithmetic."""
    l0 = [1, 5, 9]                                   # path start: L = C, min 1
    l1 = [4 + min(1, 5 + P1, 1 + P2) - 1,            # 4 + 1 - 1 = 4
          2 + min(5, 1 + P1, 9 + P1, 1 + P2) - 1,    # 2 + 2 - 1 = 3
          6 + min(9, 5 + P1, 1 + P2) - 1]            # 6 + 5 - 1 = 10
    m1 = min(l1)                                     # 3
    l2 = [7 + min(l1[0], l1[1] + P1, m1 + P2) - m1,             # 7 + 4 - 3 = 8
          3 + min(l1[1], l1[0] + P1, l1[2] + P1, m1 + P2) - m1,  # 3 + 3 - 3 = 3
          1 + min(l1[2], l1[1] + P1, m1 + P2) - m1]             # 1 + 4 - 3 = 2
    return np.array([l0, l1, l2])


def _line_backward():
    """The same line walked from its end: start at pixel 2."""
    l2 = [7, 3, 1]                                   # min 1
    l1 = [4 + min(7, 3 + P1, 1 + P2) - 1,            # 4 + 4 - 1 = 7
          2 + min(3, 7 + P1, 1 + P1, 1 + P2) - 1,    # 2 + 2 - 1 = 3
          6 + min(1, 3 + P1) - 1]                    # 6 + 1 - 1 = 6
    m1 = min(l1)                                     # 3
    l0 = [1 + min(l1[0], l1[1] + P1, m1 + P2) - m1,             # 1 + 4 - 3 = 2
          5 + min(l1[1], l1[0] + P1, l1[2] + P1, m1 + P2) - m1,  # 5 + 3 - 3 = 5
          9 + min(l1[2], l1[1] + P1, m1 + P2) - m1]             # 9 + 4 - 3 = 10
    return np.array([l0, l1, l2])


def test_hand_line_values():
    assert _line_forward().tolist() == [[1, 5, 9], [4, 3, 10], [8, 3, 2]]
    assert _line_backward().tolist() == [[2, 5, 10], [7, 3, 6], [7, 3, 1]]


@pytest.mark.parametrize("direction", [(0, 1), (0, -1), (1, 0), (-1, 0)])
def test_straight_paths_by_hand(direction):
    dy, dx = direction
    if dy == 0:
        cost = LINE[None, :, :]                      # (1, 3, 3): a row
    else:
        cost = LINE[:, None, :]                      # (3, 1, 3): a column
    expected = _line_forward() if (dy + dx) > 0 else _line_backward()
    got = aggregate_direction(cost, direction, P1, P2)
    assert got.reshape(3, 3).tolist() == expected.tolist()
    ref = aggregate_path_ref(cost, direction, P1, P2)
    assert ref.reshape(3, 3).tolist() == expected.tolist()


@pytest.mark.parametrize("direction", [(1, 1), (1, -1), (-1, 1), (-1, -1)])
def test_diagonal_paths_by_hand(direction):
    """The line laid on a diagonal of a 3 x 3 image; every other pixel starts its own path
    (its predecessor is outside) or continues from a pixel off the diagonal."""
    dy, dx = direction
    cost = np.full((3, 3, 3), 0, np.uint16)
    # the diagonal walked by this direction, in walking order
    rows = [0, 1, 2] if dy > 0 else [2, 1, 0]
    cols = [0, 1, 2] if dx > 0 else [2, 1, 0]
    for i in range(3):
        cost[rows[i], cols[i]] = LINE[i]
    got = aggregate_direction(cost, direction, P1, P2)
    expected = _line_forward()
    for i in range(3):
        assert got[rows[i], cols[i]].tolist() == expected[i].tolist()


@pytest.mark.parametrize("direction", [(1, 2), (2, 1), (-1, -2), (-2, 1)])
def test_knight_paths_by_hand(direction):
    dy, dx = direction
    h, w = 1 + 2 * abs(dy), 1 + 2 * abs(dx)
    cost = np.zeros((h, w, 3), np.uint16)
    r0 = 0 if dy > 0 else h - 1
    c0 = 0 if dx > 0 else w - 1
    for i in range(3):
        cost[r0 + i * dy, c0 + i * dx] = LINE[i]
    got = aggregate_direction(cost, direction, P1, P2)
    expected = _line_forward()
    for i in range(3):
        assert got[r0 + i * dy, c0 + i * dx].tolist() == expected[i].tolist()


@pytest.mark.parametrize("paths,dirs", [(8, PATHS_8), (16, PATHS_16)])
def test_kernel_matches_reference_random(paths, dirs):
    rng = np.random.default_rng(7)
    cost = rng.integers(0, 60, (6, 7, 5)).astype(np.uint16)
    got = aggregate_paths(cost, 5, 20, paths=paths)
    ref = aggregate_ref(cost, 5, 20, dirs)
    np.testing.assert_array_equal(got, ref)


def test_adaptive_p2_matches_reference():
    rng = np.random.default_rng(3)
    cost = rng.integers(0, 60, (5, 6, 4)).astype(np.uint16)
    guide = rng.uniform(0, 40, (5, 6)).astype(np.float32)
    p1, p2 = 3, 30

    def p2_of(r, c, rp, cp):
        diff = abs(float(guide[r, c]) - float(guide[rp, cp]))
        return p2 if diff <= 1.0 else max(int(np.int32(p2 / diff)), p1)

    got = aggregate_paths(cost, p1, p2, paths=8, guide=guide)
    np.testing.assert_array_equal(got, aggregate_ref(cost, p1, p2, PATHS_8, p2_of))
    # a strong edge lowers the penalty: the result differs from the constant-P2 sum
    assert not np.array_equal(got, aggregate_paths(cost, p1, p2, paths=8))


def test_single_hypothesis_volume():
    cost = np.arange(12, dtype=np.uint16).reshape(3, 4, 1)
    got = aggregate_paths(cost, 2, 8)
    np.testing.assert_array_equal(got[..., 0], 8 * cost[..., 0])


def test_bad_arguments():
    cost = np.zeros((3, 3, 2), np.uint16)
    with pytest.raises(InputError, match="paths"):
        aggregate_paths(cost, 1, 2, paths=4)
    with pytest.raises(InputError, match="P1 <= P2"):
        aggregate_paths(cost, 5, 2)
    with pytest.raises(InputError, match="uint16"):
        aggregate_paths(cost.astype(np.float32), 1, 2)
    big = np.full((2, 2, 2), 4000, np.uint16)
    with pytest.raises(InputError, match="overflows"):
        aggregate_paths(big, 10, 100, paths=16)


def test_workspace_reuse_gives_identical_results():
    from saropt.matching import match_rectified
    from saropt.matching.sgm import Workspace

    rng = np.random.default_rng(11)
    cost = rng.integers(0, 60, (6, 7, 5)).astype(np.uint16)
    out = np.full(cost.shape, 123, np.uint16)          # stale content must not leak
    np.testing.assert_array_equal(aggregate_paths(cost, 5, 20, out=out),
                                  aggregate_paths(cost, 5, 20))
    with pytest.raises(InputError, match="out must be"):
        aggregate_paths(cost, 5, 20, out=np.empty((6, 7, 4), np.uint16))
    left = rng.random((20, 30))
    right = np.roll(left, -2, axis=1)
    ws = Workspace()
    first = match_rectified(left, right, 0, 5, workspace=ws)
    again = match_rectified(left, right, 0, 5, workspace=ws)
    np.testing.assert_array_equal(first, match_rectified(left, right, 0, 5))
    np.testing.assert_array_equal(again, first)
