"""A large point cloud binned on disk into square ground blocks, read back by the box.

The blockwise evaluation (:mod:`saropt.evaluate_blocks`) never holds the whole reference
LiDAR: one pass over the file (:func:`saropt.io.las.read_point_chunks`) appends each chunk's
points to one raw float64 file per block of ``block_size_m`` x ``block_size_m`` (block
(i, j) holds i * size <= x < (i + 1) * size, j * size <= y < (j + 1) * size), and
:meth:`PointBlockStore.load_box` reads back the points of a box from the few blocks it
touches. Raw float64 keeps the values bit for bit; the folder is the caller's (a temporary
one, removed with the job).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from saropt.errors import InputError

log = logging.getLogger(__name__)

#: bytes per stored point: x, y, z as float64
POINT_BYTES = 24


class PointBlockStore:
    """Points binned into per-block files under ``folder``.

    Parameters
    ----------
    folder : an existing, empty folder owned by the caller.
    block_size_m : side of the square blocks [m], in the points' CRS.

    Attributes
    ----------
    count : points stored.
    mins, maxs : (3,) exact minimum and maximum of x, y, z over the stored points [m]
        (+inf / -inf while empty).
    counts : (i, j) -> points in that block.
    """

    def __init__(self, folder: str | os.PathLike, block_size_m: float):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise InputError("block folder does not exist", path=self.folder)
        if not block_size_m > 0:
            raise InputError(f"block size must be > 0 m, got {block_size_m}",
                             field="block_size_m")
        self.block_size_m = float(block_size_m)
        self.count = 0
        self.mins = np.full(3, np.inf)
        self.maxs = np.full(3, -np.inf)
        self.counts: dict[tuple[int, int], int] = {}

    def _file(self, key: tuple[int, int]) -> Path:
        return self.folder / f"block_{key[0]}_{key[1]}.f8"

    def add(self, xyz: np.ndarray) -> None:
        """Append (n, 3) float64 points to their blocks' files."""
        a = np.asarray(xyz, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"expected an (N, 3) array of x, y, z, got shape {a.shape}",
                             field="xyz")
        if len(a) == 0:
            return
        if not np.all(np.isfinite(a)):
            raise InputError("non-finite coordinates", field="xyz")
        ij = np.floor(a[:, :2] / self.block_size_m).astype(np.int64)
        order = np.lexsort((ij[:, 1], ij[:, 0]))
        a, ij = a[order], ij[order]
        starts = np.flatnonzero(np.r_[True, np.any(ij[1:] != ij[:-1], axis=1)])
        ends = np.r_[starts[1:], len(a)]
        for s, e in zip(starts, ends):
            key = (int(ij[s, 0]), int(ij[s, 1]))
            with open(self._file(key), "ab") as fh:
                np.ascontiguousarray(a[s:e]).tofile(fh)
            self.counts[key] = self.counts.get(key, 0) + int(e - s)
        self.count += len(a)
        self.mins = np.minimum(self.mins, a.min(axis=0))
        self.maxs = np.maximum(self.maxs, a.max(axis=0))

    def load(self, key: tuple[int, int]) -> np.ndarray:
        """(n, 3) points of block ``key`` (empty if it holds none)."""
        if key not in self.counts:
            return np.zeros((0, 3))
        a = np.fromfile(self._file(key), dtype=np.float64)
        if a.size != 3 * self.counts[key]:
            raise InputError(f"block file holds {a.size // 3} points, expected "
                             f"{self.counts[key]}", path=self._file(key))
        return a.reshape(-1, 3)

    def load_box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        """(n, 3) stored points with x0 <= x <= x1 and y0 <= y <= y1 [m].

        Reads the blocks the box touches one by one, keeping only each one's points inside
        the box, so the memory is that of the box plus one block.
        """
        size = self.block_size_m
        i0, i1 = int(np.floor(x0 / size)), int(np.floor(x1 / size))
        j0, j1 = int(np.floor(y0 / size)), int(np.floor(y1 / size))
        if (i1 - i0 + 1) * (j1 - j0 + 1) <= len(self.counts):
            keys = [(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)
                    if (i, j) in self.counts]
        else:  # a box larger than the stored area: only the blocks that exist
            keys = [k for k in sorted(self.counts) if i0 <= k[0] <= i1 and j0 <= k[1] <= j1]
        parts = []
        for key in keys:
            a = self.load(key)
            keep = (a[:, 0] >= x0) & (a[:, 0] <= x1) & (a[:, 1] >= y0) & (a[:, 1] <= y1)
            parts.append(a[keep])
        return np.concatenate(parts) if parts else np.zeros((0, 3))

    def nbytes(self) -> int:
        """Bytes the block files take on disk."""
        return POINT_BYTES * self.count
