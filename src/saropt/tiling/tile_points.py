"""Ground points of one tile (paper 3.5), as the untiled reconstruction makes them.

The tile's outer window of the merged height / valid maps is read and
:func:`saropt.reconstruction.points.points_from_height_map` is called as the untiled rule
calls it, with the window's offset in the SAR image. The points are kept unrounded (float64
.npz, not 1 mm LAZ), so that the merge (:mod:`saropt.tiling.merge_reconstruct`, which keeps
each tile's core points only) grids the same DSM as an untiled run. The UTM zone is fixed
for the whole area (the area's utm_epsg, else the zone of the SAR image centre) so that no
tile picks another zone.
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.geodesy import utm_epsg
from saropt.io.rpc_readers import read_rpc
from saropt.io.tile_files import read_layout, read_window, tile_by_name, write_cloud_npz
from saropt.reconstruction.points import points_from_height_map

log = logging.getLogger(__name__)


def area_epsg(area: dict, sar_rpc) -> int:
    """The area's UTM EPSG code: from its config, else the zone of the SAR image centre."""
    if area.get("utm_epsg"):
        return int(area["utm_epsg"])
    rows, cols = sar_rpc.shape if sar_rpc.shape else (2 * sar_rpc.line_off + 1, 2 * sar_rpc.samp_off + 1)
    lon, lat = sar_rpc.localize(0.5 * (rows - 1), 0.5 * (cols - 1), sar_rpc.height_off)
    return utm_epsg(float(lon), float(lat))


def reconstruct_tile_files(inputs: dict, points_path, *, area: dict, cost: str, tile_name: str):
    """Write the tile's points (``points.npz``) from ``inputs`` ``layout``, ``sar_rpc``,
    ``height`` and ``valid`` (the merged maps); returns the number of points."""
    _, tiles, _ = read_layout(inputs["layout"])
    tile = tile_by_name(tiles, tile_name, path=inputs["layout"])
    sar_rpc = read_rpc(inputs["sar_rpc"])
    epsg = area_epsg(area, sar_rpc)
    height, hmeta = read_window(inputs["height"], tile.outer)  # as the untiled rule reads it
    height = height.astype(np.float64)
    if hmeta["nodata"] is not None and np.isfinite(hmeta["nodata"]):
        height[height == hmeta["nodata"]] = np.nan
    valid, _ = read_window(inputs["valid"], tile.outer)
    ok = (valid != 0) & np.isfinite(height)
    if not ok.any():  # points_from_height_map refuses an empty map
        log.warning("tile %s has no valid pixel: empty point set", tile_name)
        write_cloud_npz(points_path, None, epsg=epsg, origin=tile.outer[::2])
        return 0
    conf = read_window(inputs["confidence"], tile.outer)[0] if inputs.get("confidence") else None
    cloud = points_from_height_map(sar_rpc, height, valid != 0, cost=cost, epsg=epsg,
                                   confidence=conf, offset=tile.outer[::2])  # sar_row / sar_col in image pixels
    write_cloud_npz(points_path, cloud, epsg=epsg, origin=tile.outer[::2])
    log.info("tile %s: %d points (outer %s)", tile_name, len(cloud.xyz), tile.outer)
    return len(cloud.xyz)
