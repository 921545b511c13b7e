"""Whole-array merges of tiles: the test oracles of the streamed merges.

:func:`merge_rasters` joins per-tile rasters held in memory into the full image and
:func:`merge_point_clouds` joins per-tile clouds; production merges the tiles' files by
strips and chunks instead (:func:`saropt.tiling.merge_match.merge_match_files`,
:mod:`saropt.tiling.cloud_merge`), and the tests check those against these. Each output
pixel or point is taken from the tile whose core contains it
(docs/design.md, "Tiles and clusters").
"""

from __future__ import annotations

import logging

from typing import Any, Mapping, Sequence

import numpy as np

from saropt.errors import InputError
from saropt.tiling.layout import Tile, in_core

logger = logging.getLogger(__name__)

__all__ = ["merge_point_clouds", "merge_rasters"]


def merge_rasters(
    shape: Sequence[int],
    tiles: Sequence[Tile],
    arrays: Sequence[np.ndarray],
    *,
    fill: Any = 0,
    dtype=None,
) -> np.ndarray:
    """Join per-tile rasters (each of its tile's outer shape) into the full image.

    Every output pixel is taken from the tile whose core contains it, so the result has no
    seams from averaging and is exactly the untiled array when every tile was cut from it.

    Parameters
    ----------
    shape : (rows, cols) of the full image [px].
    tiles, arrays : the tiles and their rasters, shape (..., outer rows, outer cols).
    fill : value of pixels no tile covers (none when the cores partition the image).
    dtype : output type; default the first array's.
    """
    if len(tiles) != len(arrays):
        raise InputError(f"{len(tiles)} tiles but {len(arrays)} rasters", field="arrays")
    if not tiles:
        raise InputError("no tiles to merge", field="tiles")
    first = np.asarray(arrays[0])
    out = np.full(first.shape[:-2] + (int(shape[0]), int(shape[1])), fill, dtype=dtype or first.dtype)
    for tile, arr in zip(tiles, arrays):
        arr = np.asarray(arr)
        if arr.shape[-2:] != tile.outer_shape:
            raise InputError(
                f"tile {tile.name}: raster shape {arr.shape[-2:]} != outer window shape {tile.outer_shape}",
                field=tile.name,
            )
        rs, cs = tile.core_in_outer
        out[(...,) + tile.core_slices] = arr[..., rs, cs]
    return out


def merge_point_clouds(
    tiles: Sequence[Tile],
    clouds: Sequence[tuple[np.ndarray, Mapping[str, np.ndarray]]],
    *,
    row_key: str = "sar_row",
    col_key: str = "sar_col",
    local: bool = False,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Join per-tile point clouds, keeping from each tile only the points of its core.

    Parameters
    ----------
    tiles : the tiles.
    clouds : per tile ``(xyz (N, 3), extra)`` where ``extra`` holds per-point arrays, among
        them the source SAR pixel ``extra[row_key]``, ``extra[col_key]`` [px].
    local : the SAR positions are relative to the tile's outer window (then they are
        shifted to full-image indices, in the returned extra too).

    Returns
    -------
    xyz : (M, 3) points, no SAR pixel twice when each tile had each pixel once.
    extra : the extra arrays of the kept points (keys common to all tiles).
    """
    if len(tiles) != len(clouds):
        raise InputError(f"{len(tiles)} tiles but {len(clouds)} point clouds", field="clouds")
    keys = None
    for _, extra in clouds:
        keys = set(extra) if keys is None else keys & set(extra)
    keys = sorted(keys or ())
    for needed in (row_key, col_key):
        if needed not in keys:
            raise InputError(f"point clouds lack the source SAR pixel column {needed!r}", field=needed)
    extra_parts: dict[str, list[np.ndarray]]
    xyz_parts, extra_parts = [], {k: [] for k in keys}
    for tile, (xyz, extra) in zip(tiles, clouds):
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        row = np.asarray(extra[row_key], dtype=np.float64)
        col = np.asarray(extra[col_key], dtype=np.float64)
        if row.shape != (len(xyz),) or col.shape != (len(xyz),):
            raise InputError(f"tile {tile.name}: {len(xyz)} points but {row.shape} / {col.shape} SAR positions",
                             field=row_key)
        if local:
            row, col = row + tile.outer[0], col + tile.outer[2]
        keep = in_core(tile, row, col)
        xyz_parts.append(xyz[keep])
        for k in keys:
            values = np.asarray(extra[k])
            if local and k == row_key:
                values = row.astype(values.dtype, copy=False)
            elif local and k == col_key:
                values = col.astype(values.dtype, copy=False)
            extra_parts[k].append(values[keep])
        logger.debug("tile %s: kept %d of %d points", tile.name, int(keep.sum()), len(xyz))
    xyz_all = np.concatenate(xyz_parts) if xyz_parts else np.empty((0, 3))
    return xyz_all, {k: np.concatenate(v) for k, v in extra_parts.items()}
