"""Rule reconstruct_tile: ground points of one tile (paper 3.5), as reconstruct.py makes them.

The tile's outer window of the merged height / valid maps is read and
:func:`saropt.reconstruction.points.points_from_height_map` is called as reconstruct.py calls it, with
the window's offset in the SAR image. The points are kept unrounded (float64 .npz, not 1 mm LAZ), so that
the merge (merge_reconstruct_tiles.py, which keeps each tile's core points only) grids the
same DSM as an untiled run. The UTM zone is fixed for the whole area (the area's utm_epsg,
else the zone of the SAR image centre) so that no tile picks another zone.
"""

import logging

import numpy as np

from saropt.io.tile_files import read_layout, read_window, tile_by_name, write_cloud_npz
from saropt.io.logs import setup_logging

from saropt.geodesy import utm_epsg
from saropt.io.rpc_readers import read_rpc
from saropt.reconstruction.points import points_from_height_map

log = logging.getLogger("reconstruct_tile")


def area_epsg(area: dict, sar_rpc) -> int:
    """The area's UTM EPSG code: from its config, else the zone of the SAR image centre."""
    if area.get("utm_epsg"):
        return int(area["utm_epsg"])
    rows, cols = sar_rpc.shape if sar_rpc.shape else (2 * sar_rpc.line_off + 1, 2 * sar_rpc.samp_off + 1)
    lon, lat = sar_rpc.localize(0.5 * (rows - 1), 0.5 * (cols - 1), sar_rpc.height_off)
    return utm_epsg(float(lon), float(lat))


def main(snakemake):
    setup_logging(snakemake.log[0])
    tile_name, cost = snakemake.wildcards.tile, snakemake.wildcards.cost
    _, tiles, _ = read_layout(snakemake.input.layout)
    tile = tile_by_name(tiles, tile_name, path=snakemake.input.layout)
    sar_rpc = read_rpc(snakemake.input.sar_rpc)
    epsg = area_epsg(snakemake.params.area, sar_rpc)
    height, hmeta = read_window(snakemake.input.height, tile.outer)  # as reconstruct.py reads it
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_window(snakemake.input.valid, tile.outer)
    ok = (valid != 0) & np.isfinite(height)
    if not ok.any():  # points_from_height_map refuses an empty map
        log.warning("tile %s has no valid pixel: empty point set", tile_name)
        write_cloud_npz(snakemake.output.points, None, epsg=epsg, origin=tile.outer[::2])
        return
    cloud = points_from_height_map(sar_rpc, height, valid != 0, cost=cost, epsg=epsg,
                                   offset=tile.outer[::2])  # sar_row / sar_col in image pixels
    write_cloud_npz(snakemake.output.points, cloud, epsg=epsg, origin=tile.outer[::2])
    log.info("tile %s: %d points (outer %s)", tile_name, len(cloud.xyz), tile.outer)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
