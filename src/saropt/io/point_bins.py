"""A large point cloud binned on disk into square ground blocks, read back by the box.

The blockwise evaluation (:mod:`saropt.evaluation.blocks`) never holds the whole reference
LiDAR: one pass over the file (:func:`saropt.io.las.read_point_chunks`) appends each chunk's
points to one raw float64 file per block of ``block_size_m`` x ``block_size_m`` (block
(i, j) holds i * size <= x < (i + 1) * size, j * size <= y < (j + 1) * size), and
:meth:`PointBlockStore.load_box` reads back the points of a box from the few blocks it
touches. Raw float64 keeps the values bit for bit; the folder is the caller's (a temporary
one, removed with the job).

The reconstructed clouds are binned the same way, with more columns per point (SRTM height,
the point's index in the file), and each ``add`` call (one chunk of the file) is recorded in
``runs``, so that per-block results (:class:`BlockRows`) can be put back in the file's order
chunk by chunk (:func:`rows_in_input_order`). :class:`RawColumn` is an append-only array
file read back by index range, and :func:`write_npz` streams such columns into a
``np.savez_compressed`` archive without holding them. The block files are kept by the one
scratch-bin store, :class:`saropt.io.scratch_bins.ScratchBins`.
"""

from __future__ import annotations

import json
import logging
import os
import zipfile
from collections import defaultdict
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.scratch_bins import ScratchBins

log = logging.getLogger(__name__)

#: bytes per stored value (float64) and per stored x, y, z point
VALUE_BYTES = 8
POINT_BYTES = 3 * VALUE_BYTES
NPZ_WRITE_ROWS = sizes.NPZ_WRITE_ROWS  # saropt.streaming.sizes
#: name ending and format tag of a store's index file (PointBlockStore.save_index)
INDEX_SUFFIX = ".index.json"
INDEX_FORMAT = "saropt-point-blocks-1"


