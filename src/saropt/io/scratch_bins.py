"""The one scratch-bin store: records binned on disk by ground block, one raw file per block.

Every streamed stage that gathers data by ground block without holding it writes here: the
evaluation's LiDAR and clouds (:class:`saropt.io.point_bins.PointBlockStore`, float64 rows
of x, y, z, ...), its per-block results (:class:`saropt.io.point_bins.BlockRows`) and the
DSM's cell heights (:class:`saropt.io.dsm_bins.DSMBlockBins`, (row, col, z) records).
:meth:`ScratchBins.append` sorts a chunk's records by block key (i, j), stably, so that a
block's records keep the order they were added in, and appends each block's run to the
block's file; :meth:`ScratchBins.load` reads one block back, :meth:`ScratchBins.read` a
row range of it. Raw files keep the values bit for bit. The folder is the caller's (a
temporary one, removed with the job); several stores share it by their ``prefix``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from saropt.errors import InputError

__all__ = ["Key", "ScratchBins"]

#: a ground block (i, j): i * size <= x < (i + 1) * size, j * size <= y < (j + 1) * size
Key = tuple[int, int]


class ScratchBins:
    """Records of ``dtype`` (``width`` values each; 1: one value or one structured record)
    in files ``{prefix}_{i}_{j}.{suffix}`` under ``folder``.

    Attributes
    ----------
    counts : (i, j) -> records in that block.
    count : records stored in all.
    """

    def __init__(self, folder: str | os.PathLike, *, prefix: str, suffix: str, dtype,
                 width: int = 1):
        self.folder = Path(folder)
        self.prefix, self.suffix = prefix, suffix
        self.dtype, self.width = np.dtype(dtype), int(width)
        self.counts: dict[Key, int] = {}
        self.count = 0

    def path(self, key: Key) -> Path:
        """The file of block ``key``."""
        return self.folder / f"{self.prefix}_{key[0]}_{key[1]}.{self.suffix}"

    def append(self, bi: np.ndarray, bj: np.ndarray, records: np.ndarray) -> list[tuple[Key, int]]:
        """Append ``records`` (n records) to the files of their blocks (``bi``, ``bj``: (n,)
        integer block keys); returns [(key, records appended)] in key order."""
        if len(records) == 0:
            return []
        order = np.lexsort((bj, bi))
        bi, bj, records = bi[order], bj[order], records[order]
        starts = np.flatnonzero(np.r_[True, (bi[1:] != bi[:-1]) | (bj[1:] != bj[:-1])])
        run = []
        for s, e in zip(starts, np.r_[starts[1:], len(records)]):
            key = (int(bi[s]), int(bj[s]))
            with open(self.path(key), "ab") as fh:
                np.ascontiguousarray(records[s:e]).tofile(fh)
            self.counts[key] = self.counts.get(key, 0) + int(e - s)
            run.append((key, int(e - s)))
        self.count += len(records)
        return run

    def write(self, key: Key, records: np.ndarray) -> None:
        """Write block ``key``'s records in one go (a block written once)."""
        np.ascontiguousarray(records).tofile(self.path(key))
        self.counts[key] = len(records)
        self.count += len(records)

    def load(self, key: Key) -> np.ndarray:
        """The records of block ``key`` in the order added (empty if it holds none)."""
        if key not in self.counts:
            return self._shaped(np.zeros(0, self.dtype))
        a = np.fromfile(self.path(key), dtype=self.dtype)
        if a.size != self.width * self.counts[key]:
            raise InputError(f"block file holds {a.size // self.width} points, expected "
                             f"{self.counts[key]}", path=self.path(key))
        return self._shaped(a)

    def read(self, key: Key, start: int, stop: int) -> np.ndarray:
        """Records ``start:stop`` of block ``key``."""
        n = stop - start
        a = np.fromfile(self.path(key), dtype=self.dtype, count=n * self.width,
                        offset=start * self.width * self.dtype.itemsize)
        if a.size != n * self.width:
            raise InputError(f"block {key} holds fewer than {stop} rows", path=self.path(key))
        return self._shaped(a)

    def _shaped(self, a: np.ndarray) -> np.ndarray:
        return a if self.width == 1 else a.reshape(-1, self.width)
