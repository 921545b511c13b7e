"""Tiles of one study area (the scale of DESIGN "Scale"): the layout of overlapping tiles
over the SAR image with the context SGM needs, the crop of each tile's inputs, and the
seamless merges of the tiles' rasters and point clouds (:mod:`.layout`)."""

from saropt.tiling.layout import (
    DEFAULT_SGM_CONTEXT_PX,
    FOOTPRINT_STEP_PX,
    MIN_CORE_PX,
    Tile,
    border_mask,
    check_partition,
    crop,
    crop_rpc,
    footprint_window,
    hierarchy_alignment,
    in_core,
    layout_from_dict,
    layout_to_dict,
    overlap_px,
    parallax_px_per_m,
    tile_layout,
)
from saropt.tiling.reference import merge_point_clouds, merge_rasters  # whole-array oracles

__all__ = ["DEFAULT_SGM_CONTEXT_PX", "FOOTPRINT_STEP_PX", "MIN_CORE_PX", "Tile", "border_mask", "check_partition", "crop", "crop_rpc", "footprint_window", "hierarchy_alignment", "in_core", "layout_from_dict", "layout_to_dict", "merge_point_clouds", "merge_rasters", "overlap_px", "parallax_px_per_m", "tile_layout"]
