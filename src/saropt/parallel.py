"""Parallel loops as Python threads over serial, GIL-free numba kernels (issue 19).

A numba ``prange`` loop compiles slowly: numba's parfor passes and the gufunc they build
cost one to three CPU seconds per kernel on the first (cold) run, more than many kernels
run, and a 2-core machine gains little from them. The kernels here are serial
``@njit(nogil=True, cache=True, error_model=PARALLEL_BODY_ERRORS)`` functions that do a
range of the work; :func:`run_chunks` calls them on contiguous ranges from a pool of
``numba.get_num_threads()`` threads (what the rule scripts set with
``numba.set_num_threads``), so the work runs in parallel as it did, and every output
element is computed by the same arithmetic whatever the threads and ranges.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Final, Sequence

from saropt.streaming import sizes

#: error model of a kernel that was the body of a parallel loop: numba compiles a ``prange``
#: body with the "numpy" model (a division by zero gives inf or NaN, no exception), so the
#: serial kernel keeps it and returns what the loop did
PARALLEL_BODY_ERRORS: Final = "numpy"
CHUNKS_PER_THREAD = sizes.PARALLEL_CHUNKS_PER_THREAD  # saropt.streaming.sizes


def threads_now() -> int:
    """The thread count numba's parallel loops would use here (``numba.set_num_threads``)."""
    from numba import get_num_threads

    return max(int(get_num_threads()), 1)


def run_tasks(kernel: Callable[..., Any], tasks: Sequence[tuple], threads: int | None = None
              ) -> None:
    """``kernel(*task)`` for every task, on up to ``threads`` threads (default
    :func:`threads_now`); returns when all are done, raising the first task's error."""
    threads = threads_now() if threads is None else max(int(threads), 1)
    if threads == 1 or len(tasks) <= 1:
        for task in tasks:
            kernel(*task)
        return
    with ThreadPoolExecutor(min(threads, len(tasks))) as pool:
        for future in [pool.submit(kernel, *task) for task in tasks]:
            future.result()


def chunk_ranges(n: int, threads: int) -> list[tuple[int, int]]:
    """Contiguous half-open ranges covering ``range(n)``: :data:`CHUNKS_PER_THREAD` per
    thread (balance for uneven rows), one for a single thread."""
    parts = 1 if threads <= 1 else min(max(n, 1), threads * CHUNKS_PER_THREAD)
    step = -(-n // parts) if n > 0 else 0
    return [(a, min(a + step, n)) for a in range(0, n, step)] if step else []


def run_chunks(kernel: Callable[..., Any], n: int, *args: Any, threads: int | None = None
               ) -> None:
    """``kernel(*args, a, b)`` over :func:`chunk_ranges` of ``range(n)``, in parallel."""
    threads = threads_now() if threads is None else max(int(threads), 1)
    run_tasks(kernel, [(*args, a, b) for a, b in chunk_ranges(int(n), threads)], threads)
