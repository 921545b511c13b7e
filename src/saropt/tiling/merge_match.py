"""The tiled match merge (rule match with tiling on): join the per-tile height, disparity and valid rasters (saropt.tiling.layout).

Every pixel comes from the tile whose core contains it (no seams, no averaging). The merged
rasters keep the tiles' data type, nodata and tags, with the full SAR RPC where the tiles
carried the tile's. The rasters are written in strips of rows (only the tiles' cores in one
strip are read; saropt.io.raster_strips.RowWriter gives the same file as writing the whole
raster), and the summary's errors against the truth DSM (read by windows) go to a
temporary file, from which the median is an exact order statistic, so the memory is bounded
by a strip of rows (it grows with the image width only), not by the area. The summary
fragment recomputes the height-map figures on the merged rasters as match.py does and
combines the tiles' own figures (see :mod:`saropt.tiling.summaries`).
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import tempfile
from pathlib import Path

import numpy as np

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.dem_windows import WindowedDEMSampler
from saropt.io.point_bins import RawColumn
from saropt.io.raster import read_raster
from saropt.io.raster_strips import RowWriter, raster_info
from saropt.io.rpc_readers import read_rpc
from saropt.io.tile_files import read_layout
from saropt.matching.height_summary import HeightErrorAccumulator
from saropt.streaming.windows import strips
from saropt.tiling.summaries import merge_tile_summaries

log = logging.getLogger(__name__)

RASTERS = ("height", "disparity", "valid", "confidence")
STRIP_ROWS = sizes.MERGE_STRIP_ROWS  # saropt.streaming.sizes


def core_bands(shape, tiles, strip_rows: int = STRIP_ROWS):
    """[(row0, row1, tiles)]: strips of at most ``strip_rows`` rows, top to bottom, each
    with the tiles whose cores hold its rows (a strip no core covers gets no tiles)."""
    cuts = {0, int(shape[0])} | {t.core[0] for t in tiles} | {t.core[1] for t in tiles}
    cuts |= {r0 for r0, _ in strips(shape[0], strip_rows)}
    cuts = sorted(cuts)
    return [(a, b, sorted((t for t in tiles if t.core[0] < b and t.core[1] > a),
                          key=lambda t: t.core[2]))
            for a, b in zip(cuts[:-1], cuts[1:])]


@functools.lru_cache(maxsize=None)
def tile_raster_shape(path) -> tuple[int, int]:
    """(rows, cols) of a tile raster, read once per file (every strip checks it)."""
    return tuple(raster_info(path)["shape"])


def band_of(shape, band, paths, meta):
    """The rows band[0]:band[1] of the merged raster: each tile's core rows there, read by
    window from its file (of its tile's outer shape), nodata (0 without one) elsewhere."""
    r0, r1, tiles = band
    fill = meta["nodata"] if meta["nodata"] is not None else 0
    out = np.full((r1 - r0, int(shape[1])), fill, dtype=meta["dtype"])
    for tile in tiles:
        p = paths[tile.name]
        got = tile_raster_shape(str(p))
        if got != tuple(tile.outer_shape):
            raise InputError(f"tile {tile.name}: raster shape {got} != outer window shape "
                             f"{tile.outer_shape}", path=p, field=tile.name)
        o0, _, q0, _ = tile.outer
        a, b = max(r0, tile.core[0]), min(r1, tile.core[1])
        part, _ = read_raster(p, window=(a - o0, b - o0, tile.core[2] - q0, tile.core[3] - q0))
        out[a - r0:b - r0, tile.core[2]:tile.core[3]] = part
    return out


def merge_match_files(inputs: dict, outputs: dict, *, cost: str, tmpdir=None) -> dict:
    """Merge the tiles' rasters and summaries; returns the summary fragment.

    inputs : ``layout``, ``sar_rpc``, optional ``truth_dsm``, and lists (in the layout's tile
    order) ``height``, ``disparity``, ``valid``, ``confidence``, ``summaries``. outputs :
    ``height``, ``disparity``, ``valid``, ``confidence``, ``summary``. tmpdir : scratch folder root (beside the
    summary when None).
    """
    shape, tiles, record = read_layout(inputs["layout"])
    sar_rpc = read_rpc(inputs["sar_rpc"])
    paths = {}
    for key in RASTERS:
        files = list(inputs[key])
        if len(files) != len(tiles):
            raise InputError(f"{len(tiles)} tiles but {len(files)} {key} rasters", field=key)
        if not tiles:
            raise InputError("no tiles to merge", field="tiles")
        paths[key] = {t.name: p for t, p in zip(tiles, files)}
    metas = {key: raster_info(paths[key][tiles[0].name]) for key in RASTERS}
    tmp_root = tmpdir
    if not tmp_root:  # beside the outputs
        tmp_root = Path(outputs["summary"]).parent
        tmp_root.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="merge_match_", dir=tmp_root))
        truth_at = (stack.enter_context(WindowedDEMSampler(inputs["truth_dsm"]))
                    if inputs.get("truth_dsm") else None)
        acc = HeightErrorAccumulator(sar_rpc, truth_at, RawColumn(Path(tmp) / "errors.f8"))
        writers = {key: stack.enter_context(RowWriter(
            outputs[key], shape, m["dtype"], nodata=m["nodata"], tags=m["tags"],
            rpc=sar_rpc if m["rpc"] is not None else None)) for key, m in metas.items()}
        n_consistent = 0
        for band in core_bands(shape, tiles):
            arrays = {key: band_of(shape, band, paths[key], metas[key]) for key in RASTERS}
            for key in RASTERS:
                writers[key](band[0], arrays[key])
            acc.add(arrays["height"], arrays["valid"] != 0, band[0])
            n_consistent += int(np.count_nonzero(np.isfinite(arrays["height"])))
        recomputed = acc.summary()
        # height.tif holds every consistent height, valid.tif the confident ones among them
        recomputed["consistent_fraction"] = n_consistent / float(shape[0] * shape[1])
    log.info("merged %d tiles into %s in strips of %d rows", len(tiles), shape, STRIP_ROWS)
    parts = [json.loads(Path(p).read_text()) for p in inputs["summaries"]]
    summary = merge_tile_summaries(parts, cost, recomputed)
    summary["matching"][cost]["tiles"].update(
        {"count": len(tiles), "tile_size_px": record["tile_size_px"], "overlap_px": record["overlap_px"]})
    write_json(outputs["summary"], summary)
    return summary
