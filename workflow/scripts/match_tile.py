"""Rule match_tile: dense matching of one tile, by the untiled rule's own script (match.py).

The tile's outer window of the SAR image is cut out with its RPC shifted (exactly: only
LINE_OFF / SAMP_OFF change), and, with ``tiling.crop_optical``, the optical window the tile
can see over the search range (SRTM range +- height_halfrange_m) with its RPC shifted too;
match.py then runs on those files unchanged. Outputs are the tile's height, disparity and
valid rasters (outer window), written atomically by match.py.
"""

import logging
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tile_io import (  # noqa: E402
    fail_once_if_asked, finite_range, load_script, raster_shape, read_layout, setup_logging,
    snakemake_like, tile_by_name, write_crop,
)

from saropt import tiling  # noqa: E402
from saropt.io.dem import read_dem  # noqa: E402
from saropt.io.rpc_readers import read_rpc  # noqa: E402
from saropt.io.rpc_writers import write_rpc_json  # noqa: E402

log = logging.getLogger("match_tile")

#: height margin beyond the search range when cutting the optical window [m]
FOOTPRINT_HEIGHT_MARGIN_M = 30.0
#: pixel margin of the optical window beyond the traced footprint [px] (matching window,
#: curvature of the epipolar curves, hierarchy rounding)
FOOTPRINT_MARGIN_PX = 32


def cut_inputs(inp, tile, cfg, matching, tmp: Path) -> dict:
    """Per-tile input files in ``tmp``; returns the input mapping for match.py."""
    files = dict(inp)
    sar_rpc = read_rpc(inp["sar_rpc"])
    write_crop(inp["sar"], tmp / "sar.tif", tile.outer)
    write_rpc_json(tmp / "sar.rpc.json", tiling.crop_rpc(sar_rpc, tile.outer))
    files["sar"], files["sar_rpc"] = str(tmp / "sar.tif"), str(tmp / "sar.rpc.json")
    if cfg["crop_optical"]:
        opt_rpc = read_rpc(inp["optical_rpc"])
        opt_shape = raster_shape(inp["optical"])
        hmin, hmax = finite_range(read_dem(inp["srtm"]).heights)
        pad = float(matching["height_halfrange_m"]) + FOOTPRINT_HEIGHT_MARGIN_M
        heights = (hmin - pad, 0.5 * (hmin + hmax), hmax + pad)
        win = tiling.footprint_window(sar_rpc, opt_rpc, tile.outer, heights, opt_shape,
                                      margin_px=FOOTPRINT_MARGIN_PX)
        if win is None:
            log.warning("tile %s sees no optical pixel; passing the whole optical image", tile.name)
        else:
            write_crop(inp["optical"], tmp / "optical.tif", win)
            write_rpc_json(tmp / "optical.rpc.json", tiling.crop_rpc(opt_rpc, win))
            files["optical"], files["optical_rpc"] = str(tmp / "optical.tif"), str(tmp / "optical.rpc.json")
            log.info("tile %s: optical window %s of %s", tile.name, win, opt_shape)
    return files


def main(snakemake):
    setup_logging(snakemake.log[0])
    out = snakemake.output
    tile_name = snakemake.wildcards.tile
    _, tiles, record = read_layout(snakemake.input.layout)
    tile = tile_by_name(tiles, tile_name, path=snakemake.input.layout)
    fail_once_if_asked(tile_name, Path(out.height).parent.parent / f".failed_once_{tile_name}",
                       [out.height])
    inp = {k: v for k, v in snakemake.input.items() if k != "layout"}
    match = load_script(snakemake.params.script)
    Path(out.height).parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{tile_name}.", dir=Path(out.height).parent) as tmp:
        files = cut_inputs(inp, tile, snakemake.params.tiling, snakemake.params.cfg, Path(tmp))
        log.info("tile %s: core %s, outer %s", tile_name, tile.core, tile.outer)
        # every tile uses the whole scene's height step, so their hypotheses coincide
        match.main(snakemake_like(
            input=files,
            output={k: v for k, v in out.items()},
            params={"area": snakemake.params.area, "cfg": snakemake.params.cfg,
                    "px_per_m": float(record["px_per_m"])},
            log=[snakemake.log[0]], wildcards={"area": snakemake.wildcards.area, "cost": snakemake.wildcards.cost},
            threads=snakemake.threads, resources=snakemake.resources, rule="match",
        ))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