class PointBlockStore:
    """Points binned into per-block files under ``folder``.

    Parameters
    ----------
    folder : an existing, empty folder owned by the caller.
    block_size_m : side of the square blocks [m], in the points' CRS.
    columns : float64 values per point: x, y, z first, then any others (e.g. a height, an
        index), kept with the point bit for bit.
    prefix : file name prefix, so that several stores can share a folder.

    Attributes
    ----------
    count : points stored.
    mins, maxs : (3,) exact minimum and maximum of x, y, z over the stored points [m]
        (+inf / -inf while empty).
    counts : (i, j) -> points in that block.
    runs : per ``add`` call, in order, the [(key, points)] it appended to each block.
    """

    def __init__(self, folder: str | os.PathLike, block_size_m: float, columns: int = 3,
                 prefix: str = "block"):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise InputError("block folder does not exist", path=self.folder)
        if not block_size_m > 0:
            raise InputError(f"block size must be > 0 m, got {block_size_m}",
                             field="block_size_m")
        if columns < 3:
            raise InputError(f"a point needs x, y, z: columns must be >= 3, got {columns}",
                             field="columns")
        self.block_size_m = float(block_size_m)
        self.columns = int(columns)
        self.prefix = prefix
        self._bins = ScratchBins(self.folder, prefix=prefix, suffix="f8", dtype=np.float64,
                                 width=self.columns)
        self.counts = self._bins.counts
        self.mins = np.full(3, np.inf)
        self.maxs = np.full(3, -np.inf)
        self.runs: list[list[tuple[tuple[int, int], int]]] = []

    @property
    def count(self) -> int:
        """Points stored."""
        return self._bins.count

    def add(self, xyz: np.ndarray) -> None:
        """Append (n, columns) float64 points (x, y, z, ...) to their blocks' files."""
        a = np.asarray(xyz, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.columns:
            raise InputError(f"expected an (N, {self.columns}) array of x, y, z"
                             f"{', ...' if self.columns > 3 else ''}, got shape {a.shape}",
                             field="xyz")
        if len(a) == 0:
            self.runs.append([])
            return
        if not np.all(np.isfinite(a[:, :3])):
            raise InputError("non-finite coordinates", field="xyz")
        ij = np.floor(a[:, :2] / self.block_size_m).astype(np.int64)
        self.runs.append(self._bins.append(ij[:, 0], ij[:, 1], a))
        self.mins = np.minimum(self.mins, a[:, :3].min(axis=0))
        self.maxs = np.maximum(self.maxs, a[:, :3].max(axis=0))

    def load(self, key: tuple[int, int]) -> np.ndarray:
        """(n, columns) points of block ``key``, in the order added (empty if it holds none)."""
        return self._bins.load(key)

    def load_box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        """(n, columns) stored points with x0 <= x <= x1 and y0 <= y <= y1 [m].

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
        return np.concatenate(parts) if parts else np.zeros((0, self.columns))

    def nbytes(self) -> int:
        """Bytes the block files take on disk."""
        return VALUE_BYTES * self.columns * self.count

    def index_path(self) -> Path:
        """The index file :meth:`save_index` writes beside the block files."""
        return self.folder / f"{self.prefix}{INDEX_SUFFIX}"

    def save_index(self, meta: Mapping) -> Path:
        """Write the store's index (block size, columns, per-block counts, bounds) and
        ``meta`` (JSON values, e.g. the points' CRS) beside the block files, so that
        :meth:`open` reads the store back in another process."""
        index = {"format": INDEX_FORMAT, "block_size_m": self.block_size_m,
                 "columns": self.columns, "count": self.count,
                 "counts": [[i, j, n] for (i, j), n in sorted(self.counts.items())],
                 "mins": self.mins.tolist(), "maxs": self.maxs.tolist(), "meta": dict(meta)}
        path = self.index_path()
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(json.dumps(index, allow_nan=True) + "\n")
        os.replace(tmp, path)
        return path

    @classmethod
    def open(cls, folder: str | os.PathLike, prefix: str = "block") -> tuple["PointBlockStore", dict]:
        """(store, meta) of a store another process wrote and indexed (:meth:`save_index`),
        read-only. Every block file's size is checked against the index."""
        path = Path(folder) / f"{prefix}{INDEX_SUFFIX}"
        try:
            index = json.loads(path.read_text())
            if index.get("format") != INDEX_FORMAT:
                raise InputError(f"expected format {INDEX_FORMAT!r}, got {index.get('format')!r}",
                                 path=path, field="format")
            store = cls(folder, index["block_size_m"], index["columns"], prefix=prefix)
            for i, j, n in index["counts"]:
                store.counts[(int(i), int(j))] = int(n)
            store._bins.count = int(index["count"])
            store.mins, store.maxs = np.asarray(index["mins"], float), np.asarray(index["maxs"], float)
            meta = dict(index["meta"])
        except OSError as exc:
            raise InputError(f"block store index cannot be read ({exc.strerror})", path=path) from exc
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"malformed block store index ({type(exc).__name__}: {exc})",
                             path=path) from exc
        if sum(store.counts.values()) != store.count:
            raise InputError(f"block counts sum to {sum(store.counts.values())}, index says "
                             f"{store.count}", path=path, field="count")
        row = VALUE_BYTES * store.columns
        for key, n in store.counts.items():
            block = store._bins.path(key)
            size = block.stat().st_size if block.is_file() else -1
            if size != n * row:
                raise InputError(f"block file has {size} bytes, the index says {n} points of "
                                 f"{row} bytes", path=block)
        return store, meta


class RawColumn:
    """An append-only raw array file of ``dtype`` rows (``width`` values each; 1: scalars).

    ``size`` rows written so far; ``read(start, stop)`` gives rows start..stop-1 as an
    (n,) or (n, width) array. With float64 scalars it is a
    :class:`saropt.streaming.readers.ChunkedValues` source.
    """

    def __init__(self, path: str | os.PathLike, dtype=np.float64, width: int = 1):
        self.path = Path(path)
        if self.path.exists():
            raise InputError("column file exists already", path=self.path)
        self.path.touch()
        self.dtype = np.dtype(dtype)
        self.width = int(width)
        self.size = 0

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.size,) if self.width == 1 else (self.size, self.width)

    def append(self, values: np.ndarray) -> None:
        a = np.ascontiguousarray(values, dtype=self.dtype)
        if a.shape[1:] != self.shape[1:]:
            raise InputError(f"expected rows of shape {self.shape[1:]}, got {a.shape[1:]}",
                             path=self.path)
        with open(self.path, "ab") as fh:
            a.tofile(fh)
        self.size += len(a)

    def read(self, start: int, stop: int) -> np.ndarray:
        start, stop = max(int(start), 0), min(int(stop), self.size)
        n = max(stop - start, 0)
        a = np.fromfile(self.path, dtype=self.dtype, count=n * self.width,
                        offset=start * self.width * self.dtype.itemsize)
        return a if self.width == 1 else a.reshape(n, self.width)


