"""Rule tile_layout (checkpoint): cut the preprocessed SAR image into tiles (saropt.tiling.layout).

Writes results/{area}/tiles/layout.json: image shape, overlap, the pair's parallax px_per_m
(as the matcher finds it for the whole image) and, per tile, its core and outer windows;
the per-tile match / reconstruct jobs are listed from it.
"""

import logging
import math

from saropt.io.tile_files import raster_shape
from saropt.io.logs import setup_logging

import numpy as np

from saropt import tiling
from saropt.io.dem import read_dem, sample_dem
from saropt.matching import epipolar_volume
from saropt.matching.projection_grid import GRID_TOLERANCE_PX, base_height_map, fit_projection_grid
from saropt.io.atomic import write_json
from saropt.io.rpc_readers import read_rpc

log = logging.getLogger("tile_layout")

#: movement of the match along the epipolar curve per height hypothesis [px of the other
#: image]: the matcher's (saropt.matching.epipolar_volume.DEFAULT_STEP_PX)
STEP_PX = 1.0


def n_hypotheses(halfrange_m: float, px_per_m: float, step_px: float = STEP_PX) -> int:
    """Height hypotheses of the search range, as the matcher counts them."""
    step_m = step_px / px_per_m
    return 2 * int(math.ceil(halfrange_m / step_m - 1e-9)) + 1


#: node spacing of the matcher's search-centre grid (saropt.matching.projection_grid.
#: base_height_map) [px]: tile windows start on its nodes, so a tile interpolates the same
#: SRTM search centres as the whole image (else the hypotheses shift by centimetres)
SEARCH_GRID_PX = 16


def layout(shape, cfg, matching, n_hyp: int):
    """(tiles, record) for an image ``shape`` from the tiling and matching config sections.

    Core edges and the overlap are multiples of lcm(2**(levels-1), SEARCH_GRID_PX).
    """
    align = math.lcm(tiling.hierarchy_alignment(int(matching["levels"])), SEARCH_GRID_PX)
    overlap = int(cfg["overlap_px"]) or tiling.overlap_px(
        n_hyp, window=matching["census_window"], sgm_context_px=int(cfg["sgm_context_px"]), align=align)
    tiles = tiling.tile_layout(shape, int(cfg["tile_size_px"]), overlap, align=align)
    record = tiling.layout_to_dict(shape, tiles, overlap_px=overlap, tile_size_px=int(cfg["tile_size_px"]),
                                   n_hypotheses=n_hyp, align_px=align)
    return tiles, record


def area_parallax(sar, optical, shape, dem, matching: dict, area: dict) -> float:
    """The pair's parallax [px/m] exactly as match.py's matcher finds it for the whole image
    (median over its projection grid at the median search centre), so that every tile can
    use the same height step as an untiled run (see match_tile.py)."""
    mean_h = area.get("mean_height_m")
    if mean_h is None and dem is not None:
        mean_h = float(np.nanmean(dem.heights))
    if matching.get("height_source", "srtm") == "srtm" and dem is not None:
        base = base_height_map(sar, shape, lambda lo, la: sample_dem(dem, lo, la), float(mean_h))
    else:
        base = np.full(shape, float(mean_h))
    half = float(matching["height_halfrange_m"])
    grid = fit_projection_grid(sar, optical, shape, float(base.min()) - half - 1.0,
                               float(base.max()) + half + 1.0, tolerance_px=GRID_TOLERANCE_PX)
    return float(epipolar_volume.height_sensitivity(grid, base))


def main(snakemake):
    setup_logging(snakemake.log[0])
    shape = raster_shape(snakemake.input.sar)
    sar, optical = read_rpc(snakemake.input.sar_rpc), read_rpc(snakemake.input.optical_rpc)
    dem = read_dem(snakemake.input.srtm) if snakemake.input.get("srtm") else None
    px_per_m = area_parallax(sar, optical, shape, dem, snakemake.params.matching, snakemake.params.area)
    n_hyp = n_hypotheses(float(snakemake.params.matching["height_halfrange_m"]), px_per_m)
    tiles, record = layout(shape, snakemake.params.cfg, snakemake.params.matching, n_hyp)
    record["px_per_m"] = px_per_m
    write_json(snakemake.output.layout, record)
    log.info("%s: %d tiles of at most %d px, overlap %d px (%d hypotheses, %.4f px/m)", shape, len(tiles),
             record["tile_size_px"], record["overlap_px"], n_hyp, px_per_m)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
