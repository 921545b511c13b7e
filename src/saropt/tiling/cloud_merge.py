"""The tiled `reconstruct` merge as a stream: per-tile point files
(saropt.io.tile_files.write_cloud_npz) joined into one cloud in SAR row-major order, chunk by
chunk, without ever holding the whole cloud.

Pass 1 (:class:`TileCloudStream`) reads one tile at a time (one array at a time), keeps the points whose source
SAR pixel lies in the tile's core (:func:`saropt.tiling.layout.in_core`, so no pixel gives two
points), sorts them in SAR row-major order and writes them to a raw record file in a
folder of the caller's; it counts the points of every SAR row and the exact bounds. Pass 2
(:meth:`TileCloudStream.chunks`) walks bands of SAR rows holding about ``chunk_points``
points: it reads each tile's records of the band (contiguous, sorted) and orders them by
``np.lexsort((col, row))``. Bands follow each other in row order, so the chunks, one after
the other, are the cloud that :func:`saropt.tiling.reference.merge_point_clouds` followed by a stable
``np.lexsort((col, row))`` gives, bit for bit (tests/tiling/test_chunked_merges.py). Memory:
one tile in pass 1, one band (at least one SAR row) in pass 2.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from saropt import tiling
from saropt.streaming import sizes
from saropt.errors import InputError

log = logging.getLogger("tiles")

DEFAULT_CHUNK_POINTS = sizes.MERGE_CHUNK_POINTS  # saropt.streaming.sizes


def _pixel(v) -> np.ndarray:
    """The SAR pixel of a (sub-pixel) row or column, as tiling.in_core rounds it."""
    return np.floor(np.asarray(v, dtype=np.float64) + 0.5).astype(np.int64)


class TileCloudStream:
    """Pass 1 of the merge: each tile's core points, SAR-sorted, in ``folder``.

    Attributes
    ----------
    count : points of the merged cloud.
    mins, maxs : (3,) exact bounds of their x, y, z [m] (None without points).
    epsgs : set of the tiles' EPSG codes.
    keys : extra names common to all tiles, sorted; ``dtypes`` their merged types
        (``np.result_type`` over the tiles, as the one-shot merge), and ``lonlat``'s.
    """

    def __init__(self, tiles, paths, folder: str | os.PathLike, *, row_key: str = "sar_row",
                 col_key: str = "sar_col"):
        if len(tiles) != len(paths):
            raise InputError(f"{len(tiles)} tiles but {len(paths)} point clouds", field="clouds")
        self.folder, self.row_key, self.col_key = Path(folder), row_key, col_key
        self.epsgs: set[int]
        self.tiles, self.epsgs, self.count = list(tiles), set(), 0
        self.mins = self.maxs = None
        self._files, self._types, self._row_counts = [], [], []
        dtypes: dict[str, list[np.dtype]]
        keys, dtypes = None, {}
        for i, (tile, p) in enumerate(zip(tiles, paths)):
            rec, tile_keys = self._core_records(tile, p, dtypes)
            keys = set(tile_keys) if keys is None else keys & set(tile_keys)
            f = self.folder / f"tile_{i:05d}.rec"
            rec.tofile(f)
            rec_type = rec.dtype
            r0, r1 = tile.core[:2]
            self._row_counts.append(np.bincount(_pixel(rec[row_key]) - r0, minlength=r1 - r0))
            self._files.append(f)
            self._types.append(rec_type)
            if rec.size:
                lo, hi = rec["xyz"].min(axis=0), rec["xyz"].max(axis=0)
                self.mins = lo if self.mins is None else np.minimum(self.mins, lo)
                self.maxs = hi if self.maxs is None else np.maximum(self.maxs, hi)
            self.count += rec.size
            log.debug("tile %s: kept %d points", tile.name, rec.size)
            del rec
        self.keys = sorted(keys or ())
        self.dtypes = {k: np.result_type(*dtypes[k]) for k in [*self.keys, "lonlat"]}

    def _core_records(self, tile, path, dtypes):
        """(records of the tile's core points in SAR row-major order, the tile's extra
        names), reading the file one array at a time; checks as read_cloud_npz and the
        one-shot merge did (origin, columns, lengths); records each array's type."""
        try:
            with np.load(path) as z:
                origin = tuple(int(v) for v in z["origin"])
                if origin != tile.outer[::2]:
                    raise InputError(f"points of tile {tile.name} come from window origin {origin}, "
                                     f"expected {tile.outer[::2]}", path=path, field="origin")
                self.epsgs.add(int(z["epsg"]))
                names = ["xyz", "lonlat", *[k for k in z.files if k.startswith("extra_")]]
                extra_keys = [k[6:] for k in names[2:]]
                for needed in (self.row_key, self.col_key):
                    if needed not in extra_keys:
                        raise InputError(f"point clouds lack the source SAR pixel column {needed!r}",
                                         path=path, field=needed)
                row, col = z[f"extra_{self.row_key}"], z[f"extra_{self.col_key}"]
                keep = np.flatnonzero(tiling.in_core(tile, row, col))
                keep = keep[np.lexsort((col[keep], row[keep]))]  # SAR row-major
                n, fields = len(row), []
                del row, col
                for name in names:
                    v = z[name]
                    if name == "xyz":
                        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
                    elif name == "lonlat":
                        v = v.reshape(-1, 2)
                    key = name.removeprefix("extra_")
                    if len(v) != n:
                        raise InputError(f"tile {tile.name}: {n} points but {len(v)} values of {key}",
                                         path=path, field=key)
                    if key != "xyz":
                        dtypes.setdefault(key, []).append(v.dtype)
                    fields.append((key, v.dtype, v.shape[1:], v[keep]))
                    del v
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"not a tile point file: {exc}", path=path) from exc
        rec = np.empty(keep.size, dtype=np.dtype([(k, t, s) for k, t, s, _ in fields]))
        for k, _, _, v in fields:
            rec[k] = v
        return rec, extra_keys

    def chunks(self, chunk_points: int = DEFAULT_CHUNK_POINTS):
        """Iterator of (xyz (n, 3) float64, lonlat (n, 2), extra name -> (n,)) in SAR
        row-major order: bands of whole SAR rows with about ``chunk_points`` points each
        (one row at least)."""
        if chunk_points < 1:
            raise InputError(f"chunk_points must be >= 1, got {chunk_points}", field="chunk_points")
        if not self.tiles:
            return
        n_rows = max(t.core[1] for t in self.tiles)
        per_row = np.zeros(n_rows, dtype=np.int64)
        for t, c in zip(self.tiles, self._row_counts):
            per_row[t.core[0]:t.core[1]] += c
        offsets = [np.r_[0, np.cumsum(c)] for c in self._row_counts]  # record index of each row's start
        total = np.r_[0, np.cumsum(per_row)]
        r = 0
        while r < n_rows:
            # the band [r, e): rows until about chunk_points points, one row at least
            e = max(r + 1, int(np.searchsorted(total, total[r] + chunk_points, side="right")) - 1)
            e = min(e, n_rows)
            parts = []
            for t, f, rtype, off in zip(self.tiles, self._files, self._types, offsets):
                a, b = max(r, t.core[0]) - t.core[0], min(e, t.core[1]) - t.core[0]
                if a >= b or off[b] == off[a]:
                    continue
                parts.append(np.fromfile(f, dtype=rtype, count=int(off[b] - off[a]),
                                         offset=int(off[a]) * rtype.itemsize))
            r = e
            if not parts:
                continue
            yield self._ordered(parts)

    def _ordered(self, parts):
        """One band's records from several tiles, in SAR row-major order, merged types."""
        row = np.concatenate([p[self.row_key] for p in parts])
        col = np.concatenate([p[self.col_key] for p in parts])
        order = np.lexsort((col, row))
        del row, col
        xyz = np.concatenate([p["xyz"] for p in parts])[order]
        lonlat = np.concatenate([p["lonlat"].astype(self.dtypes["lonlat"], copy=False) for p in parts])[order]
        extra = {k: np.concatenate([p[k].astype(self.dtypes[k], copy=False) for p in parts])[order]
                 for k in self.keys}
        return xyz, lonlat, extra