class BlockRows:
    """Per-block rows of ``width`` float64 values (e.g. one block's results), written once per
    block and read back by row range, in files ``{prefix}_{i}_{j}.f8`` under ``folder``."""

    def __init__(self, folder: str | os.PathLike, width: int, prefix: str):
        self.folder = Path(folder)
        self.width = int(width)
        self.prefix = prefix
        self._bins = ScratchBins(self.folder, prefix=prefix, suffix="f8", dtype=np.float64,
                                 width=self.width)
        self.counts = self._bins.counts

    def write(self, key: tuple[int, int], rows: np.ndarray) -> None:
        a = np.ascontiguousarray(rows, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.width or key in self.counts:
            raise InputError(f"block {key}: expected one (n, {self.width}) write, got shape "
                             f"{a.shape}", path=self._bins.path(key))
        self._bins.write(key, a)

    def read(self, key: tuple[int, int], start: int, stop: int) -> np.ndarray:
        return self._bins.read(key, start, stop)


def rows_in_input_order(store: PointBlockStore, rows: BlockRows,
                        index_column: int = 0) -> Iterator[tuple[int, np.ndarray]]:
    """(start, (n, width) rows) of each ``store.add`` chunk in turn, in the added order.

    ``rows`` holds, for every block of ``store``, one row per stored point in the block's
    order, whose ``index_column`` is the point's index in the added order (0-based); each
    chunk's rows are gathered from the blocks it went to and put back by that index.
    """
    offsets: dict[tuple[int, int], int] = defaultdict(int)
    start = 0
    for run in store.runs:
        n = sum(c for _, c in run)
        out = np.full((n, rows.width), np.nan)
        for key, c in run:
            part = rows.read(key, offsets[key], offsets[key] + c)
            offsets[key] += c
            pos = part[:, index_column].astype(np.int64) - start
            if len(pos) and not (0 <= pos.min() and pos.max() < n):
                raise InputError(f"block {key} rows do not cover the points {start}.."
                                 f"{start + n - 1}", path=rows.folder)
            out[pos] = part
        if not np.array_equal(out[:, index_column], np.arange(start, start + n)):
            raise InputError(f"block rows do not cover the points {start}..{start + n - 1}",
                             path=rows.folder)
        yield start, out
        start += n


def write_npz(fh, members: Mapping[str, np.ndarray | RawColumn]) -> None:
    """``np.savez_compressed(fh, **members)``, streaming each :class:`RawColumn` member.

    The same archive layout as numpy's (ZIP_DEFLATED, zip64 members, a version 1.0 .npy
    header per member): ``np.load`` gives the same arrays. A column is read and written
    NPZ_WRITE_ROWS rows at a time.
    """
    fmt = np.lib.format
    with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_DEFLATED,
                         allowZip64=True) as zf:
        for name, value in members.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as fid:
                if not isinstance(value, RawColumn):
                    fmt.write_array(fid, np.asanyarray(value), allow_pickle=False)
                    continue
                fmt.write_array_header_1_0(fid, {"descr": fmt.dtype_to_descr(value.dtype),
                                                 "fortran_order": False,
                                                 "shape": value.shape})
                for s in range(0, value.size, NPZ_WRITE_ROWS):
                    fid.write(value.read(s, s + NPZ_WRITE_ROWS).tobytes())


class ScratchFolder:
    """Named block stores, block rows and columns in one caller-owned folder (a temporary
    one): what the streamed evaluation keeps on disk instead of in memory."""

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise InputError("scratch folder does not exist", path=self.folder)

    def store(self, name: str, block_size_m: float, columns: int = 3) -> PointBlockStore:
        return PointBlockStore(self.folder, block_size_m, columns, prefix=name)

    def rows(self, name: str, width: int) -> BlockRows:
        return BlockRows(self.folder, width, prefix=name)

    def column(self, name: str, dtype=np.float64, width: int = 1) -> RawColumn:
        return RawColumn(self.folder / f"{name}.col", dtype, width)

    def nbytes(self) -> int:
        """Bytes the folder's files take."""
        return sum(p.stat().st_size for p in self.folder.iterdir() if p.is_file())
