"""Rule match (tiled): join the per-tile height, disparity and valid rasters (saropt.tiling).

Every pixel comes from the tile whose core contains it (no seams, no averaging). The merged
rasters keep the tiles' data type, nodata and tags, with the full SAR RPC where the tiles
carried the tile's. One tile is held at a time (its core is copied into the preallocated
raster), and the summary localizes the valid pixels in chunks (height_map_summary) and
samples the truth DSM by windows, so memory grows only with the merged rasters themselves. The summary fragment recomputes the height-map figures on the merged
rasters as match.py does and combines the tiles' own figures (see _tile_summary.py).
"""

import json
import logging
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tile_io import WindowedDEMSampler, merge_raster_files, read_layout, setup_logging  # noqa: E402
from _tile_summary import merge_tile_summaries  # noqa: E402

from saropt.io.atomic import write_json  # noqa: E402
from saropt.io.raster import read_raster, write_raster  # noqa: E402
from saropt.io.rpc_readers import read_rpc  # noqa: E402
from saropt.matching.epipolar_volume import height_map_summary  # noqa: E402

log = logging.getLogger("merge_match_tiles")

RASTERS = ("height", "disparity", "valid")


def main(snakemake):
    setup_logging(snakemake.log[0])
    cost = snakemake.wildcards.cost
    shape, tiles, record = read_layout(snakemake.input.layout)
    sar_rpc = read_rpc(snakemake.input.sar_rpc)
    for key in RASTERS:  # one raster at a time, each tile dropped once its core is copied
        merged, meta = merge_raster_files(shape, tiles, list(getattr(snakemake.input, key)))
        write_raster(getattr(snakemake.output, key), merged, nodata=meta["nodata"], tags=meta["tags"],
                     rpc=sar_rpc if meta["rpc"] is not None else None, dtype=meta["dtype"])
        del merged
        log.info("%s: merged %d tiles into %s", key, len(tiles), shape)
    parts = [json.loads(Path(p).read_text()) for p in snakemake.input.summaries]
    height, _ = read_raster(snakemake.output.height)
    valid, _ = read_raster(snakemake.output.valid)
    if snakemake.input.get("truth_dsm"):  # the truth DSM is read by windows, chunk by chunk
        with WindowedDEMSampler(snakemake.input.truth_dsm) as truth_at:
            recomputed = height_map_summary(sar_rpc, height, valid != 0, truth_at)
    else:
        recomputed = height_map_summary(sar_rpc, height, valid != 0, None)
    summary = merge_tile_summaries(parts, cost, recomputed)
    summary["matching"][cost]["tiles"].update(
        {"count": len(tiles), "tile_size_px": record["tile_size_px"], "overlap_px": record["overlap_px"]})
    write_json(snakemake.output.summary, summary)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
