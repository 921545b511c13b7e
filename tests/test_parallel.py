"""saropt.parallel: thread-parallel loops over serial numba kernels give the serial result."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from saropt.parallel import PARALLEL_BODY_ERRORS, chunk_ranges, run_chunks, run_tasks


@njit(cache=False, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _inverse_rows(a, out, r0, r1):
    for r in range(r0, r1):
        for c in range(a.shape[1]):
            out[r, c] = 1.0 / a[r, c]


@pytest.mark.parametrize("n, threads", [(0, 2), (1, 2), (7, 1), (7, 2), (100, 3), (5, 16)])
def test_chunk_ranges_cover_the_range_once_in_order(n, threads):
    ranges = chunk_ranges(n, threads)
    covered = [i for a, b in ranges for i in range(a, b)]
    assert covered == list(range(n))
    assert all(b > a for a, b in ranges)
    assert len(ranges) <= max(threads * 4, 1)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_run_chunks_equals_the_serial_loop_for_any_thread_count(threads):
    a = np.random.default_rng(0).uniform(-1, 1, (37, 11))
    a[3, 4] = 0.0  # the body's numpy error model: inf, not ZeroDivisionError
    with np.errstate(divide="ignore"):
        ref = 1.0 / a
    out = np.empty_like(a)
    run_chunks(_inverse_rows, a.shape[0], a, out, threads=threads)
    assert np.array_equal(out, ref)
    assert np.isinf(out[3, 4])


def test_run_tasks_raises_the_error_of_a_task():
    def task(x):
        if x == 2:
            raise ValueError("task 2")

    with pytest.raises(ValueError, match="task 2"):
        run_tasks(task, [(0,), (1,), (2,), (3,)], threads=2)
