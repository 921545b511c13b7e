"""Rule tile_layout (checkpoint): cut the preprocessed SAR image into tiles (saropt.tiling).

Writes results/{area}/tiles/layout.json: image shape, overlap and, per tile, its core and
outer windows; the per-tile match / reconstruct jobs are listed from it.
"""

import logging
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tile_io import raster_shape, setup_logging  # noqa: E402

from saropt import tiling  # noqa: E402
from saropt.io.atomic import write_json  # noqa: E402

log = logging.getLogger("tile_layout")

#: height step of one matching hypothesis assumed for the automatic overlap [m]: at the
#: paper's 1 m pixels a 1 m height step moves the optical sample by at most about a pixel
HYPOTHESIS_STEP_M = 1.0


def layout(shape, cfg, matching):
    """(tiles, record) for an image ``shape`` from the tiling and matching config sections."""
    n_hyp = int(math.ceil(2.0 * matching["height_halfrange_m"] / HYPOTHESIS_STEP_M)) + 1
    levels = int(matching["levels"])
    overlap = int(cfg["overlap_px"]) or tiling.overlap_px(
        n_hyp, window=matching["census_window"], levels=levels, sgm_context_px=int(cfg["sgm_context_px"]))
    tiles = tiling.tile_layout(shape, int(cfg["tile_size_px"]), overlap, align=tiling.hierarchy_alignment(levels))
    record = tiling.layout_to_dict(shape, tiles, overlap_px=overlap, tile_size_px=int(cfg["tile_size_px"]),
                                   n_hypotheses=n_hyp, align_px=tiling.hierarchy_alignment(levels))
    return tiles, record


def main(snakemake):
    setup_logging(snakemake.log[0])
    shape = raster_shape(snakemake.input.sar)
    tiles, record = layout(shape, snakemake.params.cfg, snakemake.params.matching)
    write_json(snakemake.output.layout, record)
    log.info("%s: %d tiles of at most %d px, overlap %d px", shape, len(tiles),
             record["tile_size_px"], record["overlap_px"])


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
