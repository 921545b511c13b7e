"""The inputs of one tile's matching job: its window of the SAR image and, optionally, the
window of the optical image it can see over the search range, each with its RPC shifted
exactly (only LINE_OFF / SAMP_OFF change), written as files the untiled matcher reads."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.io.dem import read_dem
from saropt.io.rpc_readers import read_rpc
from saropt.io.rpc_writers import write_rpc_json
from saropt.io.tile_files import raster_shape, write_crop
from saropt.tiling.layout import crop_rpc, footprint_window

log = logging.getLogger(__name__)


def finite_range(values: np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise InputError("no finite value to take a height range from", field="srtm")
    return float(v.min()), float(v.max())


#: height margin beyond the search range when cutting the optical window [m]
FOOTPRINT_HEIGHT_MARGIN_M = 30.0
#: pixel margin of the optical window beyond the traced footprint [px] (matching window,
#: curvature of the epipolar curves, hierarchy rounding)
FOOTPRINT_MARGIN_PX = 32


def cut_tile_inputs(inp: dict, tile, cfg: dict, matching: dict, tmp: Path) -> dict:
    """Per-tile input files in ``tmp``; returns ``inp`` with the tile's files in place of
    the whole images' (``cfg``: the tiling config, ``matching``: the matching config)."""
    files = dict(inp)
    sar_rpc = read_rpc(inp["sar_rpc"])
    write_crop(inp["sar"], tmp / "sar.tif", tile.outer)
    write_rpc_json(tmp / "sar.rpc.json", crop_rpc(sar_rpc, tile.outer))
    files["sar"], files["sar_rpc"] = str(tmp / "sar.tif"), str(tmp / "sar.rpc.json")
    if cfg["crop_optical"]:
        opt_rpc = read_rpc(inp["optical_rpc"])
        opt_shape = raster_shape(inp["optical"])
        hmin, hmax = finite_range(read_dem(inp["srtm"]).heights)
        pad = float(matching["height_halfrange_m"]) + FOOTPRINT_HEIGHT_MARGIN_M
        heights = (hmin - pad, 0.5 * (hmin + hmax), hmax + pad)
        win = footprint_window(sar_rpc, opt_rpc, tile.outer, heights, opt_shape,
                                      margin_px=FOOTPRINT_MARGIN_PX)
        if win is None:
            log.warning("tile %s sees no optical pixel; passing the whole optical image", tile.name)
        else:
            write_crop(inp["optical"], tmp / "optical.tif", win)
            write_rpc_json(tmp / "optical.rpc.json", crop_rpc(opt_rpc, win))
            files["optical"], files["optical_rpc"] = str(tmp / "optical.tif"), str(tmp / "optical.rpc.json")
            log.info("tile %s: optical window %s of %s", tile.name, win, opt_shape)
    return files
