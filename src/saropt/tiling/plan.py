"""The tile layout of one study area from its files: the entry point of the checkpoint rule
tile_layout.

The layout needs the pair's parallax (px per metre of height) exactly as the matcher finds
it for the whole image, so that every tile uses the whole scene's height step and the
tiles' hypotheses coincide with an untiled run's; the overlap follows from the number of
hypotheses, the census window and the SGM context; core edges and the overlap are
multiples of lcm(2**(levels-1), SEARCH_GRID_PX).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from saropt.io.atomic import write_json
from saropt.io.dem import read_dem
from saropt.io.rpc_readers import read_rpc
from saropt.io.tile_files import raster_shape
from saropt.matching.epipolar_volume import height_sensitivity, hypotheses, search_grid
from saropt.matching.files import search_centre
from saropt.tiling.layout import hierarchy_alignment, layout_to_dict, overlap_px, tile_layout

log = logging.getLogger(__name__)

#: node spacing of the matcher's search-centre grid (saropt.matching.projection_grid.
#: base_height_map) [px]: tile windows start on its nodes, so a tile interpolates the same
#: SRTM search centres as the whole image (else the hypotheses shift by centimetres)
SEARCH_GRID_PX = 16


def layout(shape, cfg: dict, matching: dict, n_hyp: int):
    """(tiles, record) for an image ``shape`` from the tiling and matching config sections."""
    align = math.lcm(hierarchy_alignment(int(matching["levels"])), SEARCH_GRID_PX)
    overlap = int(cfg["overlap_px"]) or overlap_px(
        n_hyp, window=matching["census_window"], sgm_context_px=int(cfg["sgm_context_px"]),
        align=align)
    tiles = tile_layout(shape, int(cfg["tile_size_px"]), overlap, align=align)
    record = layout_to_dict(shape, tiles, overlap_px=overlap, tile_size_px=int(cfg["tile_size_px"]),
                            n_hypotheses=n_hyp, align_px=align)
    return tiles, record


def area_parallax(sar, optical, shape, dem, matching: dict, area: dict, *, dem_path=None) -> float:
    """The pair's parallax [px/m] as :func:`saropt.matching.files.match_files` finds it for
    the whole image (median over its projection grid at its search centre)."""
    # as match_files: an area dict without mean_height_m takes the DEM's mean
    base, _ = search_centre(sar, shape, dem, area.get("mean_height_m"),
                            matching["height_source"], dem_path=dem_path)
    base = np.broadcast_to(np.asarray(base, np.float64), shape)
    grid = search_grid(sar, optical, shape, base, float(matching["height_halfrange_m"]))
    return float(height_sensitivity(grid, base))


def layout_files(inputs: dict, layout_path, *, cfg: dict, matching: dict, area: dict) -> dict:
    """Write ``layout.json`` (image shape, overlap, the pair's px_per_m, per tile its core
    and outer windows) from ``inputs`` ``sar``, ``sar_rpc``, ``optical_rpc`` and optional
    ``srtm``; returns the record."""
    shape = raster_shape(inputs["sar"])
    sar, optical = read_rpc(inputs["sar_rpc"]), read_rpc(inputs["optical_rpc"])
    dem = read_dem(inputs["srtm"]) if inputs.get("srtm") else None
    px_per_m = area_parallax(sar, optical, shape, dem, matching, area, dem_path=inputs.get("srtm"))
    _, _, n_hyp = hypotheses(float(matching["height_halfrange_m"]), px_per_m)
    tiles, record = layout(shape, cfg, matching, n_hyp)
    record["px_per_m"] = px_per_m
    write_json(layout_path, record)
    log.info("%s: %d tiles of at most %d px, overlap %d px (%d hypotheses, %.4f px/m)", shape,
             len(tiles), record["tile_size_px"], record["overlap_px"], n_hyp, px_per_m)
    return record
