"""Image windows, blocks and strips: one geometry for every stage that works by parts.

A *window* is ``(r0, r1, c0, c1)``: rows r0:r1 and columns c0:c1, half-open, zero-based
[px] (row, col at pixel centres, the RPC LINE/SAMP convention). The image (or grid) is cut
into **cores** that partition it exactly (:func:`blocks`, :func:`strips`); a core is
computed on a **window grown by a halo** (:func:`grow`), clipped to the image, whose start
may be aligned to a multiple of some pixels (SIMD lanes, hierarchy levels) with
:func:`align_down` / :func:`round_up`; the core is then cut out of the result
(:func:`slices_within`).
"""

from __future__ import annotations

from typing import Iterator, Sequence

from saropt.errors import InputError

#: (r0, r1, c0, c1): rows r0:r1, columns c0:c1, half-open [px]
Window = tuple[int, int, int, int]

__all__ = ["Window", "align_down", "blocks", "contains", "grow", "round_up", "slices",
           "slices_within", "strips", "window_shape"]


def round_up(value: int, multiple: int) -> int:
    """The smallest multiple of ``multiple`` that is >= ``value`` (``value`` >= 0)."""
    return -(-int(value) // int(multiple)) * int(multiple)


def align_down(value: int, multiple: int) -> int:
    """The largest multiple of ``multiple`` that is <= ``value``."""
    return int(value) // int(multiple) * int(multiple)


def strips(n_rows: int, rows_per_strip: int) -> list[tuple[int, int]]:
    """Half-open row ranges ``(r0, r1)`` of at most ``rows_per_strip`` rows (at least one)
    covering ``0 .. n_rows`` top to bottom."""
    n, step = int(n_rows), max(int(rows_per_strip), 1)
    return [(r0, min(r0 + step, n)) for r0 in range(0, n, step)]


def blocks(shape: Sequence[int], block_px: int) -> Iterator[Window]:
    """Square blocks of ``block_px`` (the last row and column of blocks may be smaller)
    tiling an image of ``shape`` (rows, cols), row-major."""
    if int(block_px) < 1:
        raise InputError(f"block size must be >= 1 px, got {block_px}", field="block_px")
    h, w, step = int(shape[0]), int(shape[1]), int(block_px)
    for r0 in range(0, h, step):
        for c0 in range(0, w, step):
            yield r0, min(r0 + step, h), c0, min(c0 + step, w)


def grow(window: Sequence[int], halo: int | tuple[int, int, int, int], shape: Sequence[int]
         ) -> Window:
    """``window`` grown by ``halo`` pixels on every side (or by (top, bottom, left, right)),
    clipped to an image of ``shape`` (rows, cols)."""
    r0, r1, c0, c1 = (int(v) for v in window)
    top, bottom, left, right = (halo,) * 4 if isinstance(halo, int) else halo
    return (max(r0 - top, 0), min(r1 + bottom, int(shape[0])),
            max(c0 - left, 0), min(c1 + right, int(shape[1])))


def window_shape(window: Sequence[int]) -> tuple[int, int]:
    """(rows, cols) of a window [px]."""
    r0, r1, c0, c1 = window
    return (r1 - r0, c1 - c0)


def slices(window: Sequence[int]) -> tuple[slice, slice]:
    """Slices selecting ``window`` in a full-image array."""
    r0, r1, c0, c1 = window
    return slice(r0, r1), slice(c0, c1)


def slices_within(inner: Sequence[int], outer: Sequence[int]) -> tuple[slice, slice]:
    """Slices selecting ``inner`` in an array of the ``outer`` window (which contains it)."""
    r0, r1, c0, c1 = inner
    o0, _, q0, _ = outer
    return slice(r0 - o0, r1 - o0), slice(c0 - q0, c1 - q0)


def contains(outer: Sequence[int], inner: Sequence[int]) -> bool:
    """Whether window ``outer`` contains window ``inner``."""
    return (outer[0] <= inner[0] and inner[1] <= outer[1] and outer[2] <= inner[2]
            and inner[3] <= outer[3])
