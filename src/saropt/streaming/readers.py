"""The reader protocols of the streaming layer, declared once, and their in-memory versions.

- A **window reader** (:class:`Reader`) gives any window of a 2-D raster:
  ``read(r0, r1, c0, c1)`` returns rows r0:r1 and columns c0:c1 (half-open, zero-based
  [px]; a :data:`saropt.streaming.windows.Window`) as a ``(r1 - r0, c1 - c0)`` array, and
  ``read.shape`` is the whole raster's (rows, cols). Implemented by
  :class:`saropt.io.raster_windows.WindowReader` (a raster band on disk, opened in a ``with``
  block) and :class:`ArrayReader` (an array in memory: tests, small inputs); used by the
  tie-point corners and windows (:mod:`saropt.adjustment.tiepoints`).
- A **chunked-values source** (:class:`ChunkedValues`) gives a 1-D float64 sequence by index
  range: ``src.read(start, stop)`` -> ``(stop - start,)`` and ``src.size``. Implemented by
  :class:`saropt.io.point_bins.RawColumn` (a column on disk) and :class:`ArrayValues`; read
  by :mod:`saropt.streaming.stats`.

The protocols are structural (``typing.Protocol``): an implementation need not inherit.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ArrayReader", "ArrayValues", "ChunkedValues", "Reader", "is_reader"]


@runtime_checkable
class Reader(Protocol):
    """``read(r0, r1, c0, c1)`` -> 2-D array of rows r0:r1, cols c0:c1; ``shape`` (rows, cols)."""

    shape: tuple[int, ...]

    def __call__(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray: ...


class ChunkedValues(Protocol):
    """``size`` float64 values, read by index range: ``read(start, stop)`` -> (stop - start,)."""

    size: int

    def read(self, start: int, stop: int) -> np.ndarray: ...


class ArrayReader:
    """A 2-D array seen as a :class:`Reader`: ``read(r0, r1, c0, c1)`` returns a
    contiguous copy."""

    def __init__(self, array):
        self.array = np.asarray(array)
        self.shape = self.array.shape[:2]

    def __call__(self, r0, r1, c0, c1):
        return np.ascontiguousarray(self.array[r0:r1, c0:c1])


class ArrayValues:
    """An in-memory (N,) array as a :class:`ChunkedValues` source (tests, small inputs)."""

    def __init__(self, values: np.ndarray):
        self.values = np.ascontiguousarray(values, dtype=np.float64)
        self.size = len(self.values)

    def read(self, start: int, stop: int) -> np.ndarray:
        return self.values[start:stop]


def is_reader(image) -> bool:
    """True for a window reader (a callable with a shape), False for an image array."""
    return callable(image) and hasattr(image, "shape") and not isinstance(image, np.ndarray)
